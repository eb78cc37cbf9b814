//! The per-camera caches of the context-camera renderer (seed 000 III-A "Sensing
//! configuration"): the remap from frame pixels to the ideal (undistorted) canvas that applies
//! OpenCV's lens distortion, the table-top texture with its 25.4 mm hole grid and its view, the
//! sensor noise field, and OpenCV's camera matrix and distortion vector.

use super::draw::{View, fill_convex};
use super::{HOLE, NOISE_MARGIN, OP, ROOM, TABLE};
use crate::sim::imd::scene::ContextCameraTruth;
use crate::vision::error::{CvContext, VisionError};
use crate::vision::pose::rig::CameraIntrinsics;
use nalgebra::{Isometry3, Matrix3, Point2, Vector3};
use opencv::core::{self, Mat, Point, Point2f, Scalar, Size};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};

/// Half extents of the optical table top (1500 × 1200 mm, centred on the stereoscope axis).
const TABLE_HALF_MM: [f64; 2] = [750.0, 600.0];
const HOLE_PITCH_MM: f64 = 25.4;
const HOLE_RADIUS_MM: f64 = 3.0;
const NOISE_RNG_SEED: i32 = 6001;

pub(super) struct CameraCache {
    /// Ideal-image pixel of the canvas' top-left pixel.
    pub(super) offset: [f64; 2],
    canvas: Size,
    /// Frame pixel → canvas pixel (fixed point).
    pub(super) map: (Mat, Mat),
    table: Mat,
    table_mm_per_texel: f64,
    /// Gaussian sensor noise split into its positive and negative parts (8-bit, so adding it is
    /// two saturating 8-bit operations), `NOISE_MARGIN` px larger than the frame each way.
    pub(super) noise: (Mat, Mat),
    /// Table and static markers as seen from `background_pose`.
    pub(super) background: Mat,
    pub(super) background_pose: Option<Isometry3<f64>>,
}

impl CameraCache {
    pub(super) fn new(truth: &ContextCameraTruth) -> Result<Self, VisionError> {
        let c = &truth.intrinsics;
        let (w, h) = (c.width as i32, c.height as i32);
        let grid: Vec<Point2f> = (0..h)
            .flat_map(|v| (0..w).map(move |u| Point2f::new(u as f32, v as f32)))
            .collect();
        let (k, dist) = lens(c)?;
        let criteria =
            core::TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 50, 1e-6)
                .op(OP)?;
        let mut ideal = Mat::default();
        let (src, none) = (Mat::from_slice(&grid).op(OP)?, core::no_array());
        calib3d::undistort_points_iter(&src, &mut ideal, &k, &dist, &none, &k, criteria).op(OP)?;
        // Where the inverse model runs away (strong distortion, far corners) keep the canvas sane.
        let clamp = |p: Point2f| {
            Point2f::new(
                p.x.clamp(-(w as f32), 2.0 * w as f32),
                p.y.clamp(-(h as f32), 2.0 * h as f32),
            )
        };
        let ideal: Vec<Point2f> = ideal
            .data_typed::<Point2f>()
            .op(OP)?
            .iter()
            .map(|p| clamp(*p))
            .collect();
        let lo = ideal
            .iter()
            .fold([f32::MAX; 2], |m, p| [m[0].min(p.x), m[1].min(p.y)]);
        let hi = ideal
            .iter()
            .fold([f32::MIN; 2], |m, p| [m[0].max(p.x), m[1].max(p.y)]);
        let offset = [
            f64::from(lo[0]).floor() - 2.0,
            f64::from(lo[1]).floor() - 2.0,
        ];
        let canvas = Size::new(
            even((f64::from(hi[0]) - offset[0]).ceil() as i32 + 3),
            even((f64::from(hi[1]) - offset[1]).ceil() as i32 + 3),
        );
        let (ox, oy) = (offset[0] as f32, offset[1] as f32);
        let shifted: Vec<Point2f> = ideal
            .iter()
            .map(|p| Point2f::new(p.x - ox, p.y - oy))
            .collect();
        let float_map = Mat::new_rows_cols_with_data(h, w, &shifted).op(OP)?;
        let (mut map, fixed) = ((Mat::default(), Mat::default()), core::CV_16SC2);
        imgproc::convert_maps(&float_map, &none, &mut map.0, &mut map.1, fixed, false).op(OP)?;
        let distance = (Vector3::from(truth.look_at_mm) - Vector3::from(truth.position_mm)).norm();
        let table_mm_per_texel = (2.0 * distance / c.fx.max(c.fy)).clamp(0.5, 4.0);
        core::set_rng_seed(NOISE_RNG_SEED).op(OP)?;
        let zero = Scalar::all(0.0);
        let (nw, nh) = (w + NOISE_MARGIN, h + NOISE_MARGIN);
        let mut noise = Mat::new_rows_cols_with_default(nh, nw, core::CV_16SC3, zero).op(OP)?;
        core::randn(&mut noise, &zero, &Scalar::all(truth.noise_sigma)).op(OP)?;
        let (mut up, mut down) = (Mat::default(), Mat::default());
        noise.convert_to(&mut up, core::CV_8U, 1.0, 0.0).op(OP)?;
        noise.convert_to(&mut down, core::CV_8U, -1.0, 0.0).op(OP)?;
        Ok(Self {
            offset,
            canvas,
            map,
            table: table_texture(table_mm_per_texel)?,
            table_mm_per_texel,
            noise: (up, down),
            background: Mat::default(),
            background_pose: None,
        })
    }

    /// The table top seen from `view` over the whole canvas; the room beyond its edges and
    /// above the horizon.
    pub(super) fn table_view(&self, view: &View) -> Result<Mat, VisionError> {
        let s = self.table_mm_per_texel;
        let [x, y] = TABLE_HALF_MM;
        let plane = Matrix3::from_columns(&[
            Vector3::new(s, 0.0, 0.0),
            Vector3::new(0.0, -s, 0.0),
            Vector3::new(-x + 0.5 * s, y - 0.5 * s, 0.0),
        ]);
        // The bare table is only background: drawn at half resolution and scaled up, which saves
        // most of a full-canvas warp on every jittered HD frame.
        let to_half = Matrix3::new(0.5, 0.0, -0.25, 0.0, 0.5, -0.25, 0.0, 0.0, 1.0);
        let h = mat3(&(to_half * view.k * view.plane(&plane)))?;
        let half = Size::new(self.canvas.width / 2, self.canvas.height / 2);
        let (linear, room) = (imgproc::INTER_LINEAR, Scalar::all(ROOM));
        let (mut small, mut img) = (Mat::default(), Mat::default());
        let border = core::BORDER_CONSTANT;
        imgproc::warp_perspective(&self.table, &mut small, &h, half, linear, border, room)
            .op(OP)?;
        imgproc::resize(&small, &mut img, self.canvas, 0.0, 0.0, linear).op(OP)?;
        // Pixels whose ray does not go down see the room, not the plane behind the camera.
        let up = view.k.try_inverse().unwrap_or_default().transpose()
            * (view.pose.rotation * Vector3::z());
        let side = |p: &Point2<f64>| up.dot(&Vector3::new(p.x, p.y, 1.0));
        let (w, h) = (f64::from(self.canvas.width), f64::from(self.canvas.height));
        let rect = [
            Point2::new(0.0, 0.0),
            Point2::new(w, 0.0),
            Point2::new(w, h),
            Point2::new(0.0, h),
        ];
        let mut sky = Vec::new();
        for (i, a) in rect.iter().enumerate() {
            let b = rect[(i + 1) % 4];
            let (fa, fb) = (side(a), side(&b));
            if fa >= 0.0 {
                sky.push(*a);
            }
            if (fa >= 0.0) != (fb >= 0.0) {
                sky.push(a + (b - a) * (fa / (fa - fb)));
            }
        }
        if sky.len() >= 3 {
            fill_convex(&mut img, &sky, ROOM)?;
        }
        Ok(img)
    }
}

