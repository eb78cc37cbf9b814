//! The injection stage of seed 000 III-D on the simulated IMD rig, through the device roles:
//! from the true tip (the locator does not meet its target yet), the pipette
//! lowered until the frame difference at the tip sees the gel give way, the device delivered
//! by the nano injector and the pipette withdrawn; the simulator's truth judges where the
//! device went. After Stop nothing moves and the device stays in the pipette.

use microinject::devices::clock::{Clock, VirtualClock};
use microinject::sim::imd::pipette::PipetteMount;
use microinject::sim::imd::pipette::gel::indentation_um;
use microinject::sim::imd::rig::SimImdRig;
use microinject::sim::imd::{ImdScene, ImdStageConfig, ImdWorld};
use microinject::tasks::Cancel;
use microinject::workflow::imd::contact::{ContactSettings, approach_until_contact};
use microinject::workflow::imd::injection::{InjectionSettings, inject_and_retract};
use std::sync::Arc;

fn rig(gap_um: f64) -> SimImdRig {
    let mut scene = ImdScene::default();
    let g = microinject::sim::imd::stereoscope::SampleHolder::default().gel_offset_mm;
    scene.stage.origin_mm = [-g[0], -g[1], scene.focal_plane_z_mm];
    scene.stage.yaw_deg = 0.0;
    let mount = PipetteMount {
        tip_at_zero_mm: [-0.35, -0.2, scene.focal_plane_z_mm + gap_um * 1e-3],
        ..PipetteMount::default()
    };
    let clock: Arc<dyn Clock> = Arc::new(VirtualClock::default());
    let world = ImdWorld::with_pipette(clock, scene, ImdStageConfig::default(), mount);
    SimImdRig::on_world(world, 3).expect("rig")
}

#[test]
fn the_device_is_delivered_into_the_gel_at_the_contact_point() {
    let mut rig = rig(250.0);
    let cancel = Cancel::never();
    // The target is the true tip: the classical locator does not meet its target yet
    // (tests/pipette_tip.rs); this test is about contact and delivery.
    let now = rig.world.clock().now();
    let truth = rig.world.pipette_tip_mm_at(now);
    let target_px = rig.stereoscope.model().px_from_table_mm([truth.x, truth.y]);
    let started = rig.world.clock().now();
    let contact = approach_until_contact(
        &mut rig.injector_manipulator,
        &mut rig.stereoscope,
        target_px,
        &ContactSettings::default(),
        &cancel,
    )
    .expect("contact");
    let now = rig.world.clock().now();
    let depth = indentation_um(
        rig.stereoscope.holder(),
        &rig.world.stage_origin_mm_at(now),
        &rig.world.pipette_tip_mm_at(now),
    );
    assert!(
        depth > 0.0 && depth <= 20.0,
        "contact stop {depth:.1} µm deep"
    );
    let settings = InjectionSettings::default();
    let done = inject_and_retract(
        &mut rig.injector_manipulator,
        &mut rig.injector,
        &settings,
        &cancel,
    )
    .expect("injection");
    let rig_s = (rig.world.clock().now() - started).as_secs_f64();
    let deliveries = rig.world.deliveries();
    assert_eq!(deliveries.len(), 1);
    let d = &deliveries[0];
    assert!(d.device_released && d.into_gel, "{d:?}");
    assert!(
        (d.depth_um - depth - settings.insert_um).abs() < 2.0,
        "{d:?}"
    );
    let end = rig.world.clock().now();
    let tip_after = rig.world.pipette_tip_mm_at(end);
    assert!(tip_after.z > 80.0 + 1.5, "not withdrawn: {tip_after:?}");
    println!(
        "contact after {:.0} µm, {depth:.1} µm deep; device {:.1} µm deep; approach, injection and withdrawal {rig_s:.1} s of rig time; {done:?}",
        contact.travel_um, d.depth_um
    );
}

#[test]
fn after_stop_nothing_moves_and_the_device_stays_in_the_pipette() {
    let mut rig = rig(0.0);
    let stop = microinject::tasks::StopSignal::new();
    let cancel = stop.token();
    stop.raise();
    let before = rig.world.pipette_tip_mm_at(rig.world.clock().now());
    let r = inject_and_retract(
        &mut rig.injector_manipulator,
        &mut rig.injector,
        &InjectionSettings::default(),
        &cancel,
    );
    assert!(r.is_err(), "{r:?}");
    assert!(rig.world.deliveries().is_empty());
    let after = rig.world.pipette_tip_mm_at(rig.world.clock().now());
    assert_eq!(before, after);
}
