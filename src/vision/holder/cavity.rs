//! The holder's central cavity in the mosaic, our step beyond seed 000 III-C (issue 12 item 4):
//! the 7 mm cavity sits at the holder's centre (II-C), so where its rim is in view its circle
//! gives the centre directly, and the markers' lines of eq. 10 check it. A scan with too few
//! whole markers (the mosaic's edge cuts them), or whose lines disagree by a few tens of µm,
//! still gets a centre the markers corroborate.

use super::centre::{HolderCentre, OrthogonalLine, line_badness_um};
use super::stitch::Mosaic;
use super::{HolderParams, OP};
use crate::vision::error::{CvContext, VisionError};
use crate::vision::gel::{GelParams, locate_cavity_in_gray};
use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// The cavity's circle found in the mosaic.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CavitySighting {
    /// Its centre, stage mm.
    pub centre_mm: [f64; 2],
    /// Its radius, µm.
    pub radius_um: f64,
    /// RMS distance of its border from the circle, µm.
    pub rms_um: f64,
    /// Fraction of the circumference whose border was in view and fitted.
    pub arc_fraction: f64,
}

/// Gray level of the resin in the 8-bit [`resin_ratio`] image the cavity is searched in when
/// the mosaic's own levels fail.
///
/// [`resin_ratio`]: super::resin_ratio
const RESIN_LEVEL: f64 = 200.0;

/// The cavity's rim in the mosaic: [`locate_cavity_in_gray`] (the region at or below Otsu's
/// level whose border fits a circle of `cavity_diameter_um` within 15 %) on the mosaic's gray
/// levels (outside it filled with the resin's brightest), then, when none fits, on its
/// [`resin_ratio`] `ratio` (where the light's vignetting, darkening outer tiles that nothing
/// overlaps, joined the cavity's wall; the ratio's own fit is rougher, 15–20 µm RMS against
/// 5–10). The border counts only where the mosaic has tiles; the circle is kept when at least
/// `min_cavity_arc` of its circumference was fitted, within `max_cavity_rms_um` RMS.
///
/// [`resin_ratio`]: super::resin_ratio
pub fn find_cavity(
    mosaic: &Mosaic,
    ratio: &Mat,
    params: &HolderParams,
) -> Result<Option<CavitySighting>, VisionError> {
    let mut gray = Mat::default();
    mosaic
        .outside_as_resin()?
        .convert_to(&mut gray, core::CV_8U, 1.0, 0.0)
        .op(OP)?;
    let mut seen = Mat::default();
    let margin =
        imgproc::get_structuring_element_def(imgproc::MORPH_RECT, Size::new(9, 9)).op(OP)?;
    imgproc::erode_def(&mosaic.valid, &mut seen, &margin).op(OP)?;
    let r_px = params.cavity_diameter_um / 2.0 / mosaic.um_per_px;
    let circumference_px = std::f64::consts::TAU * r_px;
    let gel = GelParams {
        um_per_px: mosaic.um_per_px,
        diameter_um: params.cavity_diameter_um,
        diameter_tolerance: 0.15,
        min_border_px: (params.min_cavity_arc * circumference_px).ceil() as usize,
    };
    let mut found = locate_cavity_in_gray(&gray, &seen, &gel)?;
    if found.is_none() {
        let mut levels = Mat::default();
        ratio
            .convert_to(&mut levels, core::CV_8U, RESIN_LEVEL, 0.0)
            .op(OP)?;
        found = locate_cavity_in_gray(&levels, &seen, &gel)?;
    }
    Ok(found
        .map(|c| CavitySighting {
            centre_mm: mosaic.stage_mm_from_px(c.centre_px),
            radius_um: c.radius_px * mosaic.um_per_px,
            rms_um: c.rms_px * mosaic.um_per_px,
            arc_fraction: (c.border_px as f64 / circumference_px).min(1.0),
        })
        .filter(|c| c.rms_um <= params.max_cavity_rms_um))
}

/// The centre with the cavity in view: the cavity's centre when at least `min_cavity_markers`
/// marker lines pass it within `max_line_residual_um` (ahead of their marker) and, when the
/// markers alone gave a centre, that centre lies within `max_line_residual_um` of it; the
/// markers' own result otherwise (no cavity, or the two disagree: the seed's method decides).
pub fn centre_with_cavity(
    lines: &[&OrthogonalLine],
    by_markers: Result<HolderCentre, String>,
    cavity: Option<&CavitySighting>,
    params: &HolderParams,
) -> Result<HolderCentre, String> {
    let Some(cavity) = cavity else {
        return by_markers;
    };
    let c = cavity.centre_mm;
    if let Ok(m) = &by_markers {
        let apart_um = (m.centre_mm[0] - c[0]).hypot(m.centre_mm[1] - c[1]) * 1e3;
        if apart_um > params.max_line_residual_um {
            return by_markers;
        }
    }
    let agreeing: Vec<f64> = lines
        .iter()
        .map(|l| line_badness_um(l, c))
        .filter(|&d| d <= params.max_line_residual_um)
        .collect();
    if agreeing.len() < params.min_cavity_markers {
        return by_markers;
    }
    let ss: f64 = agreeing.iter().map(|d| d * d).sum();
    Ok(HolderCentre {
        centre_mm: c,
        markers_used: agreeing.len(),
        rms_um: (ss / agreeing.len() as f64).sqrt(),
        from_cavity: true,
    })
}
