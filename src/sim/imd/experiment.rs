//! The trajectory experiment of seed 000 IV-A run on the default simulated table in virtual rig
//! time, with the world's truth to score against (for `microinject bench pose`, its test and the
//! IMD window's Fig. 6 plot).

use super::context_cameras::SimContextCameras;
use super::{ImdScene, ImdStageConfig, ImdWorld, SimImdStage};
use crate::devices::VirtualClock;
use crate::devices::clock::Clock;
use crate::devices::context_cameras::ContextCameras;
use crate::tasks::Cancel;
use crate::workflow::imd::recording::Recording;
use crate::workflow::imd::trajectory::{
    StageTruth, TrajectoryError, TrajectoryRecord, TrajectorySettings, run_trajectory,
};
use nalgebra::Vector3;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Stage speed during the experiment, µm/s (one 4.62 mm leg in about 4.9 s).
pub const TRAJECTORY_SPEED_UM_S: f64 = 1_000.0;

/// The simulated world as the experiment's ground truth.
pub struct WorldTruth(pub Arc<ImdWorld>);

impl StageTruth for WorldTruth {
    fn stage_origin_mm(&self, t_s: f64) -> Vector3<f64> {
        self.0
            .stage_origin_mm_at(Duration::from_secs_f64(t_s.max(0.0)))
    }
}

/// Run the experiment with `steps_per_axis` steps per leg, recording every frame under `record`
/// when given (the layout `replay --pipeline pose` reads); `cancel` stops it.
pub fn simulated_trajectory(
    steps_per_axis: u32,
    noise_seed: u64,
    record: Option<&Path>,
    cancel: &Cancel,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TrajectoryRecord, TrajectoryError> {
    let clock: Arc<dyn Clock> = Arc::new(VirtualClock::default());
    let stage_config = ImdStageConfig {
        vmax_um_s: TRAJECTORY_SPEED_UM_S,
        ..ImdStageConfig::default()
    };
    let world = ImdWorld::new(clock, ImdScene::default(), stage_config);
    let mut stage = SimImdStage::new(world.clone());
    let cameras = SimContextCameras::new(world.clone(), noise_seed)?;
    let settings = TrajectorySettings {
        steps_per_axis,
        ..TrajectorySettings::default()
    };
    let truth = WorldTruth(world);
    let mut cameras: Box<dyn ContextCameras> = match record {
        Some(dir) => Box::new(Recording::new(cameras, dir)?),
        None => Box::new(cameras),
    };
    run_trajectory(
        &mut stage,
        cameras.as_mut(),
        &truth,
        &settings,
        cancel,
        progress,
    )
}
