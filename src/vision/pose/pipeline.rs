//! The pose pipeline of seed 000 III-A, frame by frame in time order: detect the ArUco markers,
//! then (a) the PnP baseline from the camera's first pose, and (b) bundle adjustment of this
//! camera's pose and the stage origin (eq. 2–3), fused by the Kalman filter (eq. 1). The live
//! rig, `microinject bench pose` and `microinject replay --pipeline pose` all run this.
//!
//! Start-up: frames are held until every camera has seen the static markers (or 1 s has passed
//! and at least one has); then one bundle adjustment over the latest frame of every camera finds
//! all camera extrinsics and the stage origin together. After that each frame refines its own
//! camera's pose (the HD camera's mount jitters under motion) and measures the stage.

use super::aruco::{MarkerDetector, MarkerObservation};
use super::bundle::{BundleView, adjust};
use super::geometry::CameraPose;
use super::kalman::{KalmanTuning, StageKalman, Update};
use super::pnp::{camera_pose_from_static, stage_origin_pnp, static_markers_seen};
use super::rig::PoseRig;
use crate::vision::error::VisionError;
use nalgebra::{Matrix3, Vector3};
use opencv::core::Mat;

/// The fused stage estimate after one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEstimate {
    /// Frame time, s.
    pub t_s: f64,
    /// The camera whose frame this was (index into the rig's cameras).
    pub camera: usize,
    /// KF + BA stage origin in the table frame, mm.
    pub stage_mm: Vector3<f64>,
    /// Its covariance, mm².
    pub stage_cov: Matrix3<f64>,
    /// The PnP baseline from this frame alone, when the frame showed a stage marker.
    pub pnp_mm: Option<Vector3<f64>>,
    /// Whether this frame's bundle-adjusted measurement was fused (false: none, or gated out).
    pub fused: bool,
}

/// What one frame gave.
#[derive(Clone, Debug, Default)]
pub struct FrameReport {
    /// The markers detected, sorted by id.
    pub markers: Vec<MarkerObservation>,
    /// Detected ids the rig file does not list (ignored).
    pub unknown_ids: Vec<i32>,
    /// The fused estimate, once the pipeline has started.
    pub estimate: Option<PoseEstimate>,
    /// This frame's camera pose after the frame (bundle-adjusted), once known.
    pub camera_pose: Option<CameraPose>,
}

/// Longest wait for every camera before starting with those that saw the static markers.
const STARTUP_WAIT_S: f64 = 1.0;

/// The pose pipeline's state.
pub struct PosePipeline {
    rig: PoseRig,
    detector: MarkerDetector,
    /// Each camera's latest detections before start-up (the start-up adjustment's input).
    latest: Vec<Option<Vec<MarkerObservation>>>,
    pnp_pose: Vec<Option<CameraPose>>,
    ba_pose: Vec<Option<CameraPose>>,
    kf: StageKalman,
    started: bool,
    first_frame_s: Option<f64>,
}

impl PosePipeline {
    /// A pipeline for `rig` (already checked by [`PoseRig::check`]).
    pub fn new(rig: PoseRig, tuning: KalmanTuning) -> Result<Self, VisionError> {
        let detector = MarkerDetector::new(&rig.dictionary)?;
        let n = rig.cameras.len();
        Ok(Self {
            rig,
            detector,
            latest: vec![None; n],
            pnp_pose: vec![None; n],
            ba_pose: vec![None; n],
            kf: StageKalman::new(tuning),
            started: false,
            first_frame_s: None,
        })
    }

    /// The rig this pipeline works on.
    pub fn rig(&self) -> &PoseRig {
        &self.rig
    }

    /// The bundle-adjusted pose of each camera, once known.
    pub fn camera_poses(&self) -> &[Option<CameraPose>] {
        &self.ba_pose
    }

