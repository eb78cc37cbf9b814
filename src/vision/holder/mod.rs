//! Marker-aided centering of seed 000 III-C: the 5 × 5 grid of stereoscope tiles stitched into
//! one mosaic (eq. 5–7, [`stitch`]), the hybrid cross-and-circle markers found in it by Hu
//! moments against the rotated template (eq. 8–9, [`markers`]), and the holder centre as the
//! least-squares meet of each marker's orthogonal line (Algorithm 1, eq. 10, [`centre`]), or
//! the central cavity's circle where its rim is in view and the markers' lines pass it
//! ([`cavity`], our step beyond the seed).
//!
//! Frames: a tile's `center_mm` is where its image centre lies in the stage's frame (a frame
//! fixed to the holder), with image +x along stage +x and image +y along stage +y; the mosaic
//! and every result are in that frame.
//!
//! Conventions written down (issue 12 item 3):
//! - **Log of eq. 9**: the natural log of |φ_k|, unsigned, exactly as eq. 9 is written. OpenCV's
//!   `matchShapes` instead compares `sign(φ_k)·log10|φ_k|`; its `CONTOURS_MATCH_I2` is eq. 9 in
//!   base 10 with signs. The sign matters only for φ7 (skew), which we do not use (below), so
//!   the two differ by the factor ln 10 on the same terms: τ = 0.1 in natural log is τ ≈ 0.043
//!   in OpenCV's units.
//! - **Vanishing invariants**: on a plain cross (four-fold symmetric) only φ1 survives: η20 =
//!   η02, η11 = 0 and every third-order central moment is 0, so φ2…φ7 are 0 and their logs are
//!   noise. Our template is the whole hybrid marker (cross and circle), mirror-symmetric about
//!   its radial bar: φ1…φ6 are non-zero and φ7 (odd under reflection) vanishes. Which invariants
//!   enter eq. 9 is decided on the template, not by hand: those whose ln|φ_k| moves by less
//!   than [`markers::STABLE_LOG_SPREAD`] (= τ) over the 180 rasterised rotations. At the
//!   default 20 µm/px that is φ1, φ2, φ3; φ4–φ6 are small (ln ≈ −12…−21) and move by 0.4–0.7
//!   with rasterisation alone, φ7 by 6 (noise around 0).
//! - **Inward direction**: the circle end. The marker's mirror axis is its major principal
//!   axis; of its two ends, the circle's carries more area far from the centroid.

pub mod cavity;
pub mod centre;
pub mod markers;
pub mod stitch;

#[cfg(test)]
mod tests;

use crate::vision::error::VisionError;
use opencv::core::Mat;

pub use cavity::{CavitySighting, centre_with_cavity, find_cavity};
pub use centre::{HolderCentre, OrthogonalLine, locate_centre};
pub use markers::{FoundMarker, MarkerTemplate, find_markers, resin_ratio};
pub use stitch::{Mosaic, PairResidual, Tile, TilePlacement, stitch_tiles};

const OP: &str = "holder centre (seed 000 III-C)";

/// What the centering pipeline knows of the holder and how it works (seed 000 III-C).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct HolderParams {
    /// Pixel size the mosaic is stitched and searched at, µm (tiles are shrunk to it).
    pub analysis_um_per_px: f64,
    /// Length of each bar of a marker's cross, µm (4 mm).
    pub cross_arm_um: f64,
    /// Width of each bar, µm (1 mm).
    pub cross_width_um: f64,
    /// Radius of the marker's circle at the inner end of the radial bar, µm (1 mm).
    pub circle_radius_um: f64,
    /// Acceptance threshold of the Hu dissimilarity of eq. 9 (τ = 0.1, natural log).
    pub tau: f64,
    /// Step of the template's rotations, degrees (0:1:179).
    pub template_step_deg: f64,
    /// Intersection over union above which two accepted contours are one marker (NMS).
    pub nms_iou: f64,
    /// A pixel is marker when its level is below this fraction of the local resin level.
    pub marker_ratio: f64,
    /// Largest correction of a commanded stage move the registration may make, µm.
    pub max_correction_um: f64,
    /// Least phase-correlation response for a registration to be trusted.
    pub min_response: f64,
    /// Largest distance of a marker's line from the centre for it to stay in the fit, µm.
    pub max_line_residual_um: f64,
    /// Fewest markers for a centre.
    pub min_markers: usize,
    /// Largest RMS distance of the fitted lines from their centre, µm: beyond it the markers
    /// disagree (a marker misread, or a mosaic torn by a bad registration) and the centre is
    /// refused rather than trusted.
    pub max_centre_rms_um: f64,
    /// Diameter of the holder's central cavity, µm (7 mm).
    pub cavity_diameter_um: f64,
    /// Least fraction of the cavity's circumference in view for its circle to count.
    pub min_cavity_arc: f64,
    /// Fewest markers whose lines must pass the cavity's centre for it to be the holder's.
    pub min_cavity_markers: usize,
    /// Largest RMS distance of the cavity's border from its circle, µm: a rougher fit has
    /// taken in something else (a dark strip of vignetting at the mosaic's edge) and is not
    /// trusted.
    pub max_cavity_rms_um: f64,
}

