//! The classical pipette-tip locator (seed 000 III-D without the learned detector): the glass
//! is a thin structure darker than what lies under it, so the local median minus the image,
//! over a window wider than the glass near its tip, isolates it; the most elongated dark region
//! is the pipette, its end away from the frame's edge (or its narrower end) the tip, whose
//! first estimate is the seed's mean of ten samples near the extremity. At full resolution the
//! axis is refitted through the darkness centroids across it, and the tip's end along it is
//! fitted as the end of a blurred tapered bar ([`super::profile`]), so blur does not pull it in.

use super::profile::fit_end;
use super::{TipLocator, TipSighting};
use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Parameters of [`GlassTipLocator`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GlassTipParams {
    /// Width of the median window, full-resolution px: glass narrower than half of it is kept.
    pub kernel_px: i32,
    /// Threshold on the darkness, in robust noise σ above its median.
    pub threshold_sigmas: f64,
    /// Smallest region taken for a pipette, half-resolution px.
    pub min_area_px: i32,
    /// Smallest length over twice the rms width a pipette region has.
    pub min_elongation: f64,
}

impl Default for GlassTipParams {
    /// An 81 px window (0.49 mm at 6 µm/px: the glass within about 0.5 mm of its tip), 4 σ,
    /// 40 px, elongation 4.
    fn default() -> Self {
        Self {
            kernel_px: 81,
            threshold_sigmas: 4.0,
            min_area_px: 40,
            min_elongation: 4.0,
        }
    }
}

/// The classical locator of seed 000 III-D's pipette tip.
#[derive(Clone, Debug, Default)]
pub struct GlassTipLocator {
    /// Its parameters.
    pub params: GlassTipParams,
}

const OP: &str = "pipette tip";

impl TipLocator for GlassTipLocator {
    fn name(&self) -> &str {
        "glass darkness + blurred-end fit"
    }

    fn locate(&mut self, image: &Mat) -> Result<Option<TipSighting>, VisionError> {
        let gray = gray_f32(image)?;
        locate_in(&gray, &self.params, None)
    }
}

/// The tip in `gray`, the glass's darkness taken against the local median, or from `dark`
/// (full resolution, the same scale everywhere) when given.
pub(super) fn locate_in(
    gray: &Mat,
    params: &GlassTipParams,
    dark: Option<&Mat>,
) -> Result<Option<TipSighting>, VisionError> {
    let Some(coarse) = coarse_tip(gray, params, dark)? else {
        return Ok(None);
    };
    refine(gray, params, &coarse, dark)
}

pub(super) fn gray_f32(image: &Mat) -> Result<Mat, VisionError> {
    if image.empty() || image.rows() < 32 || image.cols() < 32 {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!("{} × {} px is too small", image.cols(), image.rows()),
        });
    }
    let mut g = Mat::default();
    match image.channels() {
        1 => image.copy_to(&mut g).op(OP)?,
        3 => imgproc::cvt_color_def(image, &mut g, imgproc::COLOR_BGR2GRAY).op(OP)?,
        n => {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: format!("{n} channels (gray or BGR expected)"),
            });
        }
    }
    let mut f = Mat::default();
    g.convert_to(&mut f, core::CV_32F, 1.0, 0.0).op(OP)?;
    Ok(f)
}

/// How much darker than its surroundings each pixel of `gray` is: the median over a `k` px
/// square (8-bit median: a structure narrower than half of it does not pull the median) minus
/// the pixel; textures average out to about 0, glass narrower than `k / 2` stands out.
fn darkness(gray: &Mat, k: i32) -> Result<Mat, VisionError> {
    let mut g8 = Mat::default();
    gray.convert_to(&mut g8, core::CV_8U, 1.0, 0.0).op(OP)?;
    let mut bg8 = Mat::default();
    imgproc::median_blur(&g8, &mut bg8, k | 1).op(OP)?;
    let mut bg = Mat::default();
    bg8.convert_to(&mut bg, core::CV_32F, 1.0, 0.0).op(OP)?;
    let mut out = Mat::default();
    core::subtract_def(&bg, gray, &mut out).op(OP)?;
    Ok(out)
}

