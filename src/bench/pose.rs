//! `microinject bench pose`: the trajectory experiment of seed 000 IV-A on the simulated IMD rig
//! in virtual rig time, scored for PnP and KF + BA.

use crate::sim::imd::experiment::{TRAJECTORY_SPEED_UM_S, simulated_trajectory};
use crate::tasks::Cancel;
use crate::workflow::imd::trajectory_stats::score_trajectory;
use std::path::Path;
use std::time::Instant;

/// Print both pipelines' scores.
pub fn run(steps_per_axis: u32, seed: u64, record: Option<&Path>) -> anyhow::Result<()> {
    let t = Instant::now();
    let record = simulated_trajectory(
        steps_per_axis,
        seed,
        record,
        &Cancel::never(),
        &mut |leg, legs| {
            tracing::info!("trajectory leg {leg}/{legs}");
        },
    )?;
    let wall = t.elapsed().as_secs_f64();
    let rig_s = record.samples.last().map_or(0.0, |s| s.t_s);
    println!(
        "trajectory: {} steps x {} um per axis, X, Y, Z out and back at {} mm/s; {} frames from 3 context cameras over {rig_s:.1} s of rig time ({wall:.1} s wall)",
        record.settings.steps_per_axis,
        record.settings.step_um,
        TRAJECTORY_SPEED_UM_S / 1000.0,
        record.samples.len()
    );
    print!("{}", score_trajectory(&record));
    Ok(())
}
