//! The pinhole-and-distortion camera of OpenCV's calib3d, used the same way by PnP and bundle
//! adjustment: camera poses as Rodrigues rotation + translation (`camera_from_table`), points
//! projected with `projectPoints` (and its Jacobian), poses found with `solvePnP`.

use super::rig::CameraIntrinsics;
use crate::vision::error::{CvContext, VisionError};
use nalgebra::{
    DMatrix, Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use opencv::calib3d;
use opencv::core::{self, Mat, Vector};
use opencv::prelude::*;

/// A camera's pose, `camera_from_table`: X_cam = R(rvec)·X_table + tvec (mm, OpenCV axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    /// Rodrigues rotation vector, rad.
    pub rvec: Vector3<f64>,
    /// Translation, mm.
    pub tvec: Vector3<f64>,
}

impl CameraPose {
    /// The pose as an isometry, `camera_from_table`.
    pub fn camera_from_table(&self) -> Isometry3<f64> {
        let rotation = UnitQuaternion::from_scaled_axis(self.rvec);
        Isometry3::from_parts(Translation3::from(self.tvec), rotation)
    }

    /// The pose of an isometry `camera_from_table`.
    pub fn from_isometry(camera_from_table: &Isometry3<f64>) -> Self {
        Self {
            rvec: camera_from_table.rotation.scaled_axis(),
            tvec: camera_from_table.translation.vector,
        }
    }

    /// The rotation matrix R.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_scaled_axis(self.rvec)
    }

    /// The camera's optical centre in the table frame, mm.
    pub fn centre_table_mm(&self) -> Vector3<f64> {
        -(self.rotation().transpose() * self.tvec)
    }
}

fn camera_matrix(c: &CameraIntrinsics) -> Result<Mat, VisionError> {
    let k = c.camera_matrix();
    let rows: Vec<[f64; 3]> = (0..3).map(|r| [k[(r, 0)], k[(r, 1)], k[(r, 2)]]).collect();
    Mat::from_slice_2d(&rows).op("camera matrix")
}

fn distortion(c: &CameraIntrinsics) -> Result<Mat, VisionError> {
    Mat::from_slice(&c.distortion())
        .op("distortion vector")
        .map(|m| m.clone_pointee())
}

fn vec3(v: &Vector3<f64>) -> Result<Mat, VisionError> {
    Mat::from_slice(v.as_slice())
        .op("pose vector")
        .map(|m| m.clone_pointee())
}

fn points3(points: &[Point3<f64>]) -> Vector<core::Point3d> {
    points
        .iter()
        .map(|p| core::Point3d::new(p.x, p.y, p.z))
        .collect()
}

fn points2(points: &[Point2<f64>]) -> Vector<core::Point2d> {
    points
        .iter()
        .map(|p| core::Point2d::new(p.x, p.y))
        .collect()
}

/// Table points projected into camera `c` at `pose`, and the Jacobian of the pixel coordinates
/// (rows u₀, v₀, u₁, …) with respect to (rvec, tvec), 2N × 6.
pub fn project_with_jacobian(
    c: &CameraIntrinsics,
    pose: &CameraPose,
    points: &[Point3<f64>],
) -> Result<(Vec<Point2<f64>>, DMatrix<f64>), VisionError> {
    const OP: &str = "projectPoints";
    let mut image = Vector::<core::Point2d>::new();
    let mut jac = Mat::default();
    calib3d::project_points(
        &points3(points),
        &vec3(&pose.rvec)?,
        &vec3(&pose.tvec)?,
        &camera_matrix(c)?,
        &distortion(c)?,
        &mut image,
        &mut jac,
        0.0,
    )
    .op(OP)?;
    let px = image.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let rows = jac.rows() as usize;
    let mut j = DMatrix::zeros(rows, 6);
    for r in 0..rows {
        for col in 0..6 {
            j[(r, col)] = *jac.at_2d::<f64>(r as i32, col as i32).op(OP)?;
        }
    }
    Ok((px, j))
}

/// Table points projected into camera `c` at `pose`.
pub fn project(
    c: &CameraIntrinsics,
    pose: &CameraPose,
    points: &[Point3<f64>],
) -> Result<Vec<Point2<f64>>, VisionError> {
    Ok(project_with_jacobian(c, pose, points)?.0)
}

/// `solvePnP` with `flags` (e.g. `SOLVEPNP_IPPE`), polished by `solvePnPRefineLM`; `None` when
/// OpenCV finds no pose. Object points in their own frame (mm), image points in px.
pub fn solve_pnp(
    c: &CameraIntrinsics,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    flags: i32,
) -> Result<Option<CameraPose>, VisionError> {
    const OP: &str = "solvePnP";
    let (k, d) = (camera_matrix(c)?, distortion(c)?);
    let (obj, img) = (points3(object), points2(image));
    let mut rvec = Mat::default();
    let mut tvec = Mat::default();
    if !calib3d::solve_pnp(&obj, &img, &k, &d, &mut rvec, &mut tvec, false, flags).op(OP)? {
        return Ok(None);
    }
    let criteria =
        core::TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 20, 1e-10)
            .op(OP)?;
    calib3d::solve_pnp_refine_lm(&obj, &img, &k, &d, &mut rvec, &mut tvec, criteria).op(OP)?;
    let read = |m: &Mat| -> Result<Vector3<f64>, VisionError> {
        let v: Vec<f64> = (0..3)
            .map(|i| m.at::<f64>(i).copied())
            .collect::<Result<_, _>>()
            .op(OP)?;
        Ok(Vector3::new(v[0], v[1], v[2]))
    };
    Ok(Some(CameraPose {
        rvec: read(&rvec)?,
        tvec: read(&tvec)?,
    }))
}
