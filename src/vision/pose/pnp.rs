//! The baseline of seed 000 IV-A: Perspective-n-Point from one camera's ArUco detections. A
//! camera's pose comes from the static markers it sees (their corners are coplanar: IPPE), and
//! each stage marker's pose from its own four corners (IPPE_SQUARE); the stage origin is the
//! mean of what the stage markers say.

use super::aruco::MarkerObservation;
use super::geometry::{CameraPose, solve_pnp};
use super::rig::{CameraIntrinsics, PoseRig, marker_corners_local_mm};
use crate::vision::error::VisionError;
use nalgebra::{Point2, Point3, Vector3};
use opencv::calib3d;

/// The camera's `camera_from_table` pose from the static markers seen in one frame, or `None`
/// when it sees none.
pub fn camera_pose_from_static(
    rig: &PoseRig,
    camera: &CameraIntrinsics,
    markers: &[MarkerObservation],
) -> Result<Option<CameraPose>, VisionError> {
    let mut object: Vec<Point3<f64>> = Vec::new();
    let mut image: Vec<Point2<f64>> = Vec::new();
    for m in markers {
        if let Some(s) = rig.static_marker(m.id) {
            object.extend(s.corners_table_mm());
            image.extend(m.corners_px);
        }
    }
    if object.is_empty() {
        return Ok(None);
    }
    solve_pnp(camera, &object, &image, calib3d::SOLVEPNP_IPPE)
}

/// Number of static markers among `markers`.
pub fn static_markers_seen(rig: &PoseRig, markers: &[MarkerObservation]) -> usize {
    markers
        .iter()
        .filter(|m| rig.static_marker(m.id).is_some())
        .count()
}

/// The stage origin in the table frame (mm) from one frame by PnP of the stage markers it
/// shows, taken together as one rigid target (their corners relative to the stage origin are
/// known from the rig file), the camera at `pose`; `None` when no stage marker was seen.
pub fn stage_origin_pnp(
    rig: &PoseRig,
    camera: &CameraIntrinsics,
    pose: &CameraPose,
    markers: &[MarkerObservation],
) -> Result<Option<Vector3<f64>>, VisionError> {
    let mut object: Vec<Point3<f64>> = Vec::new();
    let mut image: Vec<Point2<f64>> = Vec::new();
    for m in markers {
        if let Some(s) = rig.stage_marker(m.id) {
            object.extend(s.corners_table_mm(&Vector3::zeros()));
            image.extend(m.corners_px);
        }
    }
    if object.is_empty() {
        return Ok(None);
    }
    let coplanar = object.iter().all(|p| (p.z - object[0].z).abs() < 1e-9);
    let flags = match (object.len(), coplanar) {
        (4, _) => calib3d::SOLVEPNP_IPPE_SQUARE,
        (_, true) => calib3d::SOLVEPNP_IPPE,
        (_, false) => calib3d::SOLVEPNP_SQPNP,
    };
    if flags == calib3d::SOLVEPNP_IPPE_SQUARE {
        let side = (object[1] - object[0]).norm();
        let centre = object.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 4.0;
        object = marker_corners_local_mm(side).map(Point3::from).to_vec();
        let Some(marker) = solve_pnp(camera, &object, &image, flags)? else {
            return Ok(None);
        };
        let table_from_camera = pose.camera_from_table().inverse();
        let at = table_from_camera * Point3::from(marker.tvec);
        return Ok(Some(at.coords - centre));
    }
    let Some(stage_in_camera) = solve_pnp(camera, &object, &image, flags)? else {
        return Ok(None);
    };
    let table_from_camera = pose.camera_from_table().inverse();
    Ok(Some(
        (table_from_camera * Point3::from(stage_in_camera.tvec)).coords,
    ))
}