    /// The fused stage origin predicted to time `t_s`, with its covariance.
    pub fn estimate_at(&self, t_s: f64) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        self.kf.position_at(t_s)
    }

    /// Time of the last fused measurement, s.
    pub fn last_fused_s(&self) -> Option<f64> {
        self.kf.last_update_s()
    }

    /// Detect the markers in camera `camera`'s frame taken at `t_s`, then run
    /// [`PosePipeline::process_markers`].
    pub fn process_frame(
        &mut self,
        camera: usize,
        t_s: f64,
        image: &Mat,
    ) -> Result<FrameReport, VisionError> {
        let markers = self.detector.detect(image)?;
        self.process_markers(camera, t_s, markers)
    }

    /// One frame's detections, in time order across cameras.
    pub fn process_markers(
        &mut self,
        camera: usize,
        t_s: f64,
        detected: Vec<MarkerObservation>,
    ) -> Result<FrameReport, VisionError> {
        let rig = &self.rig;
        let known = |m: &MarkerObservation| {
            rig.static_marker(m.id).is_some() || rig.stage_marker(m.id).is_some()
        };
        let unknown_ids = detected
            .iter()
            .filter(|m| !known(m))
            .map(|m| m.id)
            .collect();
        let markers: Vec<MarkerObservation> = detected.into_iter().filter(|m| known(m)).collect();
        let Some(intrinsics) = self.rig.cameras.get(camera).cloned() else {
            return Err(VisionError::InvalidParams {
                op: "pose pipeline",
                reason: format!("camera index {camera} is not in the rig file"),
            });
        };
        self.first_frame_s.get_or_insert(t_s);
        if self.pnp_pose[camera].is_none() && static_markers_seen(&self.rig, &markers) >= 2 {
            self.pnp_pose[camera] = camera_pose_from_static(&self.rig, &intrinsics, &markers)?;
        }
        let pnp_mm = match &self.pnp_pose[camera] {
            Some(pose) => stage_origin_pnp(&self.rig, &intrinsics, pose, &markers)?,
            None => None,
        };
        let fused = if self.started {
            self.measure(camera, t_s, &markers)?
        } else {
            self.latest[camera] = Some(markers.clone());
            self.try_start(t_s, pnp_mm)?;
            if !self.started {
                return Ok(FrameReport {
                    markers,
                    unknown_ids,
                    estimate: None,
                    camera_pose: None,
                });
            }
            true
        };
        let estimate = self
            .kf
            .position_at(t_s)
            .map(|(stage_mm, stage_cov)| PoseEstimate {
                t_s,
                camera,
                stage_mm,
                stage_cov,
                pnp_mm,
                fused,
            });
        let camera_pose = self.ba_pose[camera];
        Ok(FrameReport {
            markers,
            unknown_ids,
            estimate,
            camera_pose,
        })
    }

    /// The start-up bundle adjustment over the latest frame of every camera with a pose.
    fn try_start(&mut self, t_s: f64, pnp_mm: Option<Vector3<f64>>) -> Result<(), VisionError> {
        let ready = self.pnp_pose.iter().filter(|p| p.is_some()).count();
        let waited = t_s - self.first_frame_s.unwrap_or(t_s);
        if ready == 0 || (ready < self.rig.cameras.len() && waited < STARTUP_WAIT_S) {
            return Ok(());
        }
        let Some(stage_start) = pnp_mm.or_else(|| self.any_pnp_stage()) else {
            return Ok(());
        };
        let cams: Vec<usize> = (0..self.rig.cameras.len())
            .filter(|&c| self.pnp_pose[c].is_some())
            .collect();
        let empty = Vec::new();
        let views = cams
            .iter()
            .map(|&c| BundleView {
                camera: &self.rig.cameras[c],
                pose: self.pnp_pose[c].unwrap_or_else(|| unreachable!("filtered above")),
                pose_is_free: true,
                markers: self.latest[c].as_ref().unwrap_or(&empty),
            })
            .collect();
        let solution = adjust(&self.rig, views, Some(stage_start))?;
        let (Some(stage), Some(cov)) = (solution.stage_mm, solution.stage_cov) else {
            return Ok(());
        };
        for (k, &c) in cams.iter().enumerate() {
            self.ba_pose[c] = Some(solution.poses[k]);
        }
        self.kf.update(t_s, stage, cov);
        self.started = true;
        Ok(())
    }

    /// The PnP stage origin from any camera's latest frame.
    fn any_pnp_stage(&self) -> Option<Vector3<f64>> {
        (0..self.rig.cameras.len()).find_map(|c| {
            let pose = self.pnp_pose[c].as_ref()?;
            let markers = self.latest[c].as_ref()?;
            stage_origin_pnp(&self.rig, &self.rig.cameras[c], pose, markers)
                .ok()
                .flatten()
        })
    }

    /// Per-frame bundle adjustment of this camera's pose and the stage origin, fused by the KF;
    /// true when a stage measurement was fused.
    fn measure(
        &mut self,
        camera: usize,
        t_s: f64,
        markers: &[MarkerObservation],
    ) -> Result<bool, VisionError> {
        let pose = match (self.ba_pose[camera], self.pnp_pose[camera]) {
            (Some(p), _) | (None, Some(p)) => p,
            (None, None) => return Ok(false),
        };
        let free = static_markers_seen(&self.rig, markers) >= 2;
        let prior = self.kf.position_at(t_s).map(|(p, _)| p);
        let view = BundleView {
            camera: &self.rig.cameras[camera],
            pose,
            pose_is_free: free,
            markers,
        };
        let solution = adjust(&self.rig, vec![view], prior)?;
        if free && solution.rms_px.is_finite() {
            self.ba_pose[camera] = Some(solution.poses[0]);
        }
        let (Some(z), Some(r)) = (solution.stage_mm, solution.stage_cov) else {
            return Ok(false);
        };
        let update = self.kf.update(t_s, z, r);
        if update == Update::Rejected {
            tracing::debug!(camera, t_s, "stage measurement gated out");
        }
        Ok(update == Update::Accepted)
    }
}
