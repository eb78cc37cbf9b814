//! Bundle adjustment of seed 000 eq. 2–3: camera extrinsics and the stage markers' pose refined
//! together by Levenberg–Marquardt (the `levenberg-marquardt` crate), minimising the squared
//! reprojection error e_ij = p_ij − p̂_ij(X_i, C_j) of every marker corner i seen by camera j
//! (w_ij = 1 when the marker was detected in that view, else 0). The static markers' table
//! coordinates are known and fix the gauge; the stage markers move rigidly with the stage
//! origin, a 3-D translation (the stage does not rotate), so their poses are three unknowns.

use super::aruco::MarkerObservation;
use super::geometry::{CameraPose, project_with_jacobian};
use super::rig::{CameraIntrinsics, PoseRig};
use crate::vision::error::VisionError;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Owned, Point3, Vector3};

/// One camera frame in the adjustment: the camera, its starting pose, whether the pose is an
/// unknown, and what it saw.
#[derive(Clone, Debug)]
pub struct BundleView<'a> {
    /// The camera's intrinsics (fixed).
    pub camera: &'a CameraIntrinsics,
    /// Starting pose (the solution if `pose_is_free` is false).
    pub pose: CameraPose,
    /// Whether the adjustment may move this camera.
    pub pose_is_free: bool,
    /// The markers detected in the frame.
    pub markers: &'a [MarkerObservation],
}

/// The adjusted poses, the stage origin, and how well they fit.
#[derive(Clone, Debug)]
pub struct BundleSolution {
    /// The views' camera poses, in the order given.
    pub poses: Vec<CameraPose>,
    /// The stage origin in the table frame, mm, when any stage marker was seen.
    pub stage_mm: Option<Vector3<f64>>,
    /// Covariance of `stage_mm` (mm²) from σ²(JᵀJ)⁻¹, σ² the residual variance per coordinate.
    pub stage_cov: Option<Matrix3<f64>>,
    /// Root-mean-square reprojection error per corner coordinate, px.
    pub rms_px: f64,
    /// Number of corner coordinates (residuals).
    pub residuals: usize,
}

struct Problem<'a> {
    rig: &'a PoseRig,
    views: Vec<BundleView<'a>>,
    estimate_stage: bool,
    params: DVector<f64>,
}

