//! The yolk test (robustness step after seed 001 Fig. 1a-vii) on the yolk map of
//! [`super::yolk_map`]: blob candidates at the widest point of yolk-like blobs, and the contrast
//! of a circle.

use opencv::core::{self, CV_8U, Mat, Point, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::circles::{Candidate, CandidateSource};
use super::histogram::histogram;
use super::threshold::{binarize, otsu_threshold};
use crate::vision::error::{CvContext, VisionError};

/// Blob candidates: threshold the smoothed yolk map (after [`super::circles::smooth`]) inside `roi` at three nested Otsu levels
/// (specimen against background, then within what lies above: yolk against body, black eye
/// against paler yolk), so the yolk stands out on its own at one of them; for each blob take its widest point (distance-transform maximum) as centre
/// and the distance as radius, kept when that radius is within `[min, max]` px. The centre of a
/// yolk ball with its extension is where the blob is widest, not its centroid.
pub fn blob_candidates(
    smoothed_map: &Mat,
    roi: Rect,
    radius_px: [f64; 2],
) -> Result<Vec<Candidate>, VisionError> {
    const OP: &str = "yolk blobs";
    let crop = smoothed_map.roi(roi).op(OP)?.try_clone().op(OP)?;
    let hist = histogram(&crop)?;
    let mut levels = vec![otsu_threshold(&hist, 0, 255)];
    for _ in 0..2 {
        match levels.last() {
            Some(&last) if last < 254 => levels.push(otsu_threshold(&hist, last + 1, 255)),
            _ => break,
        }
    }
    let mut out = Vec::new();
    for level in levels.into_iter().filter(|&l| l > 0) {
        out.extend(blobs_above(&crop, level, roi, radius_px)?);
    }
    Ok(out)
}

/// Fills the holes of a binary mask (background not connected to the border), so pigment spots
/// on a bright yolk (dark-field) do not shrink its inscribed circle.
fn fill_holes(mask: &Mat) -> Result<Mat, VisionError> {
    const OP: &str = "yolk blobs (hole filling)";
    let mut outside = Mat::default();
    let black = Scalar::all(0.0);
    core::copy_make_border(mask, &mut outside, 1, 1, 1, 1, core::BORDER_CONSTANT, black).op(OP)?;
    let white = Scalar::all(255.0);
    imgproc::flood_fill(&mut outside, Point::new(0, 0), white, None, black, black, 4).op(OP)?;
    let reached = outside
        .roi(Rect::new(1, 1, mask.cols(), mask.rows()))
        .op(OP)?;
    let (mut holes, mut filled) = (Mat::default(), Mat::default());
    core::bitwise_not(&reached, &mut holes, &core::no_array()).op(OP)?;
    core::bitwise_or(mask, &holes, &mut filled, &core::no_array()).op(OP)?;
    Ok(filled)
}

fn blobs_above(
    crop: &Mat,
    level: u8,
    roi: Rect,
    [min_radius_px, max_radius_px]: [f64; 2],
) -> Result<Vec<Candidate>, VisionError> {
    const OP: &str = "yolk blobs";
    let mask = fill_holes(&binarize(crop, level)?)?;
    let mut dist = Mat::default();
    imgproc::distance_transform(
        &mask,
        &mut dist,
        imgproc::DIST_L2,
        imgproc::DIST_MASK_5,
        core::CV_32F,
    )
    .op(OP)?;
    let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let count = imgproc::connected_components_with_stats(
        &mask,
        &mut labels,
        &mut stats,
        &mut centroids,
        8,
        core::CV_32S,
    )
    .op(OP)?;
    let mut out = Vec::new();
    let min_area = std::f64::consts::PI * min_radius_px * min_radius_px;
    for label in 1..count {
        let area = f64::from(*stats.at_2d::<i32>(label, imgproc::CC_STAT_AREA).op(OP)?);
        if area < min_area {
            continue;
        }
        let stat = |which| stats.at_2d::<i32>(label, which).copied().op(OP);
        let [x, y, w, h] = [
            imgproc::CC_STAT_LEFT,
            imgproc::CC_STAT_TOP,
            imgproc::CC_STAT_WIDTH,
            imgproc::CC_STAT_HEIGHT,
        ]
        .map(stat);
        let (x, y) = (x?, y?);
        let bbox = Rect::new(x, y, w?, h?);
        let mut blob = Mat::default();
        let id = Scalar::all(f64::from(label));
        core::compare(&labels.roi(bbox).op(OP)?, &id, &mut blob, core::CMP_EQ).op(OP)?;
        let (mut widest, mut at) = (0.0, Point::default());
        let dist_in_box = dist.roi(bbox).op(OP)?;
        core::min_max_loc(
            &dist_in_box,
            None,
            Some(&mut widest),
            None,
            Some(&mut at),
            &blob,
        )
        .op(OP)?;
        if (min_radius_px..=max_radius_px).contains(&widest) {
            out.push(Candidate {
                center_px: [f64::from(at.x + x + roi.x), f64::from(at.y + y + roi.y)],
                radius_px: widest,
                source: CandidateSource::Blob,
                contrast: None,
            });
        }
    }
    Ok(out)
}

/// Outer radius of the surround of [`yolk_contrast`], in radii of the circle.
pub const SURROUND_RADII: f64 = 1.5;

/// Angular sectors of the rim test.
const RIM_SECTORS: u32 = 8;
/// How many of the lowest rim sectors are averaged.
const RIM_LOW: usize = 3;

/// Yolk contrast of a circle, gray levels: the lowest of the mean `map` over the core
/// (r < 0.6·r0) and over each eighth of the inner rim (0.6–0.95·r0), minus the mean over the
/// surround (1.1–1.5·r0), clipped to the frame. Taking the lowest makes a circle score only
/// when it is filled *and* its edge lies on the blob's edge all round: a loose circle around a
/// small dark eye, or a wide one around yolk and body, has rim sectors that are not yolk.
pub fn yolk_contrast(map: &Mat, center: [f64; 2], radius: f64) -> Result<f64, VisionError> {
    const OP: &str = "yolk test";
    let outer = (SURROUND_RADII * radius).ceil() as i32 + 1;
    let (cx, cy) = (center[0].round() as i32, center[1].round() as i32);
    let frame = Rect::new(0, 0, map.cols(), map.rows());
    let window = Rect::new(cx - outer, cy - outer, 2 * outer + 1, 2 * outer + 1) & frame;
    if window.width <= 0 || window.height <= 0 {
        return Ok(0.0);
    }
    let local = Point::new(cx - window.x, cy - window.y);
    let crop = map.roi(window).op(OP)?;
    let mean_over = |from: f64, to: f64, degrees: [f64; 2]| -> Result<Option<f64>, VisionError> {
        let size = (window.height, window.width);
        let mut mask =
            Mat::new_rows_cols_with_default(size.0, size.1, CV_8U, Scalar::all(0.0)).op(OP)?;
        let r_out = ((to * radius).round() as i32).max(1);
        let axes = Size::new(r_out, r_out);
        let [start, end] = degrees;
        let white = Scalar::all(255.0);
        imgproc::ellipse(
            &mut mask,
            local,
            axes,
            0.0,
            start,
            end,
            white,
            -1,
            imgproc::LINE_8,
            0,
        )
        .op(OP)?;
        let r_in = (from * radius).round() as i32;
        if r_in > 0 {
            let black = Scalar::all(0.0);
            imgproc::circle(&mut mask, local, r_in, black, -1, imgproc::LINE_8, 0).op(OP)?;
        }
        if core::count_non_zero(&mask).op(OP)? == 0 {
            return Ok(None);
        }
        Ok(Some(core::mean(&crop, &mask).op(OP)?[0]))
    };
    let full = [0.0, 360.0];
    let (Some(core_mean), Some(surround)) = (
        mean_over(0.0, 0.6, full)?,
        mean_over(1.1, SURROUND_RADII, full)?,
    ) else {
        return Ok(0.0);
    };
    let step = 360.0 / f64::from(RIM_SECTORS);
    let mut rim = Vec::new();
    for k in 0..RIM_SECTORS {
        let start = step * f64::from(k);
        rim.extend(mean_over(0.6, 0.95, [start, start + step])?);
    }
    rim.sort_by(f64::total_cmp);
    let low = &rim[..rim.len().min(RIM_LOW)];
    let rim_low = low.iter().sum::<f64>() / low.len().max(1) as f64;
    Ok(core_mean.min(if low.is_empty() { core_mean } else { rim_low }) - surround)
}
