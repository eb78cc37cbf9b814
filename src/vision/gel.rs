//! The agarose gel in the stereoscope image (seed 000 III-D: "we first localize the agarose gel
//! sample ... and translate the sample along the X-axis until it enters the field of view at
//! the margin"). The seed uses a learned detector; here the gel is what it looks like in the
//! holder's cavity (II-C): a pale disk in the red medium. In the green channel the medium and
//! the cavity wall are dark, the gel brighter and the resin around the cavity brightest. Otsu's
//! threshold splits the frame in two; where the resin fills much of the view it falls between
//! resin and gel, so Otsu's threshold of the darker class splits gel from medium as well. The
//! regions above the first level and those between the two are the candidates; the gel is the
//! one whose border, away from the frame's edge, fits a circle of about the gel's size with the
//! region inside it.

use crate::vision::error::{CvContext, VisionError};
use crate::vision::zebrafish::histogram::histogram;
use crate::vision::zebrafish::threshold::otsu_threshold;
use nalgebra::{DMatrix, DVector};
use opencv::core::{self, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

const OP: &str = "gel (seed 000 III-D)";

/// What the detector knows of the gel and the camera.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GelParams {
    /// Object-side pixel size, µm.
    pub um_per_px: f64,
    /// The gel's expected diameter, µm (seed 000 II-C: about 5 mm).
    pub diameter_um: f64,
    /// Largest relative difference of the fitted diameter from the expected one.
    pub diameter_tolerance: f64,
    /// Fewest border pixels (away from the frame's edge) for a fit.
    pub min_border_px: usize,
}

impl Default for GelParams {
    /// The simulated stereoscope (6 µm/px) and seed 000's 5 mm gel, ±30 %, 200 border pixels.
    fn default() -> Self {
        Self {
            um_per_px: 6.0,
            diameter_um: 5_000.0,
            diameter_tolerance: 0.3,
            min_border_px: 200,
        }
    }
}

/// The gel found in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GelSighting {
    /// The gel's centre, px (may lie outside the frame).
    pub centre_px: [f64; 2],
    /// Its radius, px.
    pub radius_px: f64,
    /// Border pixels fitted.
    pub border_px: usize,
    /// RMS distance of those pixels from the circle, px.
    pub rms_px: f64,
}

/// Find the gel in an 8-bit BGR frame (seed 000 III-D); `Ok(None)` when no region fits.
pub fn locate_gel(image: &Mat, params: &GelParams) -> Result<Option<GelSighting>, VisionError> {
    check(image, params)?;
    let (smooth, upper) = smooth_green(image)?;
    let lower = otsu_threshold(&histogram(&smooth)?, 0, upper);
    let (upper, lower) = (f64::from(upper), f64::from(lower));
    nearest_circle(
        &smooth,
        &[(upper + 1.0, 255.0), (lower + 1.0, upper)],
        None,
        params,
    )
}

/// Find the holder's cavity in an 8-bit BGR frame (seed 000 III-C: the 7 mm cylindrical cavity
/// at the holder's centre), `params.diameter_um` its diameter: the region at or below the
/// first Otsu level of the green channel (the wall, the medium and, when the resin fills
/// little of the view, the gel's surround) whose border away from the frame's edge fits a
/// circle of the cavity's size; `Ok(None)` when no region fits.
pub fn locate_cavity(image: &Mat, params: &GelParams) -> Result<Option<GelSighting>, VisionError> {
    check(image, params)?;
    let mut green = Mat::default();
    core::extract_channel(image, &mut green, 1).op(OP)?;
    cavity_in(&green, None, params)
}

