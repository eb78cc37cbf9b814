//! The context cameras' frames of the simulated optical table (seed 000 III-A "Sensing
//! configuration", Fig. 2): the table top with its 25.4 mm hole grid, the static ArUco markers on
//! white paper, the stage block with its markers, seen through a pinhole camera with OpenCV's
//! lens distortion, lens blur and sensor noise. The ideal (undistorted) image is drawn with plane
//! homographies; marker textures are picked so one texel covers about one pixel, so bilinear
//! sampling anti-aliases their edges; a cached remap applies the distortion. Marker corners land
//! where `cv::projectPoints` puts the true corners ([`project_table_points`]).

use crate::sim::imd::scene::{ContextCameraTruth, ImdScene};
use crate::vision::error::{CvContext, VisionError};
use crate::vision::pose::aruco::{MarkerDetector, dictionary_by_name};
use crate::vision::pose::rig::CameraIntrinsics;
use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector3};
use opencv::core::{self, Mat, Point, Point2d, Point2f, Point3d, Rect, Scalar, Size, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use rand::{Rng, SeedableRng};
use std::cell::RefCell;
use std::collections::HashMap;

const OP: &str = "context camera view (seed 000 III-A)";
/// Half extents of the optical table top (1500 × 1200 mm, centred on the stereoscope axis).
const TABLE_HALF_MM: [f64; 2] = [750.0, 600.0];
const HOLE_PITCH_MM: f64 = 25.4;
const HOLE_RADIUS_MM: f64 = 3.0;
/// Gray levels of the table top, its holes, the room beyond it, paper, ink, the stage block's
/// sides and top, and the sample holder.
const TABLE: f64 = 120.0;
const HOLE: f64 = 60.0;
const ROOM: f64 = 45.0;
const PAPER: f64 = 235.0;
const INK: f64 = 25.0;
const STAGE_SIDE: f64 = 55.0;
const STAGE_TOP: f64 = 85.0;
const HOLDER: f64 = 165.0;
/// White paper around each printed marker, in modules.
const QUIET_MODULES: i32 = 2;
/// Half side of the sample holder on the stage, mm.
const HOLDER_HALF_MM: f64 = 12.0;
/// Margin of the stage top around its markers' paper, mm.
const STAGE_MARGIN_MM: f64 = 8.0;
/// Points closer to the camera plane than this (mm) count as behind the camera.
const NEAR_MM: f64 = 1.0;
/// The cached noise field is this much larger than the frame; a seed picks the window.
const NOISE_MARGIN: i32 = 128;
const NOISE_RNG_SEED: i32 = 6001;

/// Renders the context cameras' frames of one [`ImdScene`] (seed 000 III-A): holds per camera the
/// distortion remap, the table texture, a noise field and the last background, and the marker
/// textures.
pub struct ContextRenderer {
    scene: ImdScene,
    markers: Markers,
    cameras: Vec<CameraCache>,
}

struct Markers {
    detector: MarkerDetector,
    /// Modules across a marker, its black border included.
    modules: i32,
    /// Textures by (id, texels per module).
    textures: HashMap<(i32, i32), Mat>,
}

struct CameraCache {
    /// Ideal-image pixel of the canvas' top-left pixel.
    offset: [f64; 2],
    canvas: Size,
    /// Frame pixel → canvas pixel (fixed point).
    map: (Mat, Mat),
    table: Mat,
    table_mm_per_texel: f64,
    /// Gaussian sensor noise split into its positive and negative parts (8-bit, so adding it is
    /// two saturating 8-bit operations), `NOISE_MARGIN` px larger than the frame each way.
    noise: (Mat, Mat),
    /// Table and static markers as seen from `background_pose`.
    background: Mat,
    background_pose: Option<Isometry3<f64>>,
}

/// The canvas camera: K shifted to the canvas and the camera pose.
struct View {
    k: Matrix3<f64>,
    pose: Isometry3<f64>,
}

impl ContextRenderer {
    /// Builds the per-camera caches of `scene`'s context cameras (seed 000 III-A): distortion
    /// maps, table textures, noise fields (about 0.5 s for the default three cameras).
    pub fn new(scene: &ImdScene) -> Result<Self, VisionError> {
        let modules = dictionary_by_name(&scene.rig.dictionary)?.marker_size() + 2;
        let cameras = scene
            .cameras
            .iter()
            .map(CameraCache::new)
            .collect::<Result<_, _>>()?;
        Ok(Self {
            scene: scene.clone(),
            markers: Markers {
                detector: MarkerDetector::new(&scene.rig.dictionary)?,
                modules,
                textures: HashMap::new(),
            },
            cameras,
        })
    }

    /// The 8-bit BGR frame context camera `camera` grabs (seed 000 III-A) at rig time `t_s`, the
    /// stage origin at `stage_origin_mm` (table frame) moving at `stage_speed_mm_s` (which shakes
    /// the HD camera), with the sensor noise of `noise_seed` (the same seed, the same frame).
    pub fn render(
        &mut self,
        camera: usize,
        stage_origin_mm: &Vector3<f64>,
        t_s: f64,
        stage_speed_mm_s: f64,
        noise_seed: u64,
    ) -> Result<Mat, VisionError> {
        let truth = camera_truth(&self.scene, camera)?;
        let cache = &mut self.cameras[camera];
        let c = &truth.intrinsics;
        let [ox, oy] = cache.offset;
        let k = Matrix3::new(c.fx, 0.0, c.cx - ox, 0.0, c.fy, c.cy - oy, 0.0, 0.0, 1.0);
        let view = View {
            k,
            pose: truth.camera_from_table_at(t_s, stage_speed_mm_s),
        };
        if cache.background_pose != Some(view.pose) {
            cache.background = cache.table_view(&view)?;
            for m in &self.scene.rig.static_markers {
                let corners = m.corners_table_mm();
                self.markers
                    .draw(&mut cache.background, &view, m.id, &corners)?;
            }
            cache.background_pose = Some(view.pose);
        }
        let mut canvas = cache.background.try_clone().op(OP)?;
        self.markers
            .draw_stage(&mut canvas, &view, &self.scene, stage_origin_mm)?;
        let mut frame = Mat::default();
        let (m1, m2) = &cache.map;
        let (linear, room) = (imgproc::INTER_LINEAR, Scalar::all(ROOM));
        let border = core::BORDER_CONSTANT;
        imgproc::remap(&canvas, &mut frame, m1, m2, linear, border, room).op(OP)?;
        if truth.blur_sigma_px > 0.0 {
            let s = truth.blur_sigma_px;
            let sharp = std::mem::take(&mut frame);
            let zero = Size::new(0, 0);
            imgproc::gaussian_blur(&sharp, &mut frame, zero, s, s, core::BORDER_REFLECT).op(OP)?;
        }
        let mut bgr = Mat::default();
        imgproc::cvt_color(&frame, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).op(OP)?;
        if truth.noise_sigma <= 0.0 {
            return Ok(bgr);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(noise_seed);
        let (nx, ny) = (
            rng.random_range(0..=NOISE_MARGIN),
            rng.random_range(0..=NOISE_MARGIN),
        );
        let window = Rect::new(nx, ny, bgr.cols(), bgr.rows());
        let (up, down) = (
            cache.noise.0.roi(window).op(OP)?,
            cache.noise.1.roi(window).op(OP)?,
        );
        let (mut brighter, mut noisy) = (Mat::default(), Mat::default());
        core::add(&bgr, &up, &mut brighter, &core::no_array(), -1).op(OP)?;
        core::subtract(&brighter, &down, &mut noisy, &core::no_array(), -1).op(OP)?;
        Ok(noisy)
    }
}

thread_local! {
    /// The renderer of the last scene rendered on this thread.
    static RENDERER: RefCell<Option<ContextRenderer>> = const { RefCell::new(None) };
}

/// The frame context camera `camera` of `scene` grabs (seed 000 III-A), see
/// [`ContextRenderer::render`]; keeps one renderer per thread, rebuilt when the scene changes.
pub fn render_context_view(
    scene: &ImdScene,
    camera: usize,
    stage_origin_mm: &Vector3<f64>,
    t_s: f64,
    stage_speed_mm_s: f64,
    noise_seed: u64,
) -> Result<Mat, VisionError> {
    RENDERER.with_borrow_mut(|slot| {
        let mut renderer = match slot.take() {
            Some(r) if r.scene == *scene => r,
            _ => ContextRenderer::new(scene)?,
        };
        let frame = renderer.render(camera, stage_origin_mm, t_s, stage_speed_mm_s, noise_seed);
        *slot = Some(renderer);
        frame
    })
}

/// Where context camera `camera` sees the table points `points_mm` at rig time `t_s` with the
/// stage moving at `stage_speed_mm_s` (seed 000 eq. 2's projection, by `cv::projectPoints` with
/// the jittered pose): the ground truth of the rendered frames.
pub fn project_table_points(
    scene: &ImdScene,
    camera: usize,
    t_s: f64,
    stage_speed_mm_s: f64,
    points_mm: &[Point3<f64>],
) -> Result<Vec<Point2<f64>>, VisionError> {
    let truth = camera_truth(scene, camera)?;
    if points_mm.is_empty() {
        return Ok(Vec::new());
    }
    let pose = truth.camera_from_table_at(t_s, stage_speed_mm_s);
    let rvec = Mat::from_exact_iter(pose.rotation.scaled_axis().iter().copied()).op(OP)?;
    let tvec = Mat::from_exact_iter(pose.translation.vector.iter().copied()).op(OP)?;
    let object: Vector<Point3d> = points_mm
        .iter()
        .map(|p| Point3d::new(p.x, p.y, p.z))
        .collect();
    let (k, dist) = lens(&truth.intrinsics)?;
    let mut image = Vector::<Point2d>::new();
    calib3d::project_points_def(&object, &rvec, &tvec, &k, &dist, &mut image).op(OP)?;
    Ok(image.iter().map(|p| Point2::new(p.x, p.y)).collect())
}

fn camera_truth(scene: &ImdScene, camera: usize) -> Result<&ContextCameraTruth, VisionError> {
    scene
        .cameras
        .get(camera)
        .ok_or_else(|| VisionError::InvalidParams {
            op: OP,
            reason: format!(
                "no context camera {camera}; the scene has {}",
                scene.cameras.len()
            ),
        })
}

impl CameraCache {
    fn new(truth: &ContextCameraTruth) -> Result<Self, VisionError> {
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
    fn table_view(&self, view: &View) -> Result<Mat, VisionError> {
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

impl View {
    /// The camera-frame matrix of a plane: texel `(i, j)` ↦ `plane · (i, j, 1)` in the table
    /// frame (columns: the texel steps and the texel-0 point) ↦ that matrix `· (i, j, 1)`.
    fn plane(&self, plane: &Matrix3<f64>) -> Matrix3<f64> {
        let mut m = self.pose.rotation.to_rotation_matrix().into_inner() * plane;
        let t = m.column(2) + self.pose.translation.vector;
        m.set_column(2, &t);
        m
    }

    /// The canvas pixel of a table point, or `None` behind the camera.
    fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        let c = self.pose * p;
        (c.z > NEAR_MM).then(|| {
            let q = self.k * c.coords;
            Point2::new(q.x / q.z, q.y / q.z)
        })
    }
}

impl Markers {
    /// Draws marker `id` with true corners `corners` (TL, TR, BR, BL) on its paper.
    fn draw(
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
    fn draw_stage(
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
fn fill_convex(canvas: &mut Mat, points: &[Point2<f64>], gray: f64) -> Result<(), VisionError> {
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

/// OpenCV's camera matrix and distortion vector of `c`.
fn lens(c: &CameraIntrinsics) -> Result<(Mat, Mat), VisionError> {
    let dist = Mat::from_exact_iter(c.distortion().into_iter()).op(OP)?;
    Ok((mat3(&c.camera_matrix())?, dist))
}

fn mat3(m: &Matrix3<f64>) -> Result<Mat, VisionError> {
    let rows: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]));
    Mat::from_slice_2d(&rows).op(OP)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cached remap is the inverse of OpenCV's distortion: a frame pixel's canvas pixel,
    /// back in ideal coordinates and through `projectPoints`, lands on that frame pixel.
    #[test]
    fn distortion_map_inverts_project_points() {
        let scene = ImdScene::default();
        for truth in &scene.cameras {
            let cache = CameraCache::new(truth).unwrap();
            let (mut fx, mut fy) = (Mat::default(), Mat::default());
            let (m1, m2) = &cache.map;
            imgproc::convert_maps(m1, m2, &mut fx, &mut fy, core::CV_32FC1, false).unwrap();
            let c = &truth.intrinsics;
            let (k, dist) = lens(c).unwrap();
            let pixels: Vec<(i32, i32)> = (0..c.height as i32)
                .step_by(53)
                .flat_map(|v| (0..c.width as i32).step_by(71).map(move |u| (u, v)))
                .collect();
            let rays: Vector<Point3d> = pixels
                .iter()
                .map(|&(u, v)| {
                    let x = f64::from(*fx.at_2d::<f32>(v, u).unwrap()) + cache.offset[0];
                    let y = f64::from(*fy.at_2d::<f32>(v, u).unwrap()) + cache.offset[1];
                    Point3d::new((x - c.cx) / c.fx, (y - c.cy) / c.fy, 1.0)
                })
                .collect();
            let zero = Mat::from_slice(&[0.0f64; 3]).unwrap();
            let mut back = Vector::<Point2d>::new();
            calib3d::project_points_def(&rays, &zero, &zero, &k, &dist, &mut back).unwrap();
            for (&(u, v), p) in pixels.iter().zip(back.iter()) {
                let err = (p.x - f64::from(u)).hypot(p.y - f64::from(v));
                assert!(
                    err < 0.05,
                    "{}: pixel ({u}, {v}) maps back {err:.3} px off",
                    c.name
                );
            }
        }
    }
}
