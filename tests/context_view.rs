//! The context cameras' rendered frames of the optical table (seed 000 III-A "Sensing
//! configuration"): marker edges lie where `cv::projectPoints` puts them, the ArUco detector
//! finds the markers near their projected corners, the HD camera's jitter, determinism, speed.

use microinject::sim::imd::{ContextRenderer, ImdScene, project_table_points, render_context_view};
use microinject::vision::pose::MarkerDetector;
use nalgebra::{Point2, Point3, Vector2, Vector3};
use opencv::core::{self, Mat, Vec3b};
use opencv::prelude::*;
use std::time::Instant;

const IDS: [i32; 5] = [0, 1, 2, 10, 11];

/// Stage origins: the default placement and points within ±25 mm of it.
fn stage_origins(scene: &ImdScene) -> Vec<Vector3<f64>> {
    let o = scene.stage.table_from_stage_mm([0.0; 3]);
    [
        [0.0, 0.0],
        [25.0, 0.0],
        [-25.0, 10.0],
        [10.0, -25.0],
        [-18.0, 24.0],
    ]
    .iter()
    .map(|[x, y]| o + Vector3::new(*x, *y, 0.0))
    .collect()
}

/// The true corners of marker `id` with the stage origin at `origin`.
fn true_corners(scene: &ImdScene, id: i32, origin: &Vector3<f64>) -> [Point3<f64>; 4] {
    match scene.rig.static_marker(id) {
        Some(m) => m.corners_table_mm(),
        None => scene
            .rig
            .stage_marker(id)
            .expect("known id")
            .corners_table_mm(origin),
    }
}

/// What the detector made of one camera's frames over [`stage_origins`].
struct Survey {
    /// Corner errors in px against `project_table_points`.
    errors: Vec<f64>,
    /// (marker id, stage origin) of every marker not found.
    missing: Vec<(i32, Vector3<f64>)>,
}

fn survey(scene: &ImdScene, camera: usize, t_s: f64, speed: f64) -> Survey {
    let detector = MarkerDetector::new(&scene.rig.dictionary).expect("detector");
    let (mut errors, mut missing) = (Vec::new(), Vec::new());
    for (k, origin) in stage_origins(scene).iter().enumerate() {
        let frame =
            render_context_view(scene, camera, origin, t_s, speed, k as u64).expect("frame");
        let found = detector.detect(&frame).expect("detection");
        assert!(
            found.iter().all(|m| IDS.contains(&m.id)),
            "phantom marker in {found:?}"
        );
        for id in IDS {
            let Some(obs) = found.iter().find(|m| m.id == id) else {
                missing.push((id, *origin));
                continue;
            };
            let corners = true_corners(scene, id, origin);
            let truth =
                project_table_points(scene, camera, t_s, speed, &corners).expect("projection");
            errors.extend(
                obs.corners_px
                    .iter()
                    .zip(&truth)
                    .map(|(a, b)| (a - b).norm()),
            );
        }
    }
    Survey { errors, missing }
}

fn rms_max(errors: &[f64]) -> (f64, f64) {
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (rms, errors.iter().copied().fold(0.0, f64::max))
}

#[test]
fn hd_camera_finds_every_marker_within_0_3_px() {
    let scene = ImdScene::default();
    for (t_s, speed) in [(0.0, 0.0), (0.4, 8.0)] {
        let s = survey(&scene, 0, t_s, speed);
        let (rms, max) = rms_max(&s.errors);
        eprintln!("hd at {speed} mm/s: corner error RMS {rms:.3} px, max {max:.3} px");
        assert!(
            s.missing.is_empty(),
            "missing (id, stage origin): {:?}",
            s.missing
        );
        assert!(max < 0.3, "max corner error {max:.3} px");
    }
}

