//! The hybrid markers in the mosaic (seed 000 III-C, eq. 8–9): dark regions against the local
//! resin level, their outer contours, the Hu-moment dissimilarity of eq. 9 against the marker
//! template rotated 0:1:179°, acceptance below τ, and IoU non-maximum suppression.

use super::centre::{OrthogonalLine, orthogonal_line};
use super::stitch::Mosaic;
use super::{HolderParams, OP};
use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Largest spread (max − min) of ln|φ_k| over the template's rotations for φ_k to enter eq. 9,
/// τ itself: a rotated copy of the template must pass. At 20 µm/px this keeps φ1–φ3 (spreads
/// 0.01, 0.05, 0.07); φ4–φ6 move by 0.4–0.7 with rasterisation alone and φ7, which vanishes on
/// the mirror-symmetric marker, by 6.
pub const STABLE_LOG_SPREAD: f64 = 0.1;

/// The marker template of seed 000 III-C (a cross with the circle at the inner end of its
/// radial bar) rasterised at the analysis scale for each rotation θ of 0:step:179°, with the
/// Hu invariants (eq. 8) of each.
#[derive(Clone, Debug)]
pub struct MarkerTemplate {
    /// The rotations, degrees.
    pub angles_deg: Vec<f64>,
    /// Hu invariants φ1…φ7 of each rotation.
    pub hu: Vec<[f64; 7]>,
    /// Which invariants enter eq. 9 (see [`STABLE_LOG_SPREAD`]).
    pub used: [bool; 7],
    /// The template's area, analysis px².
    pub area_px: f64,
}

impl MarkerTemplate {
    /// Rasterise the template for every rotation (seed 000 III-C: 0°:1°:179°).
    pub fn new(params: &HolderParams) -> Result<Self, VisionError> {
        let px = |um: f64| um / params.analysis_um_per_px;
        let (a, w, r) = (
            px(params.cross_arm_um) / 2.0,
            px(params.cross_width_um) / 2.0,
            px(params.circle_radius_um),
        );
        let side = (2.0 * (a + 2.0 * r) + 8.0).ceil() as i32;
        let mid = f64::from(side) / 2.0;
        let n = (180.0 / params.template_step_deg).ceil() as usize;
        let mut angles_deg = Vec::with_capacity(n);
        let mut hu = Vec::with_capacity(n);
        let mut area_px = 0.0;
        for i in 0..n {
            let theta = i as f64 * params.template_step_deg;
            let (s, c) = theta.to_radians().sin_cos();
            let at = |x: f64, y: f64| {
                let p = [mid + x * c - y * s, mid + x * s + y * c];
                Point::new((p[0] * 16.0).round() as i32, (p[1] * 16.0).round() as i32)
            };
            let mut mask =
                Mat::new_rows_cols_with_default(side, side, core::CV_8UC1, Scalar::all(0.0))
                    .op(OP)?;
            let white = Scalar::all(255.0);
            for (lx, ly) in [(a, w), (w, a)] {
                let poly = Vector::<Point>::from_iter([
                    at(-lx, -ly),
                    at(lx, -ly),
                    at(lx, ly),
                    at(-lx, ly),
                ]);
                imgproc::fill_convex_poly(&mut mask, &poly, white, imgproc::LINE_8, 4).op(OP)?;
            }
            imgproc::circle(
                &mut mask,
                at(-a, 0.0),
                (r * 16.0).round() as i32,
                white,
                -1,
                imgproc::LINE_8,
                4,
            )
            .op(OP)?;
            let mask = pore_smoothing(&mask, params)?;
            let contour = largest_contour(&mask)?;
            let m = imgproc::moments(&contour, false).op(OP)?;
            area_px = m.m00;
            hu.push(hu_of(&m)?);
            angles_deg.push(theta);
        }
        let mut used = [false; 7];
        for (k, u) in used.iter_mut().enumerate() {
            let logs = hu.iter().map(|h| h[k].abs().ln());
            let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            *u = (hi - lo).is_finite() && hi - lo < STABLE_LOG_SPREAD;
        }
        Ok(Self {
            angles_deg,
            hu,
            used,
            area_px,
        })
    }

