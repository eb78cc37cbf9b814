//! The injection needle's tip in the microscope image, for teaching injection point B by
//! vision (seed 001 "Preparation for the experimental study": the tip brought onto the image
//! centre at the agarose surface), and the first touch of the agarose by frame difference
//! (seed 000 III-D's contact detection, here on the MAM's agarose).
//!
//! The needle is found as what changed against a reference frame taken with it elsewhere (the
//! dish does not move meanwhile): the largest region darker (bright field) or brighter (dark
//! background) than the reference by more than a few noise σ. It enters the frame from one
//! side; its tip is the region's point farthest from where it crosses the frame edge, taken as
//! the mean of the ten farthest pixels (seed 000 III-D: the mean of ten samples near the
//! extremity).

use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Rect};
use opencv::imgproc;
use opencv::prelude::*;

/// Smallest region, px, taken for a needle (specks and noise are smaller).
const MIN_NEEDLE_AREA_PX: i32 = 400;

/// A needle seen in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeedleSighting {
    /// The tip, px (sub-pixel: the mean of the ten pixels farthest from the entry edge).
    pub tip_px: [f64; 2],
    /// Area of the needle region, px.
    pub area_px: i32,
}

fn gray(image: &Mat) -> Result<Mat, VisionError> {
    let mut g = Mat::default();
    if image.channels() == 1 {
        image.copy_to(&mut g).op("needle: copy gray")?;
    } else {
        imgproc::cvt_color_def(image, &mut g, imgproc::COLOR_BGR2GRAY).op("needle: gray")?;
    }
    let mut f = Mat::default();
    g.convert_to(&mut f, core::CV_32F, 1.0, 0.0)
        .op("needle: to float")?;
    Ok(f)
}

/// Robust σ of `diff` (median absolute deviation × 1.4826) over a coarse sample of pixels.
fn noise_sigma(diff: &Mat) -> Result<f64, VisionError> {
    let mut values = Vec::with_capacity(4096);
    let step = ((diff.rows() * diff.cols()) as usize / 4096).max(1);
    let data = diff.data_typed::<f32>().op("needle: read diff")?;
    values.extend(data.iter().step_by(step).map(|v| v.abs()));
    values.sort_by(f32::total_cmp);
    Ok(f64::from(values[values.len() / 2]) * 1.4826)
}

/// Where the needle is in `frame`, against `reference` (same size, the needle elsewhere), or
/// `None` when nothing needle-sized changed.
pub fn find_needle(reference: &Mat, frame: &Mat) -> Result<Option<NeedleSighting>, VisionError> {
    if reference.size().op("needle: size")? != frame.size().op("needle: size")? {
        return Err(VisionError::InvalidImage {
            op: "needle tip",
            reason: "reference and frame differ in size".into(),
        });
    }
    let (r, f) = (gray(reference)?, gray(frame)?);
    let mut diff = Mat::default();
    core::subtract_def(&r, &f, &mut diff).op("needle: difference")?;
    let mut smooth = Mat::default();
    imgproc::gaussian_blur_def(&diff, &mut smooth, core::Size::new(5, 5), 1.5)
        .op("needle: smooth")?;
    let threshold = (4.0 * noise_sigma(&smooth)?).max(6.0);
    let mut best: Option<NeedleSighting> = None;
    for sign in [1.0, -1.0] {
        let mut signed = Mat::default();
        smooth
            .convert_to(&mut signed, core::CV_32F, sign, 0.0)
            .op("needle: sign")?;
        let mut mask = Mat::default();
        imgproc::threshold(&signed, &mut mask, threshold, 255.0, imgproc::THRESH_BINARY)
            .op("needle: threshold")?;
        let mut mask8 = Mat::default();
        mask.convert_to(&mut mask8, core::CV_8U, 1.0, 0.0)
            .op("needle: mask")?;
        if let Some(s) = largest_region_tip(&mask8)?
            && best.is_none_or(|b| s.area_px > b.area_px)
        {
            best = Some(s);
        }
    }
    Ok(best)
}

