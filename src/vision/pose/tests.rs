//! PnP, bundle adjustment and the pipeline on synthetic detections: the default simulated
//! table's true corners projected into each camera, with Gaussian corner noise.

use super::aruco::MarkerObservation;
use super::bundle::{BundleView, adjust};
use super::geometry::{CameraPose, project};
use super::kalman::KalmanTuning;
use super::pipeline::PosePipeline;
use super::pnp::{camera_pose_from_static, stage_origin_pnp};
use crate::sim::imd::ImdScene;
use nalgebra::{Point2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// What camera `cam` of `scene` sees with the stage origin at `stage`, corners perturbed by
/// `sigma_px`.
fn observe(
    scene: &ImdScene,
    cam: usize,
    stage: &Vector3<f64>,
    sigma_px: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<MarkerObservation> {
    let truth = CameraPose::from_isometry(&scene.cameras[cam].camera_from_table());
    let noise = Normal::new(0.0, sigma_px.max(1e-12)).unwrap();
    let mut out = Vec::new();
    let statics = scene
        .rig
        .static_markers
        .iter()
        .map(|m| (m.id, m.corners_table_mm()));
    let stages = scene
        .rig
        .stage_markers
        .iter()
        .map(|m| (m.id, m.corners_table_mm(stage)));
    for (id, corners) in statics.chain(stages) {
        let px = project(&scene.rig.cameras[cam], &truth, &corners).unwrap();
        let corners_px: [Point2<f64>; 4] = std::array::from_fn(|k| {
            Point2::new(px[k].x + noise.sample(rng), px[k].y + noise.sample(rng))
        });
        out.push(MarkerObservation { id, corners_px });
    }
    out
}

#[test]
fn pnp_recovers_camera_and_stage_from_exact_corners() {
    let scene = ImdScene::default();
    let stage = scene.stage.table_from_stage_mm([0.0; 3]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for cam in 0..3 {
        let obs = observe(&scene, cam, &stage, 0.0, &mut rng);
        let intr = &scene.rig.cameras[cam];
        let pose = camera_pose_from_static(&scene.rig, intr, &obs)
            .unwrap()
            .unwrap();
        let truth = CameraPose::from_isometry(&scene.cameras[cam].camera_from_table());
        assert!(
            (pose.centre_table_mm() - truth.centre_table_mm()).norm() < 1e-3,
            "camera {cam}"
        );
        let s = stage_origin_pnp(&scene.rig, intr, &pose, &obs)
            .unwrap()
            .unwrap();
        assert!((s - stage).norm() < 1e-3, "camera {cam}: {s} vs {stage}");
    }
}

#[test]
fn bundle_adjustment_over_three_cameras_beats_pnp_of_each() {
    let scene = ImdScene::default();
    let stage = scene.stage.table_from_stage_mm([1_000.0, -2_000.0, 500.0]);
    let (mut pnp_err, mut ba_err) = (0.0, 0.0);
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let obs: Vec<_> = (0..3)
            .map(|c| observe(&scene, c, &stage, 0.15, &mut rng))
            .collect();
        let poses: Vec<CameraPose> = (0..3)
            .map(|c| {
                camera_pose_from_static(&scene.rig, &scene.rig.cameras[c], &obs[c])
                    .unwrap()
                    .unwrap()
            })
            .collect();
        let pnp: Vec<Vector3<f64>> = (0..3)
            .map(|c| {
                stage_origin_pnp(&scene.rig, &scene.rig.cameras[c], &poses[c], &obs[c])
                    .unwrap()
                    .unwrap()
            })
            .collect();
        pnp_err += pnp.iter().map(|p| (p - stage).norm()).sum::<f64>() / 3.0;
        let views = (0..3)
            .map(|c| BundleView {
                camera: &scene.rig.cameras[c],
                pose: poses[c],
                pose_is_free: true,
                markers: &obs[c],
            })
            .collect();
        let sol = adjust(&scene.rig, views, Some(pnp[0])).unwrap();
        let s = sol.stage_mm.unwrap();
        ba_err += (s - stage).norm();
        assert!(sol.rms_px < 0.3, "rms {}", sol.rms_px);
        let cov = sol.stage_cov.unwrap();
        assert!(cov.trace() > 0.0 && cov.trace() < 1.0, "{cov}");
    }
    let (pnp_err, ba_err) = (pnp_err / 20.0, ba_err / 20.0);
    assert!(
        ba_err < 0.5 * pnp_err,
        "BA {ba_err:.4} mm vs PnP {pnp_err:.4} mm"
    );
}

#[test]
fn pipeline_starts_after_every_camera_reported_and_tracks_a_move() {
    let scene = ImdScene::default();
    let mut pipeline = PosePipeline::new(scene.rig.clone(), KalmanTuning::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut last = None;
    for k in 0..300 {
        let t = k as f64 / 90.0;
        let cam = k % 3;
        let stage = scene.stage.table_from_stage_mm([1_000.0 * t, 0.0, 0.0]);
        let obs = observe(&scene, cam, &stage, 0.15, &mut rng);
        let report = pipeline.process_markers(cam, t, obs).unwrap();
        if k < 2 {
            assert!(
                report.estimate.is_none(),
                "frame {k} started before every camera was seen"
            );
        }
        if let Some(e) = report.estimate {
            last = Some((e.stage_mm, stage));
        }
    }
    let (est, truth) = last.unwrap();
    assert!((est - truth).norm() < 0.1, "{est} vs {truth}");
}

#[test]
fn unknown_marker_ids_are_reported_and_ignored() {
    let scene = ImdScene::default();
    let mut pipeline = PosePipeline::new(scene.rig.clone(), KalmanTuning::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let stage = scene.stage.table_from_stage_mm([0.0; 3]);
    let mut obs = observe(&scene, 0, &stage, 0.1, &mut rng);
    let mut stray = obs[0].clone();
    stray.id = 33;
    obs.push(stray);
    let report = pipeline.process_markers(0, 0.0, obs).unwrap();
    assert_eq!(report.unknown_ids, vec![33]);
    assert!(report.markers.iter().all(|m| m.id != 33));
}
