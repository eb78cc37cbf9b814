//! The simulator as a driver (DESIGN.md "Layout"): the parts the rig builder ([`crate::rig`])
//! takes for every role a rig file gives to `"sim"`: seed 001 Table 1's stage, manipulator and
//! injector on one simulated world, the microscope camera over a MAM populated from a seed, the
//! microscope's focus and illumination, the pty controllers on the same world, and the
//! [`Referee`] that only a benchmark or a test may ask after a run.

use super::devices::camera::{IlluminationSwitch, SimCamera};
use super::devices::{SimInjector, SimManipulator, SimRig, SimRigConfig, SimWorld, SimXyStage};
use super::pty::SimDevices;
use super::referee::Referee;
use super::{CameraModel, Illumination, Scene, SceneOptions};
use crate::devices::{Clock, Microscope, RealClock, VirtualClock};
use crate::layout::MamLayout;
use std::path::Path;
use std::sync::Arc;

/// What the simulated rig is built from.
#[derive(Clone, Debug)]
pub struct SimSetup {
    /// Kinematics, geometry, injector ranges, pulse log.
    pub config: SimRigConfig,
    /// The MAM on the stage.
    pub layout: MamLayout,
    /// Seed of the specimens and impurities in the grooves.
    pub seed: u64,
    /// Bright field or dark background at start.
    pub illumination: Illumination,
    /// Run on a virtual clock (rig time advances with the modelled motion).
    pub virtual_clock: bool,
}

/// The simulated devices, ready to play their roles.
pub struct SimParts {
    /// The MLS203 stage.
    pub stage: SimXyStage,
    /// The MPC-385 manipulator.
    pub manipulator: SimManipulator,
    /// The Nanoject III.
    pub injector: SimInjector,
    /// The microscope camera.
    pub camera: SimCamera,
    /// Focus knob and illumination.
    pub microscope: Arc<dyn Microscope>,
    /// The world's clock (virtual or real).
    pub clock: Arc<dyn Clock>,
    /// The final judgement of the run, for benchmarks and tests only.
    pub referee: Referee,
    world: Arc<SimWorld>,
}

/// Focus and illumination of the simulated microscope.
struct SimMicroscope {
    world: Arc<SimWorld>,
    illumination: IlluminationSwitch,
}

impl Microscope for SimMicroscope {
    fn set_focus_um(&self, focus_um: f64) {
        self.world.set_focus_um(focus_um);
    }

    fn set_illumination(&self, illumination: Illumination) {
        self.illumination.set(illumination);
    }
}

impl SimParts {
    /// Build the simulated rig of `setup`.
    pub fn new(setup: &SimSetup) -> Self {
        let clock: Arc<dyn Clock> = if setup.virtual_clock {
            Arc::new(VirtualClock::default())
        } else {
            Arc::new(RealClock::default())
        };
        let sim = SimRig::new(Arc::clone(&clock), setup.config.clone());
        let world = Arc::clone(&sim.world);
        let scene = Scene::generate(&setup.layout, setup.seed, &SceneOptions::default());
        let referee = Referee::new(Arc::clone(&world), &setup.layout, &scene);
        let camera = SimCamera::new(
            Arc::clone(&world),
            scene,
            CameraModel::default(),
            setup.illumination,
        );
        let microscope = Arc::new(SimMicroscope {
            world: Arc::clone(&world),
            illumination: camera.illumination_switch(),
        });
        Self {
            stage: sim.stage,
            manipulator: sim.manipulator,
            injector: sim.injector,
            camera,
            microscope,
            clock,
            referee,
            world,
        }
    }

    /// Serve the MPC-200 and BBD103 simulators on ptys over this world, linked into `dir`
    /// (the real drivers of `layouts/rig-sim-pty.toml` then move what the camera sees).
    pub fn serve_ptys(&self, dir: &Path) -> std::io::Result<SimDevices> {
        let devices = SimDevices::on_world(Arc::clone(&self.world))?;
        devices.link_into(dir)?;
        Ok(devices)
    }
}
