//! The context cameras' frames of the simulated optical table (seed 000 III-A "Sensing
//! configuration", Fig. 2): the table top with its 25.4 mm hole grid, the static ArUco markers on
//! white paper, the stage block with its markers, seen through a pinhole camera with OpenCV's
//! lens distortion, lens blur and sensor noise. The ideal (undistorted) image is drawn with plane
//! homographies; marker textures are picked so one texel covers about one pixel, so bilinear
//! sampling anti-aliases their edges; a cached remap applies the distortion. Marker corners land
//! where `cv::projectPoints` puts the true corners ([`project_table_points`]).
//!
//! Split by concern: `camera` the per-camera caches (distortion remap, table texture, noise
//! field) and OpenCV's lens model, `draw` the plane-homography drawing of the markers and the
//! stage block.

mod camera;
mod draw;
mod injector;

#[cfg(test)]
mod tests;

use crate::sim::imd::pipette::PipetteMount;
use crate::sim::imd::scene::{ContextCameraTruth, ImdScene};
use crate::vision::error::{CvContext, VisionError};
use crate::vision::pose::aruco::{MarkerDetector, dictionary_by_name};
use camera::{CameraCache, lens};
use draw::{Markers, View};
use nalgebra::{Matrix3, Point2, Point3, Vector3};
use opencv::core::{self, Mat, Point2d, Point3d, Rect, Scalar, Size, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use rand::{Rng, SeedableRng};
use std::cell::RefCell;
use std::collections::HashMap;

const OP: &str = "context camera view (seed 000 III-A)";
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
/// The cached noise field is this much larger than the frame; a seed picks the window.
const NOISE_MARGIN: i32 = 128;

/// Renders the context cameras' frames of one [`ImdScene`] (seed 000 III-A): holds per camera the
/// distortion remap, the table texture, a noise field and the last background, and the marker
/// textures.
pub struct ContextRenderer {
    scene: ImdScene,
    markers: Markers,
    cameras: Vec<CameraCache>,
    injector: Option<(PipetteMount, Vector3<f64>)>,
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
            injector: None,
        })
    }

    /// Show the nano injector with its pipette's tip at `tip_mm` (table frame) in the frames
    /// rendered from now on (seed 000 Fig. 2), or no injector.
    pub fn set_injector(&mut self, injector: Option<(PipetteMount, Vector3<f64>)>) {
        self.injector = injector;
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
        if let Some((mount, tip_mm)) = &self.injector {
            injector::draw_injector(&mut canvas, &view, mount, tip_mm)?;
        }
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