    /// The least dissimilarity of eq. 9 over the rotations, and the rotation, degrees.
    pub fn dissimilarity(&self, hu: &[f64; 7]) -> (f64, f64) {
        self.hu
            .iter()
            .zip(&self.angles_deg)
            .map(|(t, &deg)| (hu_distance(hu, t, &self.used), deg))
            .fold(
                (f64::INFINITY, 0.0),
                |best, x| if x.0 < best.0 { x } else { best },
            )
    }
}

/// Eq. 9 over the invariants `used`: Σ_k |ln|φ_k(C)| − ln|φ_k(T)||.
pub fn hu_distance(c: &[f64; 7], t: &[f64; 7], used: &[bool; 7]) -> f64 {
    (0..7)
        .filter(|&k| used[k])
        .map(|k| (c[k].abs().ln() - t[k].abs().ln()).abs())
        .sum()
}

fn hu_of(m: &core::Moments) -> Result<[f64; 7], VisionError> {
    let mut hu = [0.0; 7];
    imgproc::hu_moments(*m, &mut hu).op(OP)?;
    Ok(hu)
}

fn largest_contour(mask: &Mat) -> Result<Vector<Point>, VisionError> {
    let mut contours = Vector::<Vector<Point>>::new();
    imgproc::find_contours_def(
        mask,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_NONE,
    )
    .op(OP)?;
    let mut best = Vector::new();
    let mut best_area = -1.0;
    for c in contours {
        let a = imgproc::contour_area_def(&c).op(OP)?;
        if a > best_area {
            best_area = a;
            best = c;
        }
    }
    Ok(best)
}

/// One marker accepted in the mosaic.
#[derive(Clone, Debug)]
pub struct FoundMarker {
    /// Its outer contour, mosaic px.
    pub contour: Vec<[f64; 2]>,
    /// Its centroid (eq. 8: m10/m00, m01/m00), mosaic px.
    pub centroid_px: [f64; 2],
    /// The least Hu dissimilarity of eq. 9.
    pub dissimilarity: f64,
    /// The template rotation that gave it, degrees.
    pub template_deg: f64,
    /// Its orthogonal line (Algorithm 1) in the stage frame.
    pub line: OrthogonalLine,
}

/// The markers of the mosaic (seed 000 III-C): regions where its [`resin_ratio`] `ratio` is
/// below `marker_ratio`, cleaned of their perforations and redrawn at half their depth; outer
/// contours of about the template's area lying wholly inside the mosaic; accepted when the
/// dissimilarity of eq. 9 is below τ; IoU NMS over their bounding boxes, most similar first.
pub fn find_markers(
    mosaic: &Mosaic,
    ratio: &Mat,
    template: &MarkerTemplate,
    params: &HolderParams,
) -> Result<Vec<FoundMarker>, VisionError> {
    let mask = marker_mask(ratio, params)?;
    let mut inside = Mat::default();
    let k3 = imgproc::get_structuring_element_def(imgproc::MORPH_RECT, Size::new(7, 7)).op(OP)?;
    imgproc::erode_def(&mosaic.valid, &mut inside, &k3).op(OP)?;
    let mut contours = Vector::<Vector<Point>>::new();
    imgproc::find_contours_def(
        &mask,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_NONE,
    )
    .op(OP)?;
    let mut accepted: Vec<(FoundMarker, Rect)> = Vec::new();
    let in_range =
        |m: &core::Moments| (0.6 * template.area_px..1.5 * template.area_px).contains(&m.m00);
    for c in contours {
        let m = imgproc::moments(&c, false).op(OP)?;
        if !in_range(&m) {
            continue;
        }
        let (c, m) = match at_half_depth(ratio, &c, params)? {
            Some(r) => {
                let rm = imgproc::moments(&r, false).op(OP)?;
                if in_range(&rm) { (r, rm) } else { (c, m) }
            }
            None => (c, m),
        };
        let mut whole = true;
        for p in &c {
            whole &= *inside.at_2d::<u8>(p.y, p.x).op(OP)? > 0;
        }
        if !whole {
            continue;
        }
        let (d, deg) = template.dissimilarity(&hu_of(&m)?);
        if d >= params.tau {
            continue;
        }
        let contour: Vec<[f64; 2]> = c.iter().map(|p| [f64::from(p.x), f64::from(p.y)]).collect();
        let centroid_px = [m.m10 / m.m00, m.m01 / m.m00];
        let Some(line) = orthogonal_line(&contour, centroid_px, &m, mosaic, params) else {
            continue;
        };
        let rect = imgproc::bounding_rect(&c).op(OP)?;
        accepted.push((
            FoundMarker {
                contour,
                centroid_px,
                dissimilarity: d,
                template_deg: deg,
                line,
            },
            rect,
        ));
    }
    accepted.sort_by(|a, b| a.0.dissimilarity.total_cmp(&b.0.dissimilarity));
    let mut kept: Vec<(FoundMarker, Rect)> = Vec::new();
    for (m, r) in accepted {
        if kept.iter().all(|(_, k)| iou(*k, r) <= params.nms_iou) {
            kept.push((m, r));
        }
    }
    Ok(kept.into_iter().map(|(m, _)| m).collect())
}

