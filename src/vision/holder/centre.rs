//! The holder centre from its markers (seed 000 III-C): Algorithm 1's orthogonal line through
//! each marker's centroid, and the least-squares point nearest to all of them (eq. 10).
//!
//! Algorithm 1 finds α*, the direction of the shortest chord through the centroid: across the
//! radial bar, since the circle pulls the centroid off the crossing onto that bar. Its step 16
//! as printed makes u⊥ = (−sin α*, cos α*) the line's normal, which would lay the line along
//! the shortest chord (tangent to the ring of markers, missing the centre); we take the line
//! through the centroid *along* u⊥, the marker's radial bar, i.e. with unit normal
//! (cos α*, sin α*), so that every line passes through the holder centre. u⊥ is then refined
//! to the marker's major principal axis (its mirror axis, exact for the symmetric marker,
//! where α* has only the 1° grid of 𝒜 and a flat minimum); a marker whose α* is more than
//! [`MAX_AXIS_DISAGREEMENT_DEG`] off that axis is not a whole marker and is dropped.

use super::stitch::Mosaic;
use super::{FoundMarker, HolderParams};
use opencv::core::{self, Mat, Point, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Largest angle between Algorithm 1's u⊥ and the principal axis, degrees.
pub const MAX_AXIS_DISAGREEMENT_DEG: f64 = 12.0;

/// A marker's orthogonal line `a·x + b·y + c0 = 0` in the stage frame, mm (Algorithm 1).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OrthogonalLine {
    /// Unit normal (a, b).
    pub normal: [f64; 2],
    /// Offset c0, mm.
    pub c0_mm: f64,
    /// The marker centroid the line passes through, stage mm.
    pub through_mm: [f64; 2],
    /// Unit vector along the line from the centroid towards the circle end: inward.
    pub inward: [f64; 2],
    /// α*, the shortest chord's direction, degrees (image frame, 0…180).
    pub chord_deg: f64,
}

/// The holder centre of eq. 10.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HolderCentre {
    /// The centre, stage mm.
    pub centre_mm: [f64; 2],
    /// Markers whose lines entered the final fit.
    pub markers_used: usize,
    /// RMS distance of those lines from the centre, µm.
    pub rms_um: f64,
    /// The centre is the cavity's circle, which those markers' lines corroborate
    /// ([`super::cavity::centre_with_cavity`]); otherwise it is eq. 10's.
    pub from_cavity: bool,
}

/// Algorithm 1 for one contour (mosaic px), then the line in the stage frame. `None` when no
/// chord exists or α* disagrees with the principal axis.
pub(super) fn orthogonal_line(
    contour: &[[f64; 2]],
    c: [f64; 2],
    m: &core::Moments,
    mosaic: &Mosaic,
    params: &HolderParams,
) -> Option<OrthogonalLine> {
    let mut best: Option<(f64, f64)> = None;
    let steps = (180.0 / params.template_step_deg).ceil() as usize;
    for i in 0..steps {
        let alpha = (i as f64 * params.template_step_deg).to_radians();
        if let Some(len) = chord_length(contour, c, [alpha.cos(), alpha.sin()])
            && best.is_none_or(|(l, _)| len < l)
        {
            best = Some((len, alpha));
        }
    }
    let (_, alpha) = best?;
    let u_perp = [-alpha.sin(), alpha.cos()];
    let theta = 0.5 * (2.0 * m.mu11).atan2(m.mu20 - m.mu02);
    let axis = [theta.cos(), theta.sin()];
    let cos = (u_perp[0] * axis[0] + u_perp[1] * axis[1]).abs().min(1.0);
    if cos.acos().to_degrees() > MAX_AXIS_DISAGREEMENT_DEG {
        return None;
    }
    let sign = circle_end_sign(contour, c, axis, params.circle_radius_um / mosaic.um_per_px)?;
    let inward = [axis[0] * sign, axis[1] * sign];
    let through_mm = mosaic.stage_mm_from_px(c);
    let normal = [-axis[1], axis[0]];
    Some(OrthogonalLine {
        normal,
        c0_mm: -(normal[0] * through_mm[0] + normal[1] * through_mm[1]),
        through_mm,
        inward,
        chord_deg: alpha.to_degrees(),
    })
}

/// Length of the chord of the polygon through `c` along `u`: the nearest crossing on each side
/// (Algorithm 1's CLOSESTPAIR).
fn chord_length(contour: &[[f64; 2]], c: [f64; 2], u: [f64; 2]) -> Option<f64> {
    let (mut plus, mut minus) = (f64::INFINITY, f64::NEG_INFINITY);
    let n = contour.len();
    for i in 0..n {
        let (p, q) = (contour[i], contour[(i + 1) % n]);
        let e = [q[0] - p[0], q[1] - p[1]];
        let den = u[0] * e[1] - u[1] * e[0];
        if den.abs() < 1e-12 {
            continue;
        }
        let w = [p[0] - c[0], p[1] - c[1]];
        let t = (w[0] * e[1] - w[1] * e[0]) / den;
        let s = (w[0] * u[1] - w[1] * u[0]) / den;
        if !(0.0..=1.0).contains(&s) {
            continue;
        }
        if t > 0.0 {
            plus = plus.min(t);
        } else {
            minus = minus.max(t);
        }
    }
    (plus.is_finite() && minus.is_finite()).then_some(plus - minus)
}

