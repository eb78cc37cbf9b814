//! What the IMD worker sends the window: frames scaled down to at most 640 px wide, at most
//! five per second per context camera, with the detected markers as overlays (outline, id and
//! axes projected with the bundle-adjusted camera pose; seed 000 III-A).

use super::ImdEvent;
use crate::devices::context_cameras::ContextFrame;
use crate::runtime::grabber::mat_to_color_image;
use crate::tasks::TaskContext;
use crate::vision::pose::geometry::{CameraPose, project};
use crate::vision::pose::pipeline::FrameReport;
use crate::vision::pose::{MarkerObservation, PoseRig};
use nalgebra::{Point2, Point3, Vector3};
use opencv::core::{Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use std::sync::Arc;

/// One marker as drawn over a context view: outline, id, and its axes when the camera's pose is
/// known (origin, x end, y end, z end; 25 mm long), all in the shown image's px.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerOverlay {
    /// ArUco id.
    pub id: i32,
    /// Corners in px of the shown image.
    pub corners: [[f32; 2]; 4],
    /// Axes in px of the shown image.
    pub axes: Option<[[f32; 2]; 4]>,
}

/// Widest image sent to the window, px.
const SHOWN_WIDTH: i32 = 640;
/// Shortest interval between two frames of one context camera sent to the window, s.
const SHOWN_INTERVAL_S: f64 = 0.2;

/// Send a stereoscope frame to the window (a frame that cannot be converted is not shown).
pub(super) fn send_stereo_image(image: &Mat, ctx: &TaskContext<ImdEvent>) {
    if let Some(color) = shrink(image)
        .ok()
        .and_then(|(small, _)| mat_to_color_image(&small).ok())
    {
        ctx.send(ImdEvent::StereoFrame(Arc::new(color)));
    }
}

/// The image scaled to at most [`SHOWN_WIDTH`] wide, and the scale applied.
pub(super) fn shrink(image: &Mat) -> Result<(Mat, f64), String> {
    let scale = (f64::from(SHOWN_WIDTH) / f64::from(image.cols().max(1))).min(1.0);
    if scale >= 1.0 {
        return Ok((image.clone(), 1.0));
    }
    let mut small = Mat::default();
    let size = Size::new(
        (f64::from(image.cols()) * scale) as i32,
        (f64::from(image.rows()) * scale) as i32,
    );
    imgproc::resize(image, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA)
        .map_err(|e| e.to_string())?;
    Ok((small, scale))
}

/// Throttles what goes to the window.
pub(super) struct Shown {
    last_s: Vec<f64>,
}

impl Shown {
    pub(super) fn new(cameras: usize) -> Self {
        Self {
            last_s: vec![f64::NEG_INFINITY; cameras],
        }
    }

    /// The estimate always; the frame only every [`SHOWN_INTERVAL_S`] per camera.
    pub(super) fn send(
        &mut self,
        ctx: &TaskContext<ImdEvent>,
        rig: &PoseRig,
        frame: &ContextFrame,
        report: &FrameReport,
    ) {
        if let Some(e) = &report.estimate {
            ctx.send(ImdEvent::Estimate(e.clone()));
        }
        let camera = frame.camera;
        if frame.t_s - self.last_s[camera] < SHOWN_INTERVAL_S {
            return;
        }
        self.last_s[camera] = frame.t_s;
        let Ok((small, scale)) = shrink(&frame.image) else {
            return;
        };
        let Ok(color) = mat_to_color_image(&small) else {
            return;
        };
        let stage = report.estimate.as_ref().map(|e| e.stage_mm);
        let pose = report.camera_pose.as_ref();
        let markers = report
            .markers
            .iter()
            .map(|m| overlay(rig, camera, m, pose, stage, scale))
            .collect();
        ctx.send(ImdEvent::ContextFrame {
            camera,
            image: Arc::new(color),
            markers,
        });
    }
}

/// The overlay of marker `m`; axes at the marker's table centre (static) or at the estimated
/// stage position plus its offset (stage markers).
fn overlay(
    rig: &PoseRig,
    camera: usize,
    m: &MarkerObservation,
    pose: Option<&CameraPose>,
    stage_mm: Option<Vector3<f64>>,
    scale: f64,
) -> MarkerOverlay {
    let px = |p: &Point2<f64>| [(p.x * scale) as f32, (p.y * scale) as f32];
    let centre = match (rig.static_marker(m.id), rig.stage_marker(m.id)) {
        (Some(s), _) => Some(Vector3::new(s.centre_mm[0], s.centre_mm[1], 0.0)),
        (None, Some(s)) => stage_mm.map(|o| o + Vector3::from(s.offset_mm)),
        (None, None) => None,
    };
    let axes = pose.zip(centre).and_then(|(pose, c)| {
        let pts = [
            c,
            c + Vector3::x() * 25.0,
            c + Vector3::y() * 25.0,
            c + Vector3::z() * 25.0,
        ]
        .map(Point3::from);
        let img = project(&rig.cameras[camera], pose, &pts).ok()?;
        Some([px(&img[0]), px(&img[1]), px(&img[2]), px(&img[3])])
    });
    MarkerOverlay {
        id: m.id,
        corners: m.corners_px.each_ref().map(px),
        axes,
    }
}