/// The tip of the largest region of `mask`: the mean of its ten pixels farthest from where it
/// touches the frame edge (from its centroid when it touches no edge).
fn largest_region_tip(mask: &Mat) -> Result<Option<NeedleSighting>, VisionError> {
    let mut labels = Mat::default();
    let mut stats = Mat::default();
    let mut centroids = Mat::default();
    let n =
        imgproc::connected_components_with_stats_def(mask, &mut labels, &mut stats, &mut centroids)
            .op("needle: regions")?;
    let mut largest = (0, 0);
    for i in 1..n {
        let area = *stats
            .at_2d::<i32>(i, imgproc::CC_STAT_AREA)
            .op("needle: area")?;
        if area > largest.1 {
            largest = (i, area);
        }
    }
    let (label, area) = largest;
    if area < MIN_NEEDLE_AREA_PX {
        return Ok(None);
    }
    let (w, h) = (mask.cols(), mask.rows());
    let mut pixels = Vec::with_capacity(area as usize);
    let mut edge = ([0.0f64; 2], 0.0f64);
    for y in 0..h {
        let row = labels.at_row::<i32>(y).op("needle: labels")?;
        for (x, &l) in row.iter().enumerate() {
            if l != label {
                continue;
            }
            let x = x as i32;
            pixels.push([f64::from(x), f64::from(y)]);
            if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                edge.0[0] += f64::from(x);
                edge.0[1] += f64::from(y);
                edge.1 += 1.0;
            }
        }
    }
    let from = if edge.1 > 0.0 {
        [edge.0[0] / edge.1, edge.0[1] / edge.1]
    } else {
        [
            *centroids.at_2d::<f64>(label, 0).op("needle: centroid")?,
            *centroids.at_2d::<f64>(label, 1).op("needle: centroid")?,
        ]
    };
    let d2 = |p: &[f64; 2]| (p[0] - from[0]).powi(2) + (p[1] - from[1]).powi(2);
    pixels.sort_by(|a, b| d2(b).total_cmp(&d2(a)));
    let far = &pixels[..pixels.len().min(10)];
    let k = far.len() as f64;
    let tip_px = [
        far.iter().map(|p| p[0]).sum::<f64>() / k,
        far.iter().map(|p| p[1]).sum::<f64>() / k,
    ];
    Ok(Some(NeedleSighting {
        tip_px,
        area_px: area,
    }))
}

/// How much the agarose just ahead of the tip changed between `before` and `after`: the mean
/// absolute gray difference in a 10 × 10 px box 6 px ahead of `tip_px` along `ahead` (a unit
/// vector in px, the needle's direction of travel seen in the image), in units of the frames'
/// noise σ. The tip pressing into the agarose dimples it there; the needle does not reach it.
pub fn contact_score(
    before: &Mat,
    after: &Mat,
    tip_px: [f64; 2],
    ahead: [f64; 2],
) -> Result<f64, VisionError> {
    let (b, a) = (gray(before)?, gray(after)?);
    let mut diff = Mat::default();
    core::absdiff(&b, &a, &mut diff).op("contact: difference")?;
    let sigma = noise_sigma(&diff)?.max(0.5);
    let centre = [tip_px[0] + 6.0 * ahead[0], tip_px[1] + 6.0 * ahead[1]];
    let half = 5;
    let x0 = (centre[0].round() as i32 - half).clamp(0, diff.cols() - 1);
    let y0 = (centre[1].round() as i32 - half).clamp(0, diff.rows() - 1);
    let roi = Rect::new(
        x0,
        y0,
        (2 * half).min(diff.cols() - x0),
        (2 * half).min(diff.rows() - y0),
    );
    let window = diff.roi(roi).op("contact: window")?;
    let mean = core::mean_def(&window).op("contact: mean")?;
    Ok(mean[0] / sigma)
}
