//! The simulated microscope camera on the simulated rig: what it shows follows the stage,
//! the manipulator, the focus and the illumination (seed 001 Fig. 7).

use microinject::devices::{Camera, Manipulator, MoveSpeed, XyStage};
use microinject::layout::{MamLayout, SampleKind};
use microinject::sim::devices::camera::SimCamera;
use microinject::sim::devices::{SimRig, SimRigConfig};
use microinject::sim::{CameraModel, Illumination, Scene, SceneOptions};
use microinject::tasks::Cancel;
use opencv::core::{self, Mat};
use opencv::prelude::*;
use std::sync::Arc;
use std::time::Duration;

fn layout() -> MamLayout {
    MamLayout::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/layouts/mam-seed001.toml"
    ))
    .expect("seed layout loads")
}

/// A rig whose stage starts with well (m, n) on the optical axis, and its camera.
fn rig_at(well: (u32, u32)) -> (SimRig, SimCamera) {
    let layout = layout();
    let mut config = SimRigConfig::default();
    let c = layout.well_center_um(well.0, well.1);
    config.stage_start_um = [
        config.dish_origin_um[0] + c[0],
        config.dish_origin_um[1] + c[1],
    ];
    let rig = SimRig::virtual_time(config);
    let scene = Scene::generate(&layout, 21, &SceneOptions::default());
    let camera = SimCamera::new(
        Arc::clone(&rig.world),
        scene,
        CameraModel::default(),
        Illumination::BrightField,
    );
    (rig, camera)
}

fn mean_gray(img: &Mat) -> f64 {
    let m = core::mean(img, &core::no_array()).expect("mean");
    (m[0] + m[1] + m[2]) / 3.0
}

fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
    let mut diff = Mat::default();
    core::absdiff(a, b, &mut diff).expect("absdiff");
    core::norm(&diff, core::NORM_INF, &core::no_array()).expect("norm")
}

#[test]
fn frame_shows_the_well_under_the_optical_axis() {
    let (_rig, mut camera) = rig_at((3, 2));
    assert_eq!(camera.name(), "microscope camera (simulated)");
    assert_eq!(camera.resolution(), (1280, 1024));
    let (frame, truth) = camera.grab_with_truth().expect("grab");
    assert_eq!(
        (frame.image.cols(), frame.image.rows(), frame.image.typ()),
        (1280, 1024, core::CV_8UC3)
    );
    assert_eq!(truth.specimens.len(), 1);
    let s = &truth.specimens[0];
    assert_eq!((s.well, s.kind), ((3, 2), SampleKind::Embryo));
    assert!((s.target_px[0] - 640.0).abs() < 120.0 && (s.target_px[1] - 512.0).abs() < 120.0);
    assert_eq!(
        truth.needle_tip_px, None,
        "the needle starts at standby point A"
    );
}

#[test]
fn stage_move_brings_the_next_well_into_view() {
    let (mut rig, mut camera) = rig_at((1, 7));
    let (_, before) = camera.grab_with_truth().expect("grab");
    assert_eq!(before.specimens[0].kind, SampleKind::LarvaHeadUp);
    let p = rig.stage.position_um().expect("position");
    rig.stage
        .move_to_um([p[0] + 4000.0, p[1] + 4.0 * 4000.0], &Cancel::never())
        .expect("move");
    let (_, after) = camera.grab_with_truth().expect("grab");
    assert_eq!(after.specimens.len(), 1);
    assert_eq!(
        (after.specimens[0].well, after.specimens[0].kind),
        ((5, 8), SampleKind::LarvaHeadDown)
    );
}

#[test]
fn needle_at_injection_point_appears_at_the_image_centre() {
    let (mut rig, mut camera) = rig_at((2, 4));
    let (standby, _) = camera.grab_with_truth().expect("grab");
    let b = SimRigConfig::default().needle_tip_at_axis_um;
    rig.manipulator
        .move_to_um(b, MoveSpeed::Fast, &Cancel::never())
        .expect("move to B");
    let (at_b, truth) = camera.grab_with_truth().expect("grab");
    let tip = truth.needle_tip_px.expect("tip in view");
    assert!(
        (tip[0] - 640.0).abs() < 1.0 && (tip[1] - 512.0).abs() < 1.0,
        "{tip:?}"
    );
    let mut diff = Mat::default();
    core::absdiff(&standby.image, &at_b.image, &mut diff).expect("absdiff");
    // Where the needle crosses bare agarose, left of the chorion (about 1.1 mm across, centred
    // on the tip): over the darker embryo the glass's shadow takes less off in gray levels.
    let mean_in = |rect| {
        let roi = Mat::roi(&diff, rect).expect("roi");
        core::mean(&roi, &core::no_array()).expect("mean")[0]
    };
    let on_needle = mean_in(core::Rect::new(150, 497, 230, 30));
    let beside_it = mean_in(core::Rect::new(150, 700, 230, 30));
    assert!(
        on_needle > 20.0 && beside_it < 6.0,
        "the needle changes the picture by {on_needle:.1} gray levels, noise by {beside_it:.1}"
    );
}

#[test]
fn frames_carry_rig_time_and_fresh_noise() {
    let (rig, mut camera) = rig_at((6, 5));
    let (a, truth_a) = camera.grab_with_truth().expect("grab");
    rig.world.clock().sleep(Duration::from_millis(40));
    let (b, truth_b) = camera.grab_with_truth().expect("grab");
    assert!((b.timestamp_ms - a.timestamp_ms - 40.0).abs() < 1e-6);
    assert_eq!(truth_a, truth_b);
    assert!(
        max_abs_diff(&a.image, &b.image) > 0.0,
        "sensor noise changes per frame"
    );
}

#[test]
fn illumination_and_focus_change_the_picture() {
    let (rig, mut camera) = rig_at((4, 3));
    let bright = camera.grab().expect("grab").image;
    camera.set_illumination(Illumination::DarkBackground);
    assert_eq!(camera.illumination(), Illumination::DarkBackground);
    let dark = camera.grab().expect("grab").image;
    assert!(mean_gray(&bright) > 150.0 && mean_gray(&dark) < 60.0);
    camera.set_illumination(Illumination::BrightField);
    rig.world.set_focus_um(600.0);
    let blurred = camera.grab().expect("grab").image;
    assert_eq!(camera.view().focus_error_um, 600.0);
    assert!((mean_gray(&blurred) - mean_gray(&bright)).abs() < 5.0);
    assert!(max_abs_diff(&blurred, &bright) > 40.0);
}
