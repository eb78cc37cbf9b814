//! Coarse positioning of seed 000 III-A on the simulated IMD rig (issue 6 item 3): from random
//! placements of the stage on the table (offset, mounting angle, step scale) the stage origin is
//! brought to the target within 0.5 cm on the fused estimate and, by the simulator's truth, far
//! closer; with the markers covered mid-run the stage is halted and the task stops.

use microinject::devices::context_cameras::{ContextCameras, ContextFrame};
use microinject::devices::{DeviceError, Manipulator};
use microinject::sim::imd::ImdScene;
use microinject::sim::imd::rig::SimImdRig;
use microinject::tasks::Cancel;
use microinject::vision::pose::PoseRig;
use microinject::workflow::imd::stage_alignment::{AlignmentError, AlignmentSettings, align_stage};
use nalgebra::Vector2;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use std::time::Duration;

#[test]
fn stage_reaches_the_target_from_random_placements() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let settings = AlignmentSettings::default();
    let mut times = Vec::new();
    for trial in 0..5 {
        let mut scene = ImdScene::default();
        scene.stage.origin_mm[0] = rng.random_range(-18.0..-8.0);
        scene.stage.origin_mm[1] = rng.random_range(-8.0..4.0);
        scene.stage.yaw_deg = rng.random_range(-6.0..6.0);
        scene.stage.step_scale = [
            rng.random_range(0.97..1.03),
            rng.random_range(0.97..1.03),
            1.0,
        ];
        let mut rig = SimImdRig::virtual_time(scene, trial).expect("rig");
        let outcome = align_stage(
            &mut rig.stage,
            &mut rig.context,
            &settings,
            &Cancel::never(),
            &mut |_, _| {},
        )
        .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        let now = rig.world.clock().now();
        let truth = rig.world.stage_origin_mm_at(now);
        let true_error =
            (Vector2::new(truth.x, truth.y) - Vector2::from(settings.target_mm)).norm();
        println!(
            "trial {trial}: {:.1} s rig time, {} corrections, estimate off target {:.3} mm, truly off {true_error:.3} mm",
            outcome.rig_time_s, outcome.corrections, outcome.remaining_mm
        );
        assert!(outcome.remaining_mm <= settings.macro_tolerance_mm);
        assert!(true_error < 0.3, "trial {trial}: {true_error} mm");
        assert!(!rig.stage.is_moving().unwrap());
        times.push(outcome.rig_time_s);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "median stage alignment rig time {:.1} s (seed 000 Table I: 30.5 s)",
        times[2]
    );
}

/// Context cameras whose view goes blank (a hand over the stage) from rig time `blank_from_s`.
struct Covered<C> {
    inner: C,
    blank_from_s: f64,
}

impl<C: ContextCameras> ContextCameras for Covered<C> {
    fn pose_rig(&self) -> &PoseRig {
        self.inner.pose_rig()
    }
    fn next_frame(&mut self, cancel: &Cancel) -> Result<ContextFrame, DeviceError> {
        let mut frame = self.inner.next_frame(cancel)?;
        if frame.t_s >= self.blank_from_s {
            frame
                .image
                .set_to_def(&opencv::core::Scalar::all(90.0))
                .expect("blank");
        }
        Ok(frame)
    }
}

#[test]
fn lost_markers_halt_the_stage_and_stop_the_alignment() {
    let rig = SimImdRig::virtual_time(ImdScene::default(), 3).expect("rig");
    let SimImdRig {
        world,
        mut stage,
        context,
        ..
    } = rig;
    let mut covered = Covered {
        inner: context,
        blank_from_s: 2.0,
    };
    let err = align_stage(
        &mut stage,
        &mut covered,
        &AlignmentSettings::default(),
        &Cancel::never(),
        &mut |_, _| {},
    )
    .expect_err("must stop");
    let AlignmentError::MarkersLost { lost_s, t_s } = err else {
        panic!("expected MarkersLost, got {err}");
    };
    assert!(
        lost_s < 0.7 && t_s < 2.8,
        "lost {lost_s} s, declared at {t_s} s"
    );
    assert!(
        !stage.is_moving().unwrap(),
        "stage still moving after the loss"
    );
    let now = world.clock().now();
    world.clock().sleep(Duration::from_secs(1));
    assert_eq!(
        world.stage_origin_mm_at(now),
        world.stage_origin_mm_at(world.clock().now())
    );
}
