//! The simulated rig assembled from the simulator's parts, for tests that watch the simulated
//! world from outside while a workflow drives the device roles: seed 001 Table 1's stage,
//! manipulator and injector on one world, its microscope camera over a MAM, and the referee.
//! Injection point B and the pixel scale come from the simulator's truth here (a test may read
//! it); a run on a lab's rig takes them from the journal (`runtime::headless`).

// Each test target that includes this file uses a part of it.
#![allow(dead_code)]

use microinject::devices::Clock;
use microinject::layout::MamLayout;
use microinject::runtime::headless::yolk_params_at;
use microinject::sim::devices::camera::SimCamera;
use microinject::sim::devices::{SimRig, SimRigConfig, SimWorld};
use microinject::sim::referee::Referee;
use microinject::sim::{CameraModel, Illumination, Scene, SceneOptions};
use microinject::workflow::batch::BatchParams;
use microinject::workflow::calibration::StageFromPixel;
use microinject::workflow::frames::CameraFrames;
use microinject::workflow::{InjectionPoints, RigDevices};
use std::path::PathBuf;
use std::sync::Arc;

/// The simulated rig ready for a batch run, with the world behind it.
pub struct SimBench {
    /// The interlocked devices on the rig clock.
    pub rig: RigDevices,
    /// The simulated microscope camera on the same world.
    pub frames: CameraFrames<SimCamera>,
    /// The world the devices move (the simulator's truth).
    pub world: Arc<SimWorld>,
    /// The judgement after the run, from the true yolks.
    pub referee: Referee,
    /// A and B from the simulated needle mounting, the camera model's scale, defaults else.
    pub params: BatchParams,
}

/// The default simulated rig on `clock` over `layout` populated from `seed`, with groove
/// (1, 1) in view and the needle at standby A.
pub fn sim_bench(
    layout: &MamLayout,
    seed: u64,
    clock: Arc<dyn Clock>,
    image_dir: PathBuf,
) -> SimBench {
    let config = SimRigConfig::default();
    let points = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let sim = SimRig::new(Arc::clone(&clock), config);
    let world = Arc::clone(&sim.world);
    let scene = Scene::generate(layout, seed, &SceneOptions::default());
    let referee = Referee::new(Arc::clone(&world), layout, &scene);
    let model = CameraModel::default();
    let scale = StageFromPixel::isotropic(model.um_per_px);
    let camera = SimCamera::new(Arc::clone(&world), scene, model, Illumination::BrightField);
    let frames = CameraFrames::new(camera, Arc::clone(&clock));
    let rig = RigDevices::new(
        Box::new(sim.stage),
        Box::new(sim.manipulator),
        Box::new(sim.injector),
        points,
    )
    .with_clock(clock);
    SimBench {
        rig,
        frames,
        world,
        referee,
        params: BatchParams::new(points, scale, yolk_params_at(&scale), image_dir),
    }
}

/// [`sim_bench`] on a fresh virtual clock.
pub fn sim_bench_virtual(layout: &MamLayout, seed: u64, image_dir: PathBuf) -> SimBench {
    let clock: Arc<dyn Clock> = Arc::new(microinject::devices::VirtualClock::default());
    sim_bench(layout, seed, clock, image_dir)
}