fn even(n: i32) -> i32 {
    n + n % 2
}

/// The table top at `mm_per_texel`: gray with the dark holes of a 25.4 mm grid.
fn table_texture(mm_per_texel: f64) -> Result<Mat, VisionError> {
    let [hx, hy] = TABLE_HALF_MM;
    let (w, h) = (
        (2.0 * hx / mm_per_texel).ceil() as i32,
        (2.0 * hy / mm_per_texel).ceil() as i32,
    );
    let mut tex =
        Mat::new_rows_cols_with_default(h, w, core::CV_8UC1, Scalar::all(TABLE)).op(OP)?;
    let shift = 8.0_f64.exp2();
    let radius = (HOLE_RADIUS_MM / mm_per_texel * shift).round() as i32;
    let n = [(hx / HOLE_PITCH_MM) as i32, (hy / HOLE_PITCH_MM) as i32];
    for i in -n[0]..n[0] {
        for j in -n[1]..n[1] {
            let (x, y) = (
                (f64::from(i) + 0.5) * HOLE_PITCH_MM,
                (f64::from(j) + 0.5) * HOLE_PITCH_MM,
            );
            let u = ((x + hx) / mm_per_texel - 0.5) * shift;
            let v = ((hy - y) / mm_per_texel - 0.5) * shift;
            let (centre, hole) = (
                Point::new(u.round() as i32, v.round() as i32),
                Scalar::all(HOLE),
            );
            imgproc::circle(&mut tex, centre, radius, hole, -1, imgproc::LINE_AA, 8).op(OP)?;
        }
    }
    Ok(tex)
}

/// OpenCV's camera matrix and distortion vector of `c`.
pub(super) fn lens(c: &CameraIntrinsics) -> Result<(Mat, Mat), VisionError> {
    let dist = Mat::from_exact_iter(c.distortion().into_iter()).op(OP)?;
    Ok((mat3(&c.camera_matrix())?, dist))
}

pub(super) fn mat3(m: &Matrix3<f64>) -> Result<Mat, VisionError> {
    let rows: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]));
    Mat::from_slice_2d(&rows).op(OP)
}
