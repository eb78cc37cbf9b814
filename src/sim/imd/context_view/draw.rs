//! Drawing on the ideal canvas of a context camera (seed 000 III-A "Sensing configuration",
//! Fig. 2): the canvas camera, the ArUco markers on their white paper warped by plane
//! homographies from textures whose texel covers about a pixel, the stage block with the sample
//! holder, and anti-aliased convex fills.

use super::camera::mat3;
use super::{HOLDER, INK, OP, PAPER, STAGE_SIDE, STAGE_TOP};
use crate::sim::imd::scene::ImdScene;
use crate::vision::error::{CvContext, VisionError};
use crate::vision::pose::aruco::MarkerDetector;
use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector3};
use opencv::core::{self, Mat, Point, Rect, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::HashMap;

/// White paper around each printed marker, in modules.
const QUIET_MODULES: i32 = 2;
/// Half side of the sample holder on the stage, mm.
const HOLDER_HALF_MM: f64 = 12.0;
/// Margin of the stage top around its markers' paper, mm.
const STAGE_MARGIN_MM: f64 = 8.0;
/// Points closer to the camera plane than this (mm) count as behind the camera.
const NEAR_MM: f64 = 1.0;

pub(super) struct Markers {
    pub(super) detector: MarkerDetector,
    /// Modules across a marker, its black border included.
    pub(super) modules: i32,
    /// Textures by (id, texels per module).
    pub(super) textures: HashMap<(i32, i32), Mat>,
}

/// The canvas camera: K shifted to the canvas and the camera pose.
pub(super) struct View {
    pub(super) k: Matrix3<f64>,
    pub(super) pose: Isometry3<f64>,
}

impl View {
    /// The camera-frame matrix of a plane: texel `(i, j)` ↦ `plane · (i, j, 1)` in the table
    /// frame (columns: the texel steps and the texel-0 point) ↦ that matrix `· (i, j, 1)`.
    pub(super) fn plane(&self, plane: &Matrix3<f64>) -> Matrix3<f64> {
        let mut m = self.pose.rotation.to_rotation_matrix().into_inner() * plane;
        let t = m.column(2) + self.pose.translation.vector;
        m.set_column(2, &t);
        m
    }

    /// The canvas pixel of a table point, or `None` behind the camera.
    pub(super) fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        let c = self.pose * p;
        (c.z > NEAR_MM).then(|| {
            let q = self.k * c.coords;
            Point2::new(q.x / q.z, q.y / q.z)
        })
    }
}

impl Markers {
    /// Draws marker `id` with true corners `corners` (TL, TR, BR, BL) on its paper.
    pub(super) fn draw(
        &mut self,
        canvas: &mut Mat,
        view: &View,
        id: i32,
        corners: &[Point3<f64>; 4],
    ) -> Result<(), VisionError> {
        let px: Option<Vec<Point2<f64>>> = corners.iter().map(|c| view.project(c)).collect();
        let Some(px) = px else {
            return Ok(());
        };
        // Texels per module ≈ the module's size in px along the shorter edge: a texel covers at
        // least a pixel, so bilinear sampling draws each edge as a one-pixel ramp.
        let edge = (0..4)
            .map(|k| (px[(k + 1) % 4] - px[k]).norm())
            .fold(f64::MAX, f64::min);
        let m = ((edge / f64::from(self.modules)).floor() as i32).clamp(1, 48);
        let tex = match self.textures.entry((id, m)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let bits = self.detector.marker_image(id, self.modules * m)?;
                let mut inked = Mat::default();
                bits.convert_to(&mut inked, core::CV_8U, (PAPER - INK) / 255.0, INK)
                    .op(OP)?;
                let (q, mut tex) = (QUIET_MODULES * m, Mat::default());
                let paper = Scalar::all(PAPER);
                core::copy_make_border(&inked, &mut tex, q, q, q, q, core::BORDER_CONSTANT, paper)
                    .op(OP)?;
                e.insert(tex)
            }
        };
        let n = f64::from(self.modules * m);
        let (ex, ey) = ((corners[1] - corners[0]) / n, (corners[3] - corners[0]) / n);
        let o = corners[0].coords + (0.5 - f64::from(QUIET_MODULES * m)) * (ex + ey);
        draw_plane(canvas, tex, &Matrix3::from_columns(&[ex, ey, o]), view)
    }

    /// Draws the stage block (a prism from the table up to the stage top around the stage
    /// markers), the sample holder on it and the stage markers, the stage origin at `origin`.
    pub(super) fn draw_stage(
        &mut self,
        canvas: &mut Mat,
        view: &View,
        scene: &ImdScene,
        origin: &Vector3<f64>,
    ) -> Result<(), VisionError> {
        let grow = f64::from(self.modules + 2 * QUIET_MODULES) / f64::from(self.modules);
        let (mut lo, mut hi) = ([-HOLDER_HALF_MM; 2], [HOLDER_HALF_MM; 2]);
        for m in &scene.rig.stage_markers {
            let c = Vector3::from(m.offset_mm);
            for p in m.corners_table_mm(&Vector3::zeros()) {
                let p = c + (p.coords - c) * grow;
                lo = [
                    lo[0].min(p.x - STAGE_MARGIN_MM),
                    lo[1].min(p.y - STAGE_MARGIN_MM),
                ];
                hi = [
                    hi[0].max(p.x + STAGE_MARGIN_MM),
                    hi[1].max(p.y + STAGE_MARGIN_MM),
                ];
            }
        }
        let quad = |lo: [f64; 2], hi: [f64; 2], z: f64| {
            [
                [lo[0], lo[1]],
                [hi[0], lo[1]],
                [hi[0], hi[1]],
                [lo[0], hi[1]],
            ]
            .map(|[x, y]| Point3::new(origin.x + x, origin.y + y, z))
        };
        let block = quad(lo, hi, origin.z).into_iter().chain(quad(lo, hi, 0.0));
        let block: Option<Vec<Point2<f64>>> = block.map(|p| view.project(&p)).collect();
        let holder =
            quad([-HOLDER_HALF_MM; 2], [HOLDER_HALF_MM; 2], origin.z).map(|p| view.project(&p));
        if let Some(px) = block {
            fill_convex(canvas, &px, STAGE_SIDE)?;
            fill_convex(canvas, &px[..4], STAGE_TOP)?;
            if let Some(holder) = holder.into_iter().collect::<Option<Vec<_>>>() {
                fill_convex(canvas, &holder, HOLDER)?;
            }
        }
        for m in &scene.rig.stage_markers {
            self.draw(canvas, view, m.id, &m.corners_table_mm(origin))?;
        }
        Ok(())
    }
}

