//! `microinject bench pose`: the trajectory experiment of seed 000 IV-A on the simulated IMD rig
//! in virtual rig time, scored for PnP and KF + BA.

use crate::devices::VirtualClock;
use crate::devices::clock::Clock;
use crate::sim::imd::context_cameras::SimContextCameras;
use crate::sim::imd::{ImdScene, ImdStageConfig, ImdWorld, SimImdStage};
use crate::tasks::Cancel;
use crate::workflow::imd::trajectory::{
    StageTruth, TrajectoryRecord, TrajectorySettings, run_trajectory,
};
use nalgebra::Vector3;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Stage speed during the experiment, µm/s (one 4.62 mm leg in about 4.9 s).
pub const TRAJECTORY_SPEED_UM_S: f64 = 1_000.0;

struct WorldTruth(Arc<ImdWorld>);

impl StageTruth for WorldTruth {
    fn stage_origin_mm(&self, t_s: f64) -> Vector3<f64> {
        self.0
            .stage_origin_mm_at(Duration::from_secs_f64(t_s.max(0.0)))
    }
}

/// Run the experiment on the default simulated table with `steps_per_axis` steps per leg.
pub fn simulated_trajectory(
    steps_per_axis: u32,
    noise_seed: u64,
) -> anyhow::Result<TrajectoryRecord> {
    let clock: Arc<dyn Clock> = Arc::new(VirtualClock::default());
    let stage_config = ImdStageConfig {
        vmax_um_s: TRAJECTORY_SPEED_UM_S,
        ..ImdStageConfig::default()
    };
    let world = ImdWorld::new(clock, ImdScene::default(), stage_config);
    let mut stage = SimImdStage::new(world.clone());
    let mut cameras = SimContextCameras::new(world.clone(), noise_seed)?;
    let settings = TrajectorySettings {
        steps_per_axis,
        ..TrajectorySettings::default()
    };
    let truth = WorldTruth(world);
    let record = run_trajectory(
        &mut stage,
        &mut cameras,
        &truth,
        &settings,
        &Cancel::never(),
        &mut |leg, legs| {
            tracing::info!("trajectory leg {leg}/{legs}");
        },
    )?;
    Ok(record)
}

/// Print both pipelines' scores.
pub fn run(steps_per_axis: u32, seed: u64) -> anyhow::Result<()> {
    let t = Instant::now();
    let record = simulated_trajectory(steps_per_axis, seed)?;
    let wall = t.elapsed().as_secs_f64();
    let rig_s = record.samples.last().map_or(0.0, |s| s.t_s);
    println!(
        "trajectory: {} steps x {} um per axis, X, Y, Z out and back at {} mm/s; {} frames from 3 context cameras over {rig_s:.1} s of rig time ({wall:.1} s wall)",
        record.settings.steps_per_axis,
        record.settings.step_um,
        TRAJECTORY_SPEED_UM_S / 1000.0,
        record.samples.len()
    );
    print!(
        "{}",
        crate::workflow::imd::trajectory_stats::score_trajectory(&record)
    );
    Ok(())
}