/// [`locate_cavity`] in an 8-bit gray image of which only `seen` (8-bit, non-zero where the
/// image shows the holder) is to be trusted: a region's border counts only inside `seen`, so a
/// cavity cut by the edge of a stitched mosaic (seed 000 eq. 7) is fitted on the arc in view.
/// Pixels outside `seen` should hold the resin's level.
pub fn locate_cavity_in_gray(
    gray: &Mat,
    seen: &Mat,
    params: &GelParams,
) -> Result<Option<GelSighting>, VisionError> {
    if gray.typ() != core::CV_8UC1 || seen.typ() != core::CV_8UC1 || gray.empty() {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!(
                "expected 8-bit gray and mask, got types {} and {}",
                gray.typ(),
                seen.typ()
            ),
        });
    }
    check_params(params)?;
    cavity_in(gray, Some(seen), params)
}

fn cavity_in(
    channel: &Mat,
    seen: Option<&Mat>,
    params: &GelParams,
) -> Result<Option<GelSighting>, VisionError> {
    let (smooth, upper) = smooth_channel(channel)?;
    nearest_circle(&smooth, &[(0.0, f64::from(upper))], seen, params)
}

/// Of the [`circular_regions`] of `smooth` within each of `levels` (inclusive gray ranges, in
/// order), the one whose radius is nearest `params.diameter_um` (the first of equals); border
/// pixels count only inside `seen`, when given.
fn nearest_circle(
    smooth: &Mat,
    levels: &[(f64, f64)],
    seen: Option<&Mat>,
    params: &GelParams,
) -> Result<Option<GelSighting>, VisionError> {
    let r_expected = params.diameter_um / 2.0 / params.um_per_px;
    let mut found = Vec::new();
    for &(from, to) in levels {
        let mut mask = Mat::default();
        let (lo, hi) = (Scalar::all(from), Scalar::all(to));
        core::in_range(smooth, &lo, &hi, &mut mask).op(OP)?;
        found.extend(circular_regions(&mask, r_expected, seen, params)?);
    }
    let off = |c: &GelSighting| (c.radius_px - r_expected).abs();
    Ok(found.into_iter().min_by(|a, b| off(a).total_cmp(&off(b))))
}

fn check(image: &Mat, params: &GelParams) -> Result<(), VisionError> {
    if image.typ() != core::CV_8UC3 || image.empty() {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!("expected 8-bit 3-channel BGR, got type {}", image.typ()),
        });
    }
    check_params(params)
}

fn check_params(params: &GelParams) -> Result<(), VisionError> {
    let ok = params.um_per_px > 0.0
        && params.diameter_um > 0.0
        && (0.0..1.0).contains(&params.diameter_tolerance)
        && params.um_per_px.is_finite()
        && params.diameter_um.is_finite();
    if !ok {
        return Err(VisionError::InvalidParams {
            op: OP,
            reason: format!("{params:?}: pixel size and diameter must be finite and > 0"),
        });
    }
    Ok(())
}

/// The smoothed green channel of an 8-bit BGR frame and its Otsu level (between resin and the
/// rest when the resin is in view).
fn smooth_green(image: &Mat) -> Result<(Mat, u8), VisionError> {
    let mut green = Mat::default();
    core::extract_channel(image, &mut green, 1).op(OP)?;
    smooth_channel(&green)
}

/// An 8-bit channel after a Gaussian of 3 px, and its Otsu level.
fn smooth_channel(channel: &Mat) -> Result<(Mat, u8), VisionError> {
    let mut smooth = Mat::default();
    let zero = Size::new(0, 0);
    imgproc::gaussian_blur(channel, &mut smooth, zero, 3.0, 3.0, core::BORDER_REFLECT).op(OP)?;
    let upper = otsu_threshold(&histogram(&smooth)?, 0, 255);
    Ok((smooth, upper))
}