/// Intersection over union of two boxes.
fn iou(a: Rect, b: Rect) -> f64 {
    let i = f64::from((a & b).area());
    let u = f64::from(a.area()) + f64::from(b.area()) - i;
    if u > 0.0 { i / u } else { 0.0 }
}

/// The mosaic over its grey closing wider than a marker (the resin level with the markers
/// filled in; outside the mosaic counts as resin): 1 on the resin, below it on the markers and
/// the cavity's wall, whatever the light's vignetting and the resin's contrast (32-bit float).
pub fn resin_ratio(mosaic: &Mosaic, params: &HolderParams) -> Result<Mat, VisionError> {
    let filled = mosaic.outside_as_resin()?;
    let reach_um = 2.0 * params.circle_radius_um + params.cross_width_um;
    let k = odd((reach_um / params.analysis_um_per_px).ceil() as i32);
    let kernel =
        imgproc::get_structuring_element_def(imgproc::MORPH_RECT, Size::new(k, k)).op(OP)?;
    let mut resin = Mat::default();
    imgproc::morphology_ex_def(&filled, &mut resin, imgproc::MORPH_CLOSE, &kernel).op(OP)?;
    let mut floor = Mat::default();
    core::max(&resin, &Scalar::all(1.0), &mut floor).op(OP)?;
    let mut ratio = Mat::default();
    core::divide2(&filled, &floor, &mut ratio, 1.0, -1).op(OP)?;
    Ok(ratio)
}

/// 255 where the [`resin_ratio`] is below `marker_ratio`, after [`pore_smoothing`].
fn marker_mask(ratio: &Mat, params: &HolderParams) -> Result<Mat, VisionError> {
    let mut dark = Mat::default();
    imgproc::threshold(
        ratio,
        &mut dark,
        params.marker_ratio,
        255.0,
        imgproc::THRESH_BINARY_INV,
    )
    .op(OP)?;
    let mut dark8 = Mat::default();
    dark.convert_to(&mut dark8, core::CV_8U, 1.0, 0.0).op(OP)?;
    pore_smoothing(&dark8, params)
}

