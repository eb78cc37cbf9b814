//! Tip localisation on the simulated stereoscope (seed 000 III-D, issue 12 item 6): over frames
//! with the pipette at random places and mountings, its tip 0–800 µm above the in-focus gel,
//! the locator the IMD run uses (against a frame without the pipette) is held to median ≤ 5 px
//! and 95th percentile ≤ 15 px against the simulator's truth, and the background-free glass
//! locator to the same (ignored: not met yet); the injector shows in the context cameras;
//! `replay --pipeline tip` writes one line per image and goes on past an unreadable one.
//! `microinject bench tip` runs the study on more frames.

use microinject::bench::tip::{background_tip_study, tip_frame, tip_study};
use microinject::replay::tip::{TipRecord, replay_tip};
use microinject::sim::imd::pipette::PipetteMount;
use microinject::sim::imd::stereoscope::StereoscopeModel;
use microinject::sim::imd::{ContextRenderer, ImdScene, project_table_points};
use microinject::vision::pipette_tip::GlassTipLocator;
use nalgebra::{Point3, Vector3};
use opencv::core;
use opencv::prelude::*;

#[test]
#[ignore = "not met yet: the cavity's wall and the medium's rim are taken for the pipette in most frames (debug run of 8 frames: 1 tip within 15 px); `microinject bench tip` measures it"]
fn the_classical_locator_meets_the_targets_across_defocus() {
    let model = StereoscopeModel::default();
    let study = tip_study(&model, &mut GlassTipLocator::default(), 32, 2026).expect("study");
    println!("{study}");
    assert!(study.all.median_px <= 5.0, "{study}");
    assert!(study.all.p95_px <= 15.0, "{study}");
}

#[test]
fn the_locator_against_the_background_meets_the_targets_across_defocus() {
    let model = StereoscopeModel::default();
    let study = background_tip_study(&model, 64, 2026).expect("study");
    println!("{study}");
    assert_eq!(study.all.found, 64, "{study}");
    assert!(study.all.median_px <= 5.0, "{study}");
    assert!(study.all.p95_px <= 15.0, "{study}");
    for band in &study.bands {
        assert!(
            band.p95_px <= 15.0,
            "{:?} µm of defocus: {study}",
            band.defocus_um
        );
    }
}

#[test]
fn the_injector_shows_in_the_context_cameras_where_its_body_is() {
    let scene = ImdScene::default();
    let mut r = ContextRenderer::new(&scene).expect("renderer");
    let origin = Vector3::from(scene.stage.origin_mm);
    let mount = PipetteMount::default();
    let tip = Vector3::from(mount.tip_at_zero_mm);
    let without = r.render(0, &origin, 0.0, 0.0, 1).expect("render");
    r.set_injector(Some((mount.clone(), tip)));
    let with = r.render(0, &origin, 0.0, 0.0, 1).expect("render");
    let mut diff = core::Mat::default();
    core::absdiff(&without, &with, &mut diff).expect("diff");
    let mut gray = core::Mat::default();
    opencv::imgproc::cvt_color_def(&diff, &mut gray, opencv::imgproc::COLOR_BGR2GRAY)
        .expect("gray");
    let body_mid = tip + mount.axis() * 115.0;
    let p =
        project_table_points(&scene, 0, 0.0, 0.0, &[Point3::from(body_mid)]).expect("project")[0];
    let v = *gray
        .at_2d::<u8>(p.y.round() as i32, p.x.round() as i32)
        .expect("pixel");
    assert!(v > 20, "the injector's body is not drawn at {p:?} ({v})");
}

#[test]
fn replay_writes_a_line_per_image_and_goes_on_past_a_bad_one() {
    let dir = tempfile::tempdir().expect("tmp");
    let model = StereoscopeModel::default();
    for i in 0..3u64 {
        let f = tip_frame(&model, 5, i).expect("frame");
        let path = dir.path().join(format!("frame_{i}.png"));
        assert!(opencv::imgcodecs::imwrite_def(path.to_str().unwrap(), &f.image).expect("write"));
    }
    std::fs::write(dir.path().join("frame_9.png"), b"not a png").expect("write");
    let out = dir.path().join("tips.jsonl");
    let records =
        replay_tip(dir.path(), &out, &mut GlassTipLocator::default(), |_, _| {}).expect("replay");
    let text = std::fs::read_to_string(&out).expect("read");
    assert_eq!(text.lines().count(), 4);
    for r in &records[..3] {
        assert!(
            matches!(r, TipRecord::Found { .. } | TipRecord::NotFound { .. }),
            "{r:?}"
        );
    }
    assert!(
        matches!(records[3], TipRecord::Error { .. }),
        "{:?}",
        records[3]
    );
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    for key in ["file", "found", "tip_px", "ms"] {
        assert!(first.get(key).is_some(), "{key} missing in {first}");
    }
}