/// Warps texture `tex` of the plane `plane` (see [`View::plane`]) into the canvas, only over its
/// bounding box; nothing if any part lies behind the camera or it misses the canvas.
fn draw_plane(
    canvas: &mut Mat,
    tex: &Mat,
    plane: &Matrix3<f64>,
    view: &View,
) -> Result<(), VisionError> {
    let m = view.plane(plane);
    let (w, h) = (f64::from(tex.cols()) - 0.5, f64::from(tex.rows()) - 0.5);
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for (i, j) in [(-0.5, -0.5), (w, -0.5), (w, h), (-0.5, h)] {
        let c = m * Vector3::new(i, j, 1.0);
        if c.z <= NEAR_MM {
            return Ok(());
        }
        let q = view.k * c;
        let (u, v) = (q.x / q.z, q.y / q.z);
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let (cw, ch) = (f64::from(canvas.cols()), f64::from(canvas.rows()));
    let (x0, y0) = (lo[0].floor().max(0.0), lo[1].floor().max(0.0));
    let (x1, y1) = ((hi[0].ceil() + 1.0).min(cw), (hi[1].ceil() + 1.0).min(ch));
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    let rect = Rect::new(x0 as i32, y0 as i32, (x1 - x0) as i32, (y1 - y0) as i32);
    let to_roi = Matrix3::new(1.0, 0.0, -x0, 0.0, 1.0, -y0, 0.0, 0.0, 1.0);
    let homography = mat3(&(to_roi * view.k * m))?;
    let mut roi = canvas.roi_mut(rect).op(OP)?;
    let (size, linear, zero) = (rect.size(), imgproc::INTER_LINEAR, Scalar::all(0.0));
    let transparent = core::BORDER_TRANSPARENT;
    imgproc::warp_perspective(tex, &mut roi, &homography, size, linear, transparent, zero).op(OP)
}

/// Fills the convex hull of `points` (canvas px) with `gray`, anti-aliased, sub-pixel placed.
pub(super) fn fill_convex(
    canvas: &mut Mat,
    points: &[Point2<f64>],
    gray: f64,
) -> Result<(), VisionError> {
    const SHIFT: i32 = 4;
    let s = f64::from(1 << SHIFT);
    let fixed = |x: f64| (x * s).clamp(-1e8, 1e8).round() as i32;
    let points: Vector<Point> = points
        .iter()
        .map(|p| Point::new(fixed(p.x), fixed(p.y)))
        .collect();
    let mut hull = Vector::<Point>::new();
    imgproc::convex_hull(&points, &mut hull, false, true).op(OP)?;
    imgproc::fill_convex_poly(canvas, &hull, Scalar::all(gray), imgproc::LINE_AA, SHIFT).op(OP)
}
