//! The whole simulated IMD rig (seed 000 Fig. 1–2): one world on one rig clock, the stage that
//! carries the holder, the three context cameras and the stereoscope camera, each behind the
//! device-role trait the workflow uses.

use super::ImdScene;
use super::context_cameras::SimContextCameras;
use super::pipette::stereo::PipetteInView;
use super::pipette::{SimNanoInjector, SimPipetteManipulator};
use super::stage::SimImdStage;
use super::stereoscope::{SampleHolder, StereoExtras, StereoscopeModel, render_stereoscope_with};
use super::world::{ImdStageConfig, ImdWorld};
use crate::devices::clock::{Clock, RealClock, VirtualClock};
use crate::devices::{Camera, DeviceError, Frame};
use crate::workflow::imd::run::ImdDevices;
use std::sync::Arc;

const STEREOSCOPE: &str = "stereoscope camera (simulated)";

/// Frame rate of the simulated stereoscope camera: a grab waits for the next frame boundary, as a
/// live camera's newest frame after a move does.
pub const STEREOSCOPE_FPS: f64 = 15.0;

/// The stereoscope camera: renders the holder where the stage has it at the rig clock's now.
pub struct SimStereoscopeCamera {
    world: Arc<ImdWorld>,
    model: StereoscopeModel,
    holder: SampleHolder,
    frames: u64,
    noise_seed: u64,
    lamp_flicker: f64,
}

impl SimStereoscopeCamera {
    /// The optics of this camera.
    pub fn model(&self) -> &StereoscopeModel {
        &self.model
    }

    /// Render with `model` from the next frame on (a smaller frame for fast tests).
    pub fn set_model(&mut self, model: StereoscopeModel) {
        self.model = model;
    }

    /// The sample holder it renders.
    pub fn holder(&self) -> &SampleHolder {
        &self.holder
    }

    /// Let the lamp's brightness vary from frame to frame by up to ± `fraction` (uniformly;
    /// 0, the default: a steady lamp).
    pub fn set_lamp_flicker(&mut self, fraction: f64) {
        self.lamp_flicker = fraction;
    }
}

impl Camera for SimStereoscopeCamera {
    fn name(&self) -> &str {
        STEREOSCOPE
    }

    fn resolution(&self) -> (u32, u32) {
        (self.model.width, self.model.height)
    }

    fn grab(&mut self) -> Result<Frame, DeviceError> {
        // The next frame tick strictly after now: a time a hair below a tick (995/15 s is not
        // exact in nanoseconds) counts as that tick, so the clock always moves on a frame.
        let before = self.world.clock().now();
        let tick = (before.as_secs_f64() * STEREOSCOPE_FPS + 1e-6).floor() + 1.0;
        let until = std::time::Duration::from_secs_f64(tick / STEREOSCOPE_FPS)
            .max(before + std::time::Duration::from_micros(1));
        self.world.wait_until(until, &crate::tasks::Cancel::never());
        let now = self.world.clock().now();
        let centre = self.world.stage_origin_mm_at(now);
        self.frames += 1;
        let seed = self.noise_seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ self.frames;
        let focal = self.world.scene().focal_plane_z_mm;
        let unit = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
        let extras = StereoExtras {
            pipette: Some(PipetteInView {
                mount: self.world.pipette(),
                tip_mm: self.world.pipette_tip_mm_at(now),
            }),
            lamp_gain: 1.0 + self.lamp_flicker * (2.0 * unit - 1.0),
        };
        let holder = &self.holder;
        let image =
            render_stereoscope_with(&self.model, holder, centre.into(), focal, &extras, seed)
                .map_err(|e| DeviceError::Failed {
                    device: STEREOSCOPE.into(),
                    operation: "grab",
                    reason: e.to_string(),
                })?;
        Ok(Frame {
            image,
            timestamp_ms: now.as_secs_f64() * 1e3,
        })
    }
}

/// The simulated IMD rig's devices.
pub struct SimImdRig {
    /// The shared truth.
    pub world: Arc<ImdWorld>,
    /// The stage that carries the sample holder.
    pub stage: SimImdStage,
    /// The three context cameras.
    pub context: SimContextCameras,
    /// The stereoscope camera.
    pub stereoscope: SimStereoscopeCamera,
    /// The micromanipulator carrying the nano injector and its pipette.
    pub injector_manipulator: SimPipetteManipulator,
    /// The nano injector, loaded with a device.
    pub injector: SimNanoInjector,
}

impl SimImdRig {
    /// Its devices in the roles the one-click run drives (seed 000 Fig. 1), on its world's clock.
    pub fn imd_devices(&mut self) -> ImdDevices<'_> {
        ImdDevices {
            clock: self.world.clock().as_ref(),
            stage: &mut self.stage,
            context: &mut self.context,
            stereoscope: &mut self.stereoscope,
            pipette: &mut self.injector_manipulator,
            injector: &mut self.injector,
        }
    }

    /// A rig on `clock` with the given table and stage.
    pub fn new(
        clock: Arc<dyn Clock>,
        scene: ImdScene,
        stage_config: ImdStageConfig,
        noise_seed: u64,
    ) -> Result<Self, DeviceError> {
        let world = ImdWorld::new(clock, scene, stage_config);
        Self::on_world(world, noise_seed)
    }

    /// The devices of `world` (its pipette mounted as it says).
    pub fn on_world(world: Arc<ImdWorld>, noise_seed: u64) -> Result<Self, DeviceError> {
        let holder = SampleHolder::default();
        Ok(Self {
            stage: SimImdStage::new(world.clone()),
            context: SimContextCameras::new(world.clone(), noise_seed)?,
            injector_manipulator: SimPipetteManipulator::new(world.clone()),
            injector: SimNanoInjector::new(world.clone(), holder.clone()),
            stereoscope: SimStereoscopeCamera {
                world: world.clone(),
                model: StereoscopeModel::default(),
                holder,
                frames: 0,
                noise_seed,
                lamp_flicker: 0.0,
            },
            world,
        })
    }

    /// The default table on virtual rig time (fast, reproducible).
    pub fn virtual_time(scene: ImdScene, noise_seed: u64) -> Result<Self, DeviceError> {
        Self::new(
            Arc::new(VirtualClock::default()),
            scene,
            ImdStageConfig::default(),
            noise_seed,
        )
    }

    /// The default table on the wall clock (the app's live rig).
    pub fn real_time(scene: ImdScene, noise_seed: u64) -> Result<Self, DeviceError> {
        Self::new(
            Arc::new(RealClock::default()),
            scene,
            ImdStageConfig::default(),
            noise_seed,
        )
    }
}