/// The USB cameras see the 50 mm markers at 25–50 px and the 30 mm stage markers at 18–28 px
/// (3–8 px per module); the corners, refined on the markers' outer edges, are still within a
/// fraction of a pixel (measured 0.20–0.26 px RMS, 0.6–0.8 px max).
#[test]
fn usb_cameras_find_the_markers_the_stage_leaves_in_view() {
    let scene = ImdScene::default();
    let detector = MarkerDetector::new(&scene.rig.dictionary).expect("detector");
    for camera in [1, 2] {
        let name = &scene.cameras[camera].intrinsics.name;
        let s = survey(&scene, camera, 0.0, 0.0);
        let (rms, max) = rms_max(&s.errors);
        eprintln!(
            "{name}: corner error RMS {rms:.3} px, max {max:.3} px; missing {:?}",
            s.missing
        );
        assert!(
            rms < 0.5 && max < 1.5,
            "{name}: RMS {rms:.3} px, max {max:.3} px"
        );
        let away = Vector3::new(5000.0, 0.0, 80.0);
        let clear = render_context_view(&scene, camera, &away, 0.0, 0.0, 0).expect("frame");
        let clear = detector.detect(&clear).expect("detection");
        for (id, origin) in &s.missing {
            if *id < 10 {
                assert!(
                    clear.iter().any(|m| m.id == *id),
                    "{name}: marker {id} is not hidden by the stage at {origin:?}"
                );
            }
        }
        let stage_misses = s.missing.iter().filter(|(id, _)| *id >= 10).count();
        assert!(
            stage_misses <= 2,
            "{name}: stage markers missed {stage_misses} times"
        );
    }
}

/// Bilinear sample of channel 0 at `p`.
fn sample(img: &Mat, p: Point2<f64>) -> f64 {
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0, p.y - y0);
    let g = |dx: i32, dy: i32| {
        let v = img
            .at_2d::<Vec3b>(y0 as i32 + dy, x0 as i32 + dx)
            .expect("inside the frame");
        f64::from(v[0])
    };
    g(0, 0) * (1.0 - fx) * (1.0 - fy)
        + g(1, 0) * fx * (1.0 - fy)
        + g(0, 1) * (1.0 - fx) * fy
        + g(1, 1) * fx * fy
}

/// The renderer's own accuracy, without the detector: along the middle half of each marker's
/// outer edge, the ink-to-paper crossing (50 % gray) of the noise-free, blurred frame lies on
/// the projected true edge.
#[test]
fn marker_edges_lie_where_project_points_puts_them() {
    let mut scene = ImdScene::default();
    for c in &mut scene.cameras {
        c.noise_sigma = 0.0;
    }
    let origins = stage_origins(&scene);
    for camera in 0..3 {
        let mut offsets = Vec::new();
        for origin in &origins[..2] {
            let frame = render_context_view(&scene, camera, origin, 0.0, 0.0, 0).expect("frame");
            for id in IDS {
                let c = true_corners(&scene, id, origin);
                let centre = Point3::from((c[0].coords + c[2].coords) / 2.0);
                let centre = project_table_points(&scene, camera, 0.0, 0.0, &[centre])
                    .expect("projection")[0];
                for e in 0..4 {
                    let (a, b) = (c[e], c[(e + 1) % 4]);
                    let along: Vec<Point3<f64>> = (0..=30)
                        .map(|k| a + (b - a) * (0.25 + f64::from(k) / 60.0))
                        .collect();
                    let px =
                        project_table_points(&scene, camera, 0.0, 0.0, &along).expect("projection");
                    for k in 1..px.len() - 1 {
                        let d = (px[k + 1] - px[k - 1]).normalize();
                        let mut n = Vector2::new(-d.y, d.x);
                        if n.dot(&(px[k] - centre)) < 0.0 {
                            n = -n;
                        }
                        let steps: Vec<(f64, f64)> = (-150..=150)
                            .map(|i| f64::from(i) * 0.02)
                            .map(|s| (s, sample(&frame, px[k] + n * s)))
                            .collect();
                        let crossing = steps.windows(2).find(|w| w[0].1 < 130.0 && w[1].1 >= 130.0);
                        let w = crossing.expect("an ink-to-paper edge");
                        let ((s0, v0), (_, v1)) = (w[0], w[1]);
                        offsets.push(s0 + (130.0 - v0) / (v1 - v0) * 0.02);
                    }
                }
            }
        }
        let (rms, max) = rms_max(&offsets);
        eprintln!(
            "{}: edge offset RMS {rms:.3} px, max {max:.3} px",
            scene.cameras[camera].intrinsics.name
        );
        assert!(
            rms < 0.06 && max < 0.2,
            "edge offsets RMS {rms:.3} px, max {max:.3} px"
        );
    }
}