/// The pipette found at half resolution, in full-resolution px.
struct Coarse {
    tip: [f64; 2],
    axis: [f64; 2],
    half_width: f64,
}

/// A dark region's shape: centroid, major axis, extent along it, rms width.
struct Region {
    pixels: Vec<[f64; 2]>,
    centre: [f64; 2],
    axis: [f64; 2],
    t_range: [f64; 2],
    rms_width: f64,
    weight: f64,
}

fn region_shape(pixels: Vec<[f64; 2]>, weight: f64) -> Region {
    let n = pixels.len() as f64;
    let c = pixels
        .iter()
        .fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    let centre = [c[0] / n, c[1] / n];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in &pixels {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let axis = [angle.cos(), angle.sin()];
    let (mut lo, mut hi, mut perp2) = (f64::MAX, f64::MIN, 0.0);
    for p in &pixels {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        let t = dx * axis[0] + dy * axis[1];
        let r = dx * axis[1] - dy * axis[0];
        lo = lo.min(t);
        hi = hi.max(t);
        perp2 += r * r;
    }
    Region {
        centre,
        axis,
        t_range: [lo, hi],
        rms_width: (perp2 / n).sqrt(),
        weight,
        pixels,
    }
}

fn coarse_tip(
    gray: &Mat,
    params: &GlassTipParams,
    dark: Option<&Mat>,
) -> Result<Option<Coarse>, VisionError> {
    let mut half = Mat::default();
    let size = Size::new(gray.cols() / 2, gray.rows() / 2);
    imgproc::resize(
        dark.unwrap_or(gray),
        &mut half,
        size,
        0.0,
        0.0,
        imgproc::INTER_AREA,
    )
    .op(OP)?;
    let bh = match dark {
        Some(_) => half,
        None => darkness(&half, params.kernel_px / 2)?,
    };
    let mut smooth = Mat::default();
    imgproc::gaussian_blur_def(&bh, &mut smooth, Size::new(0, 0), 2.0).op(OP)?;
    let threshold = robust_threshold(&smooth, params.threshold_sigmas)?;
    let mut mask = Mat::default();
    imgproc::threshold(&smooth, &mut mask, threshold, 255.0, imgproc::THRESH_BINARY).op(OP)?;
    let mut mask8 = Mat::default();
    mask.convert_to(&mut mask8, core::CV_8U, 1.0, 0.0).op(OP)?;
    let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let n = imgproc::connected_components_with_stats_def(
        &mask8,
        &mut labels,
        &mut stats,
        &mut centroids,
    )
    .op(OP)?;
    let mut pixels: Vec<Vec<[f64; 2]>> = vec![Vec::new(); n as usize];
    let mut weights = vec![0.0; n as usize];
    for y in 0..labels.rows() {
        let row = labels.at_row::<i32>(y).op(OP)?;
        let values = smooth.at_row::<f32>(y).op(OP)?;
        for (x, (&l, &v)) in row.iter().zip(values).enumerate() {
            if l > 0 {
                pixels[l as usize].push([x as f64, f64::from(y)]);
                weights[l as usize] += f64::from(v) - threshold;
            }
        }
    }
    let best = pixels
        .into_iter()
        .zip(weights)
        .filter(|(p, _)| p.len() as i32 >= params.min_area_px)
        .map(|(p, w)| region_shape(p, w))
        .filter(|r| elongation(r) >= params.min_elongation)
        .max_by(|a, b| (a.weight * elongation(a)).total_cmp(&(b.weight * elongation(b))));
    let Some(region) = best else {
        return Ok(None);
    };
    Ok(Some(tip_end(&region, size)))
}

fn elongation(r: &Region) -> f64 {
    (r.t_range[1] - r.t_range[0]) / (2.0 * r.rms_width + 1.0)
}

/// Median plus `k` robust σ (1.4826 × the median absolute deviation) of `img`'s values.
fn robust_threshold(img: &Mat, k: f64) -> Result<f64, VisionError> {
    let data = img.data_typed::<f32>().op(OP)?;
    let step = (data.len() / 20_000).max(1);
    let mut v: Vec<f32> = data.iter().step_by(step).copied().collect();
    v.sort_by(f32::total_cmp);
    let median = f64::from(v[v.len() / 2]);
    let mut dev: Vec<f64> = v.iter().map(|x| (f64::from(*x) - median).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let sigma = dev[dev.len() / 2] * 1.4826;
    Ok((median + k * sigma).max(median + 2.0))
}

/// The region's tip: the end away from the frame's edge, else the narrower end; the mean of
/// the ten pixels farthest towards it (seed 000 III-D), in full-resolution px.
fn tip_end(r: &Region, size: Size) -> Coarse {
    let len = r.t_range[1] - r.t_range[0];
    let t_of = |p: &[f64; 2]| (p[0] - r.centre[0]) * r.axis[0] + (p[1] - r.centre[1]) * r.axis[1];
    let end_stats = |lo: bool| {
        let near = |t: f64| {
            if lo {
                t < r.t_range[0] + 0.15 * len
            } else {
                t > r.t_range[1] - 0.15 * len
            }
        };
        let (mut edge, mut count, mut perp2) = (0usize, 0usize, 0.0);
        for p in r.pixels.iter().filter(|p| near(t_of(p))) {
            count += 1;
            let (dx, dy) = (p[0] - r.centre[0], p[1] - r.centre[1]);
            perp2 += (dx * r.axis[1] - dy * r.axis[0]).powi(2);
            let at_edge = p[0] < 2.0
                || p[1] < 2.0
                || p[0] > f64::from(size.width) - 3.0
                || p[1] > f64::from(size.height) - 3.0;
            edge += usize::from(at_edge);
        }
        (edge > 0, (perp2 / count.max(1) as f64).sqrt())
    };
    let (lo_edge, lo_width) = end_stats(true);
    let (hi_edge, hi_width) = end_stats(false);
    let tip_at_lo = match (lo_edge, hi_edge) {
        (false, true) => true,
        (true, false) => false,
        _ => lo_width <= hi_width,
    };
    let sign = if tip_at_lo { -1.0 } else { 1.0 };
    let mut sorted: Vec<&[f64; 2]> = r.pixels.iter().collect();
    sorted.sort_by(|a, b| (sign * t_of(b)).total_cmp(&(sign * t_of(a))));
    let far = &sorted[..sorted.len().min(10)];
    let k = far.len() as f64;
    let mean = far.iter().fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    let half_width = if tip_at_lo { lo_width } else { hi_width };
    Coarse {
        tip: [2.0 * mean[0] / k + 0.5, 2.0 * mean[1] / k + 0.5],
        axis: [-sign * r.axis[0], -sign * r.axis[1]],
        half_width: 2.0 * half_width,
    }
}

/// Bilinear sample of a `CV_32F` image, 0 outside.
fn sample(img: &Mat, x: f64, y: f64) -> f64 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (xi, yi) = (x0 as i32, y0 as i32);
    if xi < 0 || yi < 0 || xi + 1 >= img.cols() || yi + 1 >= img.rows() {
        return 0.0;
    }
    let at = |xx: i32, yy: i32| img.at_2d::<f32>(yy, xx).map_or(0.0, |v| f64::from(*v));
    let top = at(xi, yi) * (1.0 - fx) + at(xi + 1, yi) * fx;
    let bottom = at(xi, yi + 1) * (1.0 - fx) + at(xi + 1, yi + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// Samples inwards along the axis for the refits, px.
const INWARD_PX: f64 = 90.0;
/// Samples outwards beyond the coarse tip, px.
const OUTWARD_PX: f64 = 50.0;

fn refine(
    gray: &Mat,
    params: &GlassTipParams,
    coarse: &Coarse,
    dark: Option<&Mat>,
) -> Result<Option<TipSighting>, VisionError> {
    let band = (2.5 * coarse.half_width + 6.0).clamp(8.0, 60.0);
    let reach = INWARD_PX.max(OUTWARD_PX) + band + 4.0;
    let margin = f64::from(params.kernel_px);
    let full = Rect::new(0, 0, gray.cols(), gray.rows());
    let r = reach + margin;
    let roi = Rect::new(
        (coarse.tip[0] - r).floor() as i32,
        (coarse.tip[1] - r).floor() as i32,
        (2.0 * r).ceil() as i32,
        (2.0 * r).ceil() as i32,
    ) & full;
    if roi.width < 16 || roi.height < 16 {
        return Ok(None);
    }
    let bh = match dark {
        Some(d) => d.roi(roi).op(OP)?.try_clone().op(OP)?,
        None => darkness(&gray.roi(roi).op(OP)?.try_clone().op(OP)?, params.kernel_px)?,
    };
    let origin = [f64::from(roi.x), f64::from(roi.y)];
    let at = |p: [f64; 2]| sample(&bh, p[0] - origin[0], p[1] - origin[1]);
    let (mut d, mut tip) = (coarse.axis, coarse.tip);
    for _ in 0..2 {
        let n = [-d[1], d[0]];
        let mut pts = Vec::new();
        let mut t = 6.0;
        while t <= INWARD_PX {
            let (mut sw, mut swr) = (0.0, 0.0);
            let mut rho = -band;
            while rho <= band {
                let p = [
                    tip[0] + t * d[0] + rho * n[0],
                    tip[1] + t * d[1] + rho * n[1],
                ];
                let v = at(p).max(0.0);
                sw += v;
                swr += v * rho;
                rho += 1.0;
            }
            if sw > 0.0 {
                pts.push(([tip[0] + t * d[0], tip[1] + t * d[1]], swr / sw, sw));
            }
            t += 3.0;
        }
        if pts.len() < 5 {
            return Ok(None);
        }
        let centres: Vec<[f64; 2]> = pts
            .iter()
            .map(|(p, r, _)| [p[0] + r * n[0], p[1] + r * n[1]])
            .collect();
        let fitted = region_shape(centres, 0.0);
        let mut axis = fitted.axis;
        if axis[0] * d[0] + axis[1] * d[1] < 0.0 {
            axis = [-axis[0], -axis[1]];
        }
        let c = fitted.centre;
        let s = (tip[0] - c[0]) * axis[0] + (tip[1] - c[1]) * axis[1];
        tip = [c[0] + s * axis[0], c[1] + s * axis[1]];
        d = axis;
    }
    let n = [-d[1], d[0]];
    let mut samples = Vec::new();
    let mut t = -OUTWARD_PX;
    while t <= INWARD_PX {
        let mut sum = 0.0;
        let mut rho = -band;
        while rho <= band {
            sum += at([
                tip[0] + t * d[0] + rho * n[0],
                tip[1] + t * d[1] + rho * n[1],
            ]);
            rho += 1.0;
        }
        samples.push((t, sum));
        t += 1.0;
    }
    let sigmas: Vec<f64> = (0..46).map(|k| 0.6 * 1.1f64.powi(k)).collect();
    let Some(end) = fit_end(&samples, [-25.0, 25.0], 0.25, &sigmas) else {
        return Ok(None);
    };
    Ok(Some(TipSighting {
        tip_px: [tip[0] + end.t0 * d[0], tip[1] + end.t0 * d[1]],
        axis: d,
        blur_px: end.sigma,
        coarse_px: coarse.tip,
    }))
}