/// Where each view's free pose sits in the parameter vector.
fn pose_offsets(views: &[BundleView<'_>]) -> Vec<Option<usize>> {
    let mut next = 0;
    views
        .iter()
        .map(|v| {
            v.pose_is_free.then(|| {
                next += 6;
                next - 6
            })
        })
        .collect()
}

impl Problem<'_> {
    fn n_poses(&self) -> usize {
        6 * self.views.iter().filter(|v| v.pose_is_free).count()
    }

    fn pose(&self, view: usize, offset: Option<usize>) -> CameraPose {
        match offset {
            Some(o) => CameraPose {
                rvec: self.params.fixed_rows::<3>(o).into(),
                tvec: self.params.fixed_rows::<3>(o + 3).into(),
            },
            None => self.views[view].pose,
        }
    }

    fn stage(&self) -> Vector3<f64> {
        if self.estimate_stage {
            self.params.fixed_rows::<3>(self.n_poses()).into()
        } else {
            Vector3::zeros()
        }
    }

    /// The table corners of each usable marker of a view, and whether it rides on the stage.
    fn corners(&self, view: usize) -> Vec<([Point3<f64>; 4], bool, &MarkerObservation)> {
        let stage = self.stage();
        self.views[view]
            .markers
            .iter()
            .filter_map(|m| {
                if let Some(s) = self.rig.static_marker(m.id) {
                    Some((s.corners_table_mm(), false, m))
                } else if self.estimate_stage {
                    self.rig
                        .stage_marker(m.id)
                        .map(|s| (s.corners_table_mm(&stage), true, m))
                } else {
                    None
                }
            })
            .collect()
    }

    /// Residuals and, when asked, the Jacobian of the residuals.
    fn evaluate(&self, with_jacobian: bool) -> Result<(DVector<f64>, DMatrix<f64>), VisionError> {
        let offsets = pose_offsets(&self.views);
        let n = self.params.len();
        let mut res = Vec::new();
        let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
        for (v, offset) in offsets.iter().enumerate() {
            let pose = self.pose(v, *offset);
            let rot = pose.rotation();
            for (corners, on_stage, obs) in self.corners(v) {
                let (px, jac) = project_with_jacobian(self.views[v].camera, &pose, &corners)?;
                for (k, (seen, projected)) in obs.corners_px.iter().zip(&px).enumerate() {
                    let error = seen - projected;
                    for axis in 0..2 {
                        let r = 2 * k + axis;
                        res.push(error[axis]);
                        if !with_jacobian {
                            continue;
                        }
                        let mut row = Vec::new();
                        if let Some(o) = offset {
                            row.extend((0..6).map(|c| (o + c, -jac[(r, c)])));
                        }
                        if on_stage {
                            let dt =
                                nalgebra::RowVector3::new(jac[(r, 3)], jac[(r, 4)], jac[(r, 5)]);
                            let d_stage = dt * rot.matrix();
                            row.extend((0..3).map(|c| (self.n_poses() + c, -d_stage[c])));
                        }
                        rows.push(row);
                    }
                }
            }
        }
        let residuals = DVector::from_vec(res);
        let mut jacobian = DMatrix::zeros(if with_jacobian { residuals.len() } else { 0 }, n);
        for (r, row) in rows.iter().enumerate() {
            for &(c, value) in row {
                jacobian[(r, c)] = value;
            }
        }
        Ok((residuals, jacobian))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.params.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.params.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.evaluate(false).ok().map(|(r, _)| r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.evaluate(true).ok().map(|(_, j)| j)
    }
}

/// Smallest residual standard deviation used for the covariance, px (corner refinement is not
/// better than this, whatever a tiny problem's fit says).
const MIN_SIGMA_PX: f64 = 0.05;

/// Adjust `views` (eq. 3). `stage_start_mm` seeds the stage origin; `None` leaves the stage out
/// (only camera poses are refined). Fails only when OpenCV fails; a problem with fewer
/// residuals than unknowns returns the starting values with an infinite `rms_px`.
pub fn adjust(
    rig: &PoseRig,
    views: Vec<BundleView<'_>>,
    stage_start_mm: Option<Vector3<f64>>,
) -> Result<BundleSolution, VisionError> {
    let sees_stage = views
        .iter()
        .any(|v| v.markers.iter().any(|m| rig.stage_marker(m.id).is_some()));
    let estimate_stage = stage_start_mm.is_some() && sees_stage;
    let mut params = Vec::new();
    for v in views.iter().filter(|v| v.pose_is_free) {
        params.extend(v.pose.rvec.iter().chain(v.pose.tvec.iter()));
    }
    if estimate_stage {
        params.extend(stage_start_mm.unwrap_or_default().iter());
    }
    let problem = Problem {
        rig,
        views,
        estimate_stage,
        params: DVector::from_vec(params),
    };
    let (residuals, _) = problem.evaluate(false)?;
    let n = problem.params.len();
    let problem = if residuals.len() > n && n > 0 {
        let (problem, _report) = LevenbergMarquardt::new()
            .with_patience(50)
            .minimize(problem);
        problem
    } else {
        problem
    };
    let (residuals, jacobian) = problem.evaluate(true)?;
    let m = residuals.len();
    let rss = residuals.norm_squared();
    let rms_px = if m > 0 {
        (rss / m as f64).sqrt()
    } else {
        f64::INFINITY
    };
    let sigma2 = if m > n {
        (rss / (m - n) as f64).max(MIN_SIGMA_PX.powi(2))
    } else {
        f64::INFINITY
    };
    let offsets = pose_offsets(&problem.views);
    let poses = (0..problem.views.len())
        .map(|v| problem.pose(v, offsets[v]))
        .collect();
    let (stage_mm, stage_cov) = if estimate_stage && m > n {
        let info = jacobian.transpose() * &jacobian;
        let cov = info.pseudo_inverse(1e-12).ok().map(|c| {
            let s = problem.n_poses();
            Matrix3::from_fn(|r, c2| sigma2 * c[(s + r, s + c2)])
        });
        (Some(problem.stage()), cov)
    } else {
        (None, None)
    };
    Ok(BundleSolution {
        poses,
        stage_mm,
        stage_cov,
        rms_px,
        residuals: m,
    })
}