#[test]
fn jitter_moves_static_markers_by_the_expected_amount() {
    let scene = ImdScene::default();
    let hd = &scene.cameras[0];
    let jitter = hd.jitter.clone().expect("the HD camera jitters");
    let corners: Vec<Point3<f64>> = scene
        .rig
        .static_markers
        .iter()
        .flat_map(|m| m.corners_table_mm())
        .collect();
    let still = project_table_points(&scene, 0, 0.0, 0.0, &corners).expect("projection");
    let speed = 5.0;
    for t in [0.0, 0.1, 0.23, 0.5] {
        let moved = project_table_points(&scene, 0, t, speed, &corners).expect("projection");
        // Small turns α about the camera's x axis and β about its y axis shift the image by
        // about f·(β, −α); distortion and off-axis terms change that by a few %.
        let amp = 1e-3 * jitter.mrad_per_mm_s * speed;
        let w = std::f64::consts::TAU * jitter.frequency_hz * t;
        let expected = Vector2::new(amp * (0.7 * w).cos(), -amp * w.sin()) * hd.intrinsics.fx;
        for (a, b) in still.iter().zip(&moved) {
            let shift = b - a;
            assert!(
                (shift - expected).norm() < 0.15 * expected.norm() + 0.05,
                "t {t}: shift {shift:?}, expected {expected:?}"
            );
        }
    }
    let origin = scene.stage.table_from_stage_mm([0.0; 3]);
    let a = render_context_view(&scene, 0, &origin, 0.0, 0.0, 7).expect("frame");
    let b = render_context_view(&scene, 0, &origin, 3.7, 0.0, 7).expect("frame");
    assert_eq!(
        differing_values(&a, &b),
        0,
        "a still stage gives the same HD frame at any time"
    );
    let c = render_context_view(&scene, 0, &origin, 3.7, 5.0, 7).expect("frame");
    assert!(
        differing_values(&a, &c) > 1000,
        "a moving stage shakes the HD camera"
    );
}

fn differing_values(a: &Mat, b: &Mat) -> i32 {
    let mut diff = Mat::default();
    core::absdiff(a, b, &mut diff).expect("absdiff");
    core::count_non_zero(&diff.reshape(1, 0).expect("reshape")).expect("count")
}

#[test]
fn frames_are_deterministic_per_seed() {
    let scene = ImdScene::default();
    let origin = scene.stage.table_from_stage_mm([0.0; 3]);
    for (camera, truth) in scene.cameras.iter().enumerate() {
        let frame =
            |seed| render_context_view(&scene, camera, &origin, 0.0, 0.0, seed).expect("frame");
        let (a, b, c) = (frame(1), frame(1), frame(2));
        let (w, h) = (
            truth.intrinsics.width as i32,
            truth.intrinsics.height as i32,
        );
        assert_eq!((a.cols(), a.rows(), a.typ()), (w, h, core::CV_8UC3));
        assert_eq!(differing_values(&a, &b), 0, "same seed, same frame");
        let changed = differing_values(&a, &c);
        assert!(
            changed > w * h,
            "another seed, other noise ({changed} values changed)"
        );
    }
}

#[test]
fn markers_out_of_view_or_behind_the_camera_are_skipped() {
    let scene = ImdScene::default();
    let detector = MarkerDetector::new(&scene.rig.dictionary).expect("detector");
    let far = Vector3::new(5000.0, 0.0, 79.2);
    let at_hd_camera = Vector3::from(scene.cameras[0].position_mm);
    let behind_hd_camera = at_hd_camera + Vector3::new(0.0, -100.0, 200.0);
    for origin in [far, at_hd_camera, behind_hd_camera] {
        let frame = render_context_view(&scene, 0, &origin, 0.0, 0.0, 3).expect("frame");
        let found = detector.detect(&frame).expect("detection");
        assert!(
            found.iter().all(|m| m.id < 10),
            "no stage marker is seen: {found:?}"
        );
    }
    assert!(
        render_context_view(&scene, 3, &far, 0.0, 0.0, 3).is_err(),
        "there is no camera 3"
    );
    assert!(
        project_table_points(&scene, 3, 0.0, 0.0, &[]).is_err(),
        "there is no camera 3"
    );
}

#[test]
fn render_time_per_camera() {
    let scene = ImdScene::default();
    let mut renderer = ContextRenderer::new(&scene).expect("renderer");
    let origin = scene.stage.table_from_stage_mm([0.0; 3]);
    for (camera, speed) in [(0, 0.0), (0, 5.0), (1, 5.0), (2, 5.0)] {
        let mut ms: Vec<f64> = (0..25)
            .map(|k| {
                let p = origin + Vector3::new(f64::from(k), 0.0, 0.0);
                let start = Instant::now();
                let frame = renderer
                    .render(camera, &p, 0.1 * f64::from(k), speed, k as u64)
                    .expect("frame");
                assert!(!frame.empty());
                start.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        let name = &scene.cameras[camera].intrinsics.name;
        eprintln!(
            "{name}, stage at {speed} mm/s: median {:.1} ms per frame",
            ms[ms.len() / 2]
        );
    }
}