/// How far the medium reaches beyond the gel's right edge along the row of its centre, px: to
/// the first of three resin pixels in a row (green above the Otsu level of [`locate_gel`]'s
/// first split); `None` when no resin is seen before the frame's edge. The cavity's wall lies
/// there, so a pipette lowered beside the gel keeps clear of it.
pub fn medium_beyond_gel(image: &Mat, gel: &GelSighting) -> Result<Option<f64>, VisionError> {
    let (smooth, upper) = smooth_green(image)?;
    let (w, h) = (smooth.cols(), smooth.rows());
    let row = (gel.centre_px[1].round() as i32).clamp(0, h - 1);
    let edge = gel.centre_px[0] + gel.radius_px;
    let start = (edge.ceil() as i32 + 2).max(0);
    let mut run = 0;
    for x in start..w {
        let level = *smooth.at_2d::<u8>(row, x).op(OP)?;
        run = if level > upper { run + 1 } else { 0 };
        if run == 3 {
            return Ok(Some(f64::from(x - 2) - edge));
        }
    }
    Ok(None)
}

/// The regions of `mask` whose border (away from the frame's edge, and inside `seen` when
/// given) fits a circle within the size tolerance of `r_expected` px, round, with the region's
/// centroid inside it.
fn circular_regions(
    mask: &Mat,
    r_expected: f64,
    seen: Option<&Mat>,
    params: &GelParams,
) -> Result<Vec<GelSighting>, VisionError> {
    let mut contours = Vector::<Vector<Point>>::new();
    imgproc::find_contours(
        mask,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_NONE,
        Point::new(0, 0),
    )
    .op(OP)?;
    let (w, h) = (mask.cols(), mask.rows());
    let mut found = Vec::new();
    for contour in &contours {
        let area = imgproc::contour_area(&contour, false).op(OP)?;
        if area < 0.1 * std::f64::consts::PI * r_expected * r_expected {
            continue;
        }
        let in_view = |p: &Point| match seen {
            Some(seen) => seen.at_2d::<u8>(p.y, p.x).is_ok_and(|v| *v > 0),
            None => true,
        };
        let border: Vec<[f64; 2]> = contour
            .iter()
            .filter(|p| p.x > 2 && p.y > 2 && p.x < w - 3 && p.y < h - 3 && in_view(p))
            .map(|p| [f64::from(p.x), f64::from(p.y)])
            .collect();
        if border.len() < params.min_border_px.max(3) {
            continue;
        }
        let Some(c) = fit_circle(&border) else {
            continue;
        };
        let size_ok = (c.radius_px / r_expected - 1.0).abs() <= params.diameter_tolerance;
        let round = c.rms_px <= 0.02 * c.radius_px + 1.0;
        let m = imgproc::moments(&contour, false).op(OP)?;
        let inside = m.m00 > 0.0
            && (m.m10 / m.m00 - c.centre_px[0]).hypot(m.m01 / m.m00 - c.centre_px[1]) < c.radius_px;
        if size_ok && round && inside {
            found.push(c);
        }
    }
    Ok(found)
}

