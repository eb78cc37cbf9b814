//! The trajectory experiment of seed 000 IV-A on the simulated IMD rig (issue 6 item 4): KF + BA
//! must beat the PnP baseline, with at least a 40 % cut of the per-axis error against the best
//! single camera's PnP and cross-axis jitter within 1.5 % of the travel.

use microinject::sim::imd::experiment::simulated_trajectory;
use microinject::tasks::Cancel;
use microinject::workflow::imd::trajectory_stats::score_trajectory;

#[test]
fn kf_ba_beats_pnp_on_the_seed_trajectory() {
    let record = simulated_trajectory(5000, 1, None, &Cancel::never(), &mut |_, _| {})
        .expect("trajectory runs on the simulated rig");
    let scores = score_trajectory(&record);
    println!("{scores}");
    assert!(scores.frames > 1500, "{} frames scored", scores.frames);
    assert_eq!(record.leg_directions.len(), 6);
    assert!(scores.kf_ba.axis_rms_mean_mm < scores.pnp.axis_rms_mean_mm);
    assert!(scores.error_reduction_pct >= 40.0, "{scores}");
    assert!(scores.kf_ba.jitter_pct <= 1.5, "{scores}");
    for (camera, pnp) in &scores.pnp_by_camera {
        assert!(
            scores.kf_ba.jitter_sd_mm < pnp.jitter_sd_mm,
            "camera {camera}: {scores}"
        );
    }
    let last = record.samples.last().expect("samples");
    assert!(
        (last.fused_mm - last.truth_mm).norm() < 0.5,
        "back at the origin: {last:?}"
    );
}
