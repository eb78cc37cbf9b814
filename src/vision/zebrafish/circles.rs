//! Circle detection in the region of interest (seed 001 Fig. 1a-vii, the blue circles).

use opencv::core::{self, Mat, Rect, Size, Vec3f, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use serde::Serialize;

use crate::vision::error::{CvContext, VisionError};

/// Where a candidate circle came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CandidateSource {
    /// HoughCircles in the region of interest (seed 001 Fig. 1a-vii, blue circles).
    Hough,
    /// The widest point of a compact yolk-map blob (robustness step: inscribed circle).
    Blob,
    /// A circle refitted to the yolk's edge (robustness step: [`super::rim`]).
    RimFit,
}

/// A circle that may be the yolk (seed 001 Fig. 1a-vii, a blue circle), full-frame px.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Candidate {
    /// Centre `[x, y]`, px.
    pub center_px: [f64; 2],
    /// Radius, px.
    pub radius_px: f64,
    /// Hough or blob.
    pub source: CandidateSource,
    /// Yolk contrast from [`super::yolk::yolk_contrast`], gray levels; `None` without the
    /// yolk test.
    pub contrast: Option<f64>,
}

/// HoughCircles settings in px (seed 001 Fig. 1a-vii).
#[derive(Debug, Clone, Copy)]
pub struct HoughSettings {
    /// Inverse accumulator resolution.
    pub dp: f64,
    /// Minimum distance between centres, px.
    pub min_dist_px: f64,
    /// Canny high threshold.
    pub param1: f64,
    /// Accumulator threshold.
    pub param2: f64,
    /// `[min, max]` radius, px.
    pub radius_px: [i32; 2],
}

/// Gaussian smoothing ahead of HoughCircles and the blob search, px.
const SMOOTH_SIGMA_PX: f64 = 2.0;

/// The Gaussian of [`SMOOTH_SIGMA_PX`] that HoughCircles and the blob search work after.
pub fn smooth(image: &Mat, op: &'static str) -> Result<Mat, VisionError> {
    let mut out = Mat::default();
    imgproc::gaussian_blur(
        image,
        &mut out,
        Size::new(0, 0),
        SMOOTH_SIGMA_PX,
        SMOOTH_SIGMA_PX,
        core::BORDER_REPLICATE,
    )
    .op(op)?;
    Ok(out)
}

/// HoughCircles (gradient method) inside `roi` of `smoothed`, an image after [`smooth`]
/// (seed 001 Fig. 1a-vii); with `stretch`, the ROI is first stretched to 0..255 so `param1`
/// means the same on any rig.
pub fn hough_circles(
    smoothed: &Mat,
    roi: Rect,
    s: &HoughSettings,
    stretch: bool,
) -> Result<Vec<Candidate>, VisionError> {
    const OP: &str = "circle detection (HoughCircles)";
    let crop = smoothed.roi(roi).op(OP)?;
    let mut input = crop.try_clone().op(OP)?;
    if stretch {
        let mut stretched = Mat::default();
        core::normalize(
            &input,
            &mut stretched,
            0.0,
            255.0,
            core::NORM_MINMAX,
            -1,
            &core::no_array(),
        )
        .op(OP)?;
        input = stretched;
    }
    let mut found: Vector<Vec3f> = Vector::new();
    let [r_min, r_max] = s.radius_px;
    imgproc::hough_circles(
        &input,
        &mut found,
        imgproc::HOUGH_GRADIENT,
        s.dp,
        s.min_dist_px,
        s.param1,
        s.param2,
        r_min,
        r_max,
    )
    .op(OP)?;
    Ok(found
        .iter()
        .map(|c| Candidate {
            center_px: [
                f64::from(c[0]) + f64::from(roi.x),
                f64::from(c[1]) + f64::from(roi.y),
            ],
            radius_px: f64::from(c[2]),
            source: CandidateSource::Hough,
            contrast: None,
        })
        .collect())
}