impl Default for HolderParams {
    /// Seed 000 III-C's marker (4 mm × 1 mm bars, 1 mm-radius circle), τ = 0.1, rotations
    /// 0:1:179°; our choices: a 20 µm/px mosaic, IoU 0.3, marker below 82 % of the resin,
    /// corrections up to 300 µm, response ≥ 0.05, lines within 250 µm, at least 3 markers,
    /// lines at most 40 µm RMS from the centre (good scans: ≤ 26 µm on the stereoscope
    /// renderer, ≤ 33 µm on the other generator, seeds 0–39; the three of those that were
    /// 105–377 µm off had 52–67 µm); the 7 mm cavity (II-C) when at least 35 % of its rim is
    /// in view, fitted within 30 µm RMS (good fits: 5–17 µm), and a marker's line passes it.
    fn default() -> Self {
        Self {
            analysis_um_per_px: 20.0,
            cross_arm_um: 4_000.0,
            cross_width_um: 1_000.0,
            circle_radius_um: 1_000.0,
            tau: 0.1,
            template_step_deg: 1.0,
            nms_iou: 0.3,
            marker_ratio: 0.82,
            max_correction_um: 300.0,
            min_response: 0.05,
            max_line_residual_um: 250.0,
            min_markers: 3,
            max_centre_rms_um: 40.0,
            cavity_diameter_um: 7_000.0,
            min_cavity_arc: 0.35,
            min_cavity_markers: 1,
            max_cavity_rms_um: 30.0,
        }
    }
}

impl HolderParams {
    fn check(&self) -> Result<(), VisionError> {
        let ok = self.analysis_um_per_px > 0.0
            && self.cross_arm_um > 2.0 * self.cross_width_um
            && self.cross_width_um > 0.0
            && self.circle_radius_um > 0.0
            && self.tau > 0.0
            && self.template_step_deg > 0.0
            && self.template_step_deg <= 90.0
            && (0.0..=1.0).contains(&self.nms_iou)
            && self.marker_ratio > 0.0
            && self.marker_ratio < 1.0
            && self.max_correction_um >= 0.0
            && self.max_line_residual_um > 0.0
            && self.max_centre_rms_um > 0.0
            && self.min_markers >= 2
            && self.min_cavity_markers >= 1
            && self.cavity_diameter_um > 0.0
            && self.max_cavity_rms_um > 0.0
            && (0.0..=1.0).contains(&self.min_cavity_arc)
            && [
                self.analysis_um_per_px,
                self.cross_arm_um,
                self.circle_radius_um,
                self.max_correction_um,
                self.max_line_residual_um,
                self.max_centre_rms_um,
                self.cavity_diameter_um,
                self.max_cavity_rms_um,
            ]
            .iter()
            .all(|v| v.is_finite() && *v < 1e6);
        if ok {
            return Ok(());
        }
        Err(VisionError::InvalidParams {
            op: OP,
            reason: format!("holder parameters out of range: {self:?}"),
        })
    }
}

/// Everything the pipeline found in one scan.
#[derive(Debug)]
pub struct HolderScan {
    /// The stitched mosaic and each pair's registration residual (eq. 5–7).
    pub mosaic: Mosaic,
    /// The markers accepted after NMS, with their orthogonal lines.
    pub markers: Vec<FoundMarker>,
    /// The cavity's circle, when enough of its rim is in view.
    pub cavity: Option<CavitySighting>,
    /// The centre, or why there is none.
    pub centre: Result<HolderCentre, String>,
}

/// Stitch `tiles` (each of `um_per_px`), find the markers and the holder centre (seed 000
/// III-C, eq. 5–10), and the cavity where its rim is in view ([`centre_with_cavity`]). "No
/// centre" (too few markers, lines that do not meet) is a result in [`HolderScan::centre`];
/// only bad input or a failed OpenCV call is an error.
pub fn locate_holder(
    tiles: &[Tile],
    um_per_px: f64,
    params: &HolderParams,
) -> Result<HolderScan, VisionError> {
    params.check()?;
    let mosaic = stitch_tiles(tiles, um_per_px, params)?;
    let template = MarkerTemplate::new(params)?;
    let ratio = resin_ratio(&mosaic, params)?;
    let markers = find_markers(&mosaic, &ratio, &template, params)?;
    let cavity = find_cavity(&mosaic, &ratio, params)?;
    let lines: Vec<&OrthogonalLine> = markers.iter().map(|m| &m.line).collect();
    let centre = centre_with_cavity(
        &lines,
        locate_centre(&markers, params),
        cavity.as_ref(),
        params,
    );
    Ok(HolderScan {
        mosaic,
        markers,
        cavity,
        centre,
    })
}

/// The gray image of a tile (8-bit BGR or gray accepted) as 32-bit float.
fn gray_f32(image: &Mat, op: &'static str) -> Result<Mat, VisionError> {
    use crate::vision::error::CvContext;
    use opencv::core;
    use opencv::imgproc;
    use opencv::prelude::*;
    let gray = match image.typ() {
        t if t == core::CV_8UC3 => {
            let mut g = Mat::default();
            imgproc::cvt_color_def(image, &mut g, imgproc::COLOR_BGR2GRAY).op(op)?;
            g
        }
        t if t == core::CV_8UC1 => image.clone(),
        t => {
            return Err(VisionError::InvalidImage {
                op,
                reason: format!("expected 8-bit BGR or gray, got type {t}"),
            });
        }
    };
    let mut f = Mat::default();
    gray.convert_to(&mut f, core::CV_32F, 1.0, 0.0).op(op)?;
    Ok(f)
}
