//! Contact by frame difference on the simulated IMD rig (seed 000 III-D, Fig. 5): the pipette
//! lowered onto the gel in 5 µm steps stops within 20 µm of first contact (the simulator's
//! truth), and over more than a hundred approaches with sensor noise and a flickering lamp no
//! contact is reported before the tip touches the gel, nor on approaches that end above it.
//! Frames are 320 × 256 px at 6 µm/px around the target (the 200 × 200 px region fits) so that
//! the test stays fast.

use microinject::devices::clock::{Clock, VirtualClock};
use microinject::devices::{Manipulator, MoveSpeed};
use microinject::sim::imd::pipette::PipetteMount;
use microinject::sim::imd::pipette::gel::indentation_um;
use microinject::sim::imd::rig::SimImdRig;
use microinject::sim::imd::stereoscope::StereoscopeModel;
use microinject::sim::imd::{ImdScene, ImdStageConfig, ImdWorld};
use microinject::tasks::Cancel;
use microinject::workflow::imd::contact::{ContactError, ContactSettings, approach_until_contact};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// A rig with the holder's top face in the focal plane, the gel's centre on the optical axis,
/// the pipette's tip above it, small stereoscope frames and a lamp flickering by ± 2 %.
fn rig(seed: u64) -> SimImdRig {
    let mut scene = ImdScene::default();
    let g = microinject::sim::imd::stereoscope::SampleHolder::default().gel_offset_mm;
    scene.stage.origin_mm = [-g[0], -g[1], scene.focal_plane_z_mm];
    scene.stage.yaw_deg = 0.0;
    let mount = PipetteMount {
        tip_at_zero_mm: [0.0, 0.0, scene.focal_plane_z_mm + 0.1],
        ..PipetteMount::default()
    };
    let clock: Arc<dyn Clock> = Arc::new(VirtualClock::default());
    let world = ImdWorld::with_pipette(clock, scene, ImdStageConfig::default(), mount);
    let mut rig = SimImdRig::on_world(world, seed).expect("rig");
    rig.stereoscope.set_model(StereoscopeModel {
        width: 320,
        height: 256,
        ..StereoscopeModel::default()
    });
    rig.stereoscope.set_lamp_flicker(0.02);
    rig
}

fn depth_now(rig: &SimImdRig) -> f64 {
    let now = rig.world.clock().now();
    indentation_um(
        rig.stereoscope.holder(),
        &rig.world.stage_origin_mm_at(now),
        &rig.world.pipette_tip_mm_at(now),
    )
}

fn tip_px(rig: &SimImdRig) -> [f64; 2] {
    let tip = rig.world.pipette_tip_mm_at(rig.world.clock().now());
    rig.stereoscope.model().px_from_table_mm([tip.x, tip.y])
}

#[test]
fn approaches_stop_within_20_um_of_first_contact_and_never_before_it() {
    let mut rig = rig(7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let settings = ContactSettings::default();
    let (mut worst, mut frames) = (0.0f64, 0usize);
    for trial in 0..110 {
        // A fresh start: the tip 15–120 µm above the gel, within ±0.3 mm of the axis; the
        // target handed to the frame difference off the true tip by up to 15 px, as a tip
        // located in the image would be.
        let gap_um = rng.random_range(15.0..120.0);
        let start = [
            rng.random_range(-300.0..300.0),
            rng.random_range(-300.0..300.0),
            -100.0 + gap_um,
        ];
        rig.injector_manipulator
            .move_to_um(start, MoveSpeed::Fast, &Cancel::never())
            .expect("start");
        assert_eq!(depth_now(&rig), 0.0, "trial {trial} starts touching");
        let t = tip_px(&rig);
        let target = [
            t[0] + rng.random_range(-15.0..15.0),
            t[1] + rng.random_range(-15.0..15.0),
        ];
        let outcome = approach_until_contact(
            &mut rig.injector_manipulator,
            &mut rig.stereoscope,
            target,
            &settings,
            &Cancel::never(),
        )
        .unwrap_or_else(|e| panic!("trial {trial} (gap {gap_um:.1} µm): {e}"));
        let depth = depth_now(&rig);
        frames += outcome.differences.len() + 1;
        assert!(
            depth > 0.0,
            "trial {trial}: false contact {gap_um:.1} µm above the gel after {:.0} µm: {:?}",
            outcome.travel_um,
            outcome.differences.last()
        );
        assert!(
            depth <= 20.0,
            "trial {trial}: stopped {depth:.1} µm past first contact"
        );
        worst = worst.max(depth);
    }
    println!("110 approaches, {frames} frames: deepest stop {worst:.1} µm past first contact");
}

#[test]
fn approaches_that_end_above_the_gel_report_no_contact() {
    let mut rig = rig(8);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    for trial in 0..20 {
        let gap_um = rng.random_range(80.0..150.0);
        let start = [rng.random_range(-300.0..300.0), 0.0, -100.0 + gap_um];
        rig.injector_manipulator
            .move_to_um(start, MoveSpeed::Fast, &Cancel::never())
            .expect("start");
        let settings = ContactSettings {
            max_travel_um: gap_um - 20.0,
            ..ContactSettings::default()
        };
        let target = tip_px(&rig);
        let r = approach_until_contact(
            &mut rig.injector_manipulator,
            &mut rig.stereoscope,
            target,
            &settings,
            &Cancel::never(),
        );
        assert!(
            matches!(r, Err(ContactError::NoContact { .. })),
            "trial {trial}: {r:?}"
        );
        assert_eq!(depth_now(&rig), 0.0);
    }
}