/// The marker's contour redrawn at half its depth: the ratio image around `contour`
/// (half a bar's width of margin) thresholded halfway between the resin (1) and the median
/// ratio inside the contour, then [`pore_smoothing`]. A blurred edge crosses that level where
/// the edge truly is, whatever the marker's contrast; the fixed `marker_ratio` puts it outside
/// a dark marker's edge and inside a pale one's, and the marker comes out fat or thin for
/// eq. 9 (the other generator's markers at 45 % of the resin came out 2–3 % fat and scored
/// 0.107–0.122, just above τ). `None` when nothing is left at that level.
fn at_half_depth(
    ratio: &Mat,
    contour: &Vector<Point>,
    params: &HolderParams,
) -> Result<Option<Vector<Point>>, VisionError> {
    let rect = imgproc::bounding_rect(contour).op(OP)?;
    let margin = (0.5 * params.cross_width_um / params.analysis_um_per_px).ceil() as i32;
    let frame = Rect::new(0, 0, ratio.cols(), ratio.rows());
    let grown = Rect::new(
        rect.x - margin,
        rect.y - margin,
        rect.width + 2 * margin,
        rect.height + 2 * margin,
    ) & frame;
    let mut inside =
        Mat::new_rows_cols_with_default(grown.height, grown.width, core::CV_8UC1, Scalar::all(0.0))
            .op(OP)?;
    let polys = Vector::<Vector<Point>>::from_iter([contour.clone()]);
    let offset = Point::new(-grown.x, -grown.y);
    imgproc::fill_poly(
        &mut inside,
        &polys,
        Scalar::all(255.0),
        imgproc::LINE_8,
        0,
        offset,
    )
    .op(OP)?;
    let crop = ratio.roi(grown).op(OP)?;
    let mut levels = Vec::new();
    for y in 0..grown.height {
        let (r, m) = (
            crop.at_row::<f32>(y).op(OP)?,
            inside.at_row::<u8>(y).op(OP)?,
        );
        levels.extend(r.iter().zip(m).filter(|(_, m)| **m > 0).map(|(r, _)| *r));
    }
    if levels.is_empty() {
        return Ok(None);
    }
    let mid = levels.len() / 2;
    let median = *levels.select_nth_unstable_by(mid, f32::total_cmp).1;
    let level = 0.5 * (1.0 + f64::from(median));
    let mut dark = Mat::default();
    imgproc::threshold(&crop, &mut dark, level, 255.0, imgproc::THRESH_BINARY_INV).op(OP)?;
    let mut dark8 = Mat::default();
    dark.convert_to(&mut dark8, core::CV_8U, 1.0, 0.0).op(OP)?;
    let cleaned = pore_smoothing(&dark8, params)?;
    let mut found = Vector::<Vector<Point>>::new();
    imgproc::find_contours(
        &cleaned,
        &mut found,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_NONE,
        Point::new(grown.x, grown.y),
    )
    .op(OP)?;
    let mut best: Option<(f64, Vector<Point>)> = None;
    for c in found {
        let area = imgproc::contour_area_def(&c).op(OP)?;
        if best.as_ref().is_none_or(|(a, _)| area > *a) {
            best = Some((area, c));
        }
    }
    Ok(best.map(|(_, c)| c))
}

/// An opening then a closing by a disc a quarter of the bar's width: specks and dark
/// perforations bulging past the marker's edge are removed first, then bright perforations
/// are filled (closing first bridged a row of bulging holes into a band along the edge: the
/// other generator's markers came out 3.5 % fat, and eq. 9 refused them). The template goes
/// through it too, so the corners it rounds are rounded on both sides of eq. 9.
fn pore_smoothing(mask: &Mat, params: &HolderParams) -> Result<Mat, VisionError> {
    let pores = odd((params.cross_width_um * 0.25 / params.analysis_um_per_px).ceil() as i32);
    let small =
        imgproc::get_structuring_element_def(imgproc::MORPH_ELLIPSE, Size::new(pores, pores))
            .op(OP)?;
    let mut opened = Mat::default();
    imgproc::morphology_ex_def(mask, &mut opened, imgproc::MORPH_OPEN, &small).op(OP)?;
    let mut closed = Mat::default();
    imgproc::morphology_ex_def(&opened, &mut closed, imgproc::MORPH_CLOSE, &small).op(OP)?;
    Ok(closed)
}

fn odd(n: i32) -> i32 {
    n.max(1) | 1
}