/// The least-squares circle through `pts` (Kåsa's algebraic fit: x² + y² + D x + E y + F = 0).
fn fit_circle(pts: &[[f64; 2]]) -> Option<GelSighting> {
    let n = pts.len();
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    let a = DMatrix::from_fn(n, 3, |r, c| match c {
        0 => pts[r][0] - mx,
        1 => pts[r][1] - my,
        _ => 1.0,
    });
    let b = DVector::from_fn(n, |r, _| {
        let (x, y) = (pts[r][0] - mx, pts[r][1] - my);
        -(x * x + y * y)
    });
    let s = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let (cx, cy) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = cx * cx + cy * cy - s[2];
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    let r = r2.sqrt();
    let ss: f64 = pts
        .iter()
        .map(|p| ((p[0] - mx - cx).hypot(p[1] - my - cy) - r).powi(2))
        .sum();
    Some(GelSighting {
        centre_px: [cx + mx, cy + my],
        radius_px: r,
        border_px: n,
        rms_px: (ss / n as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};

    #[test]
    fn the_gel_is_found_where_the_holder_puts_it_centred_and_at_the_margin() {
        let model = StereoscopeModel::default();
        let holder = SampleHolder::default();
        let r_true = holder.gel_diameter_mm / 2.0 * 1e3 / model.um_per_px;
        for centre in [[0.0, 0.0], [0.4, -0.3], [-3.2, 0.1]] {
            let image =
                render_stereoscope(&model, &holder, [centre[0], centre[1], 80.0], 80.0, 7).unwrap();
            let g = holder.gel_offset_mm;
            let truth = model.px_from_table_mm([centre[0] + g[0], centre[1] + g[1]]);
            let found = locate_gel(&image, &GelParams::default())
                .unwrap()
                .unwrap_or_else(|| panic!("no gel with the holder at {centre:?}"));
            let err = (found.centre_px[0] - truth[0]).hypot(found.centre_px[1] - truth[1]);
            assert!(err < 3.0, "{centre:?}: {found:?} against {truth:?}");
            assert!((found.radius_px - r_true).abs() < 3.0, "{found:?}");
        }
    }

    #[test]
    fn the_medium_beyond_the_gel_ends_at_the_cavity_wall() {
        let model = StereoscopeModel::default();
        let holder = SampleHolder::default();
        let centre = [-3.2, 0.1];
        let image =
            render_stereoscope(&model, &holder, [centre[0], centre[1], 80.0], 80.0, 3).unwrap();
        let gel = locate_gel(&image, &GelParams::default()).unwrap().unwrap();
        let span_px = medium_beyond_gel(&image, &gel)
            .unwrap()
            .expect("the wall is in view");
        // The cavity's wall along the gel centre's row, from the holder's geometry.
        let k = 1e3 / model.um_per_px;
        let cavity = model.px_from_table_mm(centre);
        let g = holder.gel_offset_mm;
        let gel_true = model.px_from_table_mm([centre[0] + g[0], centre[1] + g[1]]);
        let r_cavity = holder.cavity_diameter_mm / 2.0 * k;
        let dy = gel.centre_px[1] - cavity[1];
        let wall_x = cavity[0] + (r_cavity * r_cavity - dy * dy).sqrt();
        let truth_px = wall_x - (gel_true[0] + holder.gel_diameter_mm / 2.0 * k);
        assert!(
            (span_px - truth_px).abs() < 6.0,
            "{span_px:.1} px against {truth_px:.1} px"
        );
    }

    #[test]
    fn the_cavity_is_found_around_the_holder_centre() {
        let model = StereoscopeModel::default();
        let holder = SampleHolder::default();
        let params = GelParams {
            diameter_um: holder.cavity_diameter_mm * 1e3,
            diameter_tolerance: 0.15,
            ..GelParams::default()
        };
        let r_true = holder.cavity_diameter_mm / 2.0 * 1e3 / model.um_per_px;
        for centre in [[0.0, 0.0], [0.15, -0.1], [0.4, -0.3], [-0.25, 0.2]] {
            let image =
                render_stereoscope(&model, &holder, [centre[0], centre[1], 80.0], 80.0, 5).unwrap();
            let truth = model.px_from_table_mm(centre);
            let found = locate_cavity(&image, &params)
                .unwrap()
                .unwrap_or_else(|| panic!("no cavity with the holder at {centre:?}"));
            let err = (found.centre_px[0] - truth[0]).hypot(found.centre_px[1] - truth[1]);
            assert!(err < 2.0, "{centre:?}: {found:?} against {truth:?}");
            assert!((found.radius_px - r_true).abs() < 3.0, "{found:?}");
        }
        let resin = render_stereoscope(&model, &holder, [-9.0, 0.0, 80.0], 80.0, 1).unwrap();
        assert_eq!(locate_cavity(&resin, &params).unwrap(), None);
    }

    #[test]
    fn no_gel_on_the_resin() {
        let model = StereoscopeModel::default();
        let image =
            render_stereoscope(&model, &SampleHolder::default(), [-9.0, 0.0, 80.0], 80.0, 1)
                .unwrap();
        assert_eq!(locate_gel(&image, &GelParams::default()).unwrap(), None);
    }
}