/// +1 when the circle is at the +axis end of the marker, −1 otherwise: the end whose last
/// `depth_px` along the axis holds more area (a half disk against the bar's end).
fn circle_end_sign(
    contour: &[[f64; 2]],
    c: [f64; 2],
    axis: [f64; 2],
    depth_px: f64,
) -> Option<f64> {
    let poly: Vector<Point> = contour
        .iter()
        .map(|p| Point::new(p[0] as i32, p[1] as i32))
        .collect();
    let rect = imgproc::bounding_rect(&poly).ok()?;
    let mut mask =
        Mat::new_rows_cols_with_default(rect.height, rect.width, core::CV_8UC1, Scalar::all(0.0))
            .ok()?;
    let polys = Vector::<Vector<Point>>::from_iter([poly]);
    imgproc::fill_poly(
        &mut mask,
        &polys,
        Scalar::all(255.0),
        imgproc::LINE_8,
        0,
        Point::new(-rect.x, -rect.y),
    )
    .ok()?;
    let mut s = Vec::new();
    for y in 0..rect.height {
        let row = mask.at_row::<u8>(y).ok()?;
        for (x, &v) in row.iter().enumerate() {
            if v > 0 {
                let p = [
                    f64::from(rect.x) + x as f64 - c[0],
                    f64::from(rect.y + y) - c[1],
                ];
                s.push(p[0] * axis[0] + p[1] * axis[1]);
            }
        }
    }
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let low_end = s.iter().filter(|&&v| v < lo + depth_px).count();
    let high_end = s.iter().filter(|&&v| v > hi - depth_px).count();
    (low_end != high_end).then_some(if high_end > low_end { 1.0 } else { -1.0 })
}

/// The holder centre (seed 000 eq. 10, w_i = 1) from the markers' orthogonal lines, dropping one
/// at a time the line farthest from the centre while it is beyond `max_line_residual_um` or the
/// centre lies behind its marker (against the circle end), and while the lines miss their
/// centre by more than `max_centre_rms_um` RMS with more than `min_markers` left (one misread
/// marker among agreeing ones); refused when the `min_markers` left still miss it by that much.
/// `Err` says why there is no centre.
pub fn locate_centre(
    markers: &[FoundMarker],
    params: &HolderParams,
) -> Result<HolderCentre, String> {
    let mut lines: Vec<&OrthogonalLine> = markers.iter().map(|m| &m.line).collect();
    loop {
        if lines.len() < params.min_markers {
            return Err(format!(
                "{} usable markers, at least {} needed",
                lines.len(),
                params.min_markers
            ));
        }
        let centre = least_squares(&lines)?;
        let badness = |l: &OrthogonalLine| line_badness_um(l, centre);
        let (worst, bad) = lines
            .iter()
            .enumerate()
            .map(|(i, l)| (i, badness(l)))
            .fold((0, f64::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
        if bad > params.max_line_residual_um {
            lines.remove(worst);
            continue;
        }
        let ss: f64 = lines.iter().map(|l| badness(l).powi(2)).sum();
        let rms_um = (ss / lines.len() as f64).sqrt();
        if rms_um > params.max_centre_rms_um && lines.len() > params.min_markers {
            lines.remove(worst);
            continue;
        }
        if rms_um > params.max_centre_rms_um {
            return Err(format!(
                "the {} markers' lines miss their common centre by {rms_um:.0} µm RMS (at most \
                 {:.0} µm): the markers disagree; check the holder and the scan",
                lines.len(),
                params.max_centre_rms_um
            ));
        }
        return Ok(HolderCentre {
            centre_mm: centre,
            markers_used: lines.len(),
            rms_um,
            from_cavity: false,
        });
    }
}

/// The distance of `centre` (stage mm) from the marker's line, µm; infinite when `centre` lies
/// behind the marker (against its circle end, which points inward).
pub(super) fn line_badness_um(l: &OrthogonalLine, centre: [f64; 2]) -> f64 {
    let r = (l.normal[0] * centre[0] + l.normal[1] * centre[1] + l.c0_mm).abs() * 1e3;
    let ahead =
        (centre[0] - l.through_mm[0]) * l.inward[0] + (centre[1] - l.through_mm[1]) * l.inward[1];
    if ahead <= 0.0 { f64::INFINITY } else { r }
}

/// Eq. 10: the normal equations of Σ (a x + b y + c)², refused when the lines are too close to
/// parallel (smallest eigenvalue below 3 % of the mean).
fn least_squares(lines: &[&OrthogonalLine]) -> Result<[f64; 2], String> {
    let (mut saa, mut sab, mut sbb, mut sac, mut sbc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for l in lines {
        let [a, b] = l.normal;
        saa += a * a;
        sab += a * b;
        sbb += b * b;
        sac += a * l.c0_mm;
        sbc += b * l.c0_mm;
    }
    let m = nalgebra::Matrix2::new(saa, sab, sab, sbb);
    let eig = m.symmetric_eigenvalues();
    if eig.min() < 0.03 * (saa + sbb) / 2.0 {
        return Err(format!(
            "the {} markers' lines are nearly parallel (eigenvalues {:.3}, {:.3})",
            lines.len(),
            eig[0],
            eig[1]
        ));
    }
    let x = m
        .try_inverse()
        .map(|inv| inv * nalgebra::Vector2::new(-sac, -sbc))
        .ok_or_else(|| "the markers' lines do not meet".to_string())?;
    Ok([x.x, x.y])
}
