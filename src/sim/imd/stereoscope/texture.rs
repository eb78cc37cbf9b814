//! The per-thread images of the simulated stereoscope that do not change from frame to frame
//! (seed 000 II-C, III-C): the holder-fixed print textures of the resin, the perforated markers,
//! the gel and the stage, each a periodic tile, and the sensor noise field with the window a
//! seed picks.

use super::defocus::FIXED;
use super::draw::{SHIFT, bgr_scalar, fixed};
use super::{SampleHolder, StereoscopeModel};
use crate::sim::render::optics::splitmix64;
use opencv::core::{self, Mat, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use std::cell::RefCell;

/// Side of the periodic texture tiles, px.
pub(super) const TILE: i32 = 512;
/// How far the noise window can shift: 257² distinct noise patterns.
const NOISE_MARGIN: i32 = 256;

const STAGE_BGR: [f64; 3] = [52.0, 54.0, 56.0];
const RESIN_BGR: [f64; 3] = [214.0, 222.0, 226.0];
const MARKER_BGR: [f64; 3] = [128.0, 132.0, 136.0];
const PERFORATION_BGR: [f64; 3] = [70.0, 72.0, 75.0];
const GEL_BGR: [f64; 3] = [150.0, 118.0, 214.0];

/// The per-thread images that do not change from frame to frame: holder-fixed textures, each a
/// periodic tile repeated to one tile more than the frame each way, and the noise field.
pub(super) struct Cache {
    pub(super) model: StereoscopeModel,
    pub(super) holder: SampleHolder,
    pub(super) stage: Mat,
    pub(super) resin: Mat,
    pub(super) marker: Mat,
    pub(super) gel: Mat,
    noise: Mat,
}

thread_local! {
    static CACHE: RefCell<Option<Cache>> = const { RefCell::new(None) };
}

pub(super) fn with_cache<R>(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    f: impl FnOnce(&Cache) -> opencv::Result<R>,
) -> opencv::Result<R> {
    let cache = match CACHE.take() {
        Some(c) if c.model == *model && c.holder == *holder => c,
        _ => Cache::new(model, holder)?,
    };
    let result = f(&cache);
    CACHE.set(Some(cache));
    result
}

impl Cache {
    fn new(model: &StereoscopeModel, holder: &SampleHolder) -> opencv::Result<Self> {
        let size = Size::new(model.width as i32, model.height as i32);
        let px = |um: f64| um / model.um_per_px;
        // Print texture of the resin: fine grain, a coarser mottle, and layer lines ~50 µm apart
        // (a whole number of periods per tile, so the tile repeats seamlessly).
        let fine = grain(11, px(4.0).max(0.6))?;
        let mottle = grain(12, px(20.0))?;
        let periods = (f64::from(TILE) / px(50.0)).round().max(1.0);
        let lines = layer_lines(periods, &grain(13, px(60.0))?)?;
        let resin_tex = weighted(&[(&fine, 4.0), (&mottle, 3.0), (&lines, 2.5)])?;
        let gel_tex = weighted(&[
            (&grain(14, px(10.0))?, 5.0),
            (&grain(15, px(60.0))?, 4.0),
            (&grain(18, px(4.0).max(0.6))?, 3.0),
        ])?;
        let stage_tex = weighted(&[(&grain(16, px(8.0))?, 3.0), (&mottle, 2.0)])?;
        let mut marker = coloured(&resin_tex, MARKER_BGR, 0.8)?;
        perforate(&mut marker, px(60.0), 12)?;
        Ok(Self {
            model: model.clone(),
            holder: holder.clone(),
            stage: repeated(&coloured(&stage_tex, STAGE_BGR, 1.0)?, size)?,
            resin: repeated(&coloured(&resin_tex, RESIN_BGR, 1.0)?, size)?,
            marker: repeated(&marker, size)?,
            gel: repeated(&coloured(&gel_tex, GEL_BGR, 1.0)?, size)?,
            noise: noise_field(size, model.noise_sigma)?,
        })
    }

    /// The fixed-point frame `img` plus the window of the noise field picked by `seed`,
    /// rounded and saturated to 8 bits.
    pub(super) fn with_noise(&self, img: &Mat, seed: u64) -> opencv::Result<Mat> {
        let h = splitmix64(seed);
        let span = (NOISE_MARGIN + 1) as u64;
        let (ox, oy) = ((h % span) as i32, ((h >> 32) % span) as i32);
        let window = self.noise.roi(Rect::new(ox, oy, img.cols(), img.rows()))?;
        let mut noisy = Mat::default();
        core::add(img, &window, &mut noisy, &core::no_array(), -1)?;
        let mut out = Mat::default();
        noisy.convert_to(&mut out, core::CV_8UC3, 1.0 / FIXED, 0.0)?;
        Ok(out)
    }
}

/// Unit-variance Gaussian noise smoothed by `sigma_px`, periodic over the tile.
fn grain(seed: i32, sigma_px: f64) -> opencv::Result<Mat> {
    core::set_rng_seed(seed)?;
    let zero = Scalar::all(0.0);
    let mut raw = Mat::new_rows_cols_with_default(TILE, TILE, core::CV_32FC1, zero)?;
    core::randn(&mut raw, &zero, &Scalar::all(1.0))?;
    let pad = ((4.0 * sigma_px).ceil() as i32 + 1).min(TILE);
    let mut wrapped = Mat::default();
    core::copy_make_border(
        &raw,
        &mut wrapped,
        pad,
        pad,
        pad,
        pad,
        core::BORDER_WRAP,
        zero,
    )?;
    let mut smooth = Mat::default();
    imgproc::gaussian_blur(
        &wrapped,
        &mut smooth,
        Size::new(0, 0),
        sigma_px,
        sigma_px,
        core::BORDER_REFLECT,
    )?;
    let tile = smooth.roi(Rect::new(pad, pad, TILE, TILE))?.try_clone()?;
    let (mut mean, mut sd) = (Mat::default(), Mat::default());
    core::mean_std_dev(&tile, &mut mean, &mut sd, &core::no_array())?;
    let (m, s) = (*mean.at::<f64>(0)?, *sd.at::<f64>(0)?);
    let mut unit = Mat::default();
    tile.convert_to(&mut unit, core::CV_32F, 1.0 / s.max(1e-9), -m / s.max(1e-9))?;
    Ok(unit)
}

/// Stripes along image x, `periods` per tile, their phase wandering with `wobble`.
fn layer_lines(periods: f64, wobble: &Mat) -> opencv::Result<Mat> {
    let mut data = Vec::with_capacity((TILE * TILE) as usize);
    let k = std::f64::consts::TAU * periods / f64::from(TILE);
    for y in 0..TILE {
        for x in 0..TILE {
            let w = f64::from(*wobble.at_2d::<f32>(y, x)?);
            data.push(((k * f64::from(y) + 0.8 * w).sin() * std::f64::consts::SQRT_2) as f32);
        }
    }
    Mat::new_rows_cols_with_data(TILE, TILE, &data)?.try_clone()
}

/// The weighted sum of single-channel f32 tiles.
fn weighted(parts: &[(&Mat, f64)]) -> opencv::Result<Mat> {
    let zero = Scalar::all(0.0);
    let mut sum = Mat::new_rows_cols_with_default(TILE, TILE, core::CV_32FC1, zero)?;
    for (tile, w) in parts {
        let mut next = Mat::default();
        core::scale_add(*tile, *w, &sum, &mut next)?;
        sum = next;
    }
    Ok(sum)
}

/// An 8-bit BGR tile: `bgr` plus `gain` times the texture (gray, so the colour stays).
fn coloured(tex: &Mat, bgr: [f64; 3], gain: f64) -> opencv::Result<Mat> {
    let mut tex3 = Mat::default();
    imgproc::cvt_color(tex, &mut tex3, imgproc::COLOR_GRAY2BGR, 0)?;
    let mut lit = Mat::default();
    let base = Scalar::new(bgr[0], bgr[1], bgr[2], 0.0);
    core::scale_add(
        &tex3,
        gain,
        &Mat::new_size_with_default(tex3.size()?, core::CV_32FC3, base)?,
        &mut lit,
    )?;
    let mut out = Mat::default();
    lit.convert_to(&mut out, core::CV_8UC3, 1.0, 0.0)?;
    Ok(out)
}

/// Punch `per_side`² holes of `radius_px` on a square grid into a marker tile (seed 000 III-C:
/// the marker regions are "thinned and perforated").
fn perforate(tile: &mut Mat, radius_px: f64, per_side: i32) -> opencv::Result<()> {
    let pitch = f64::from(TILE) / f64::from(per_side);
    let colour = bgr_scalar(PERFORATION_BGR);
    for j in 0..per_side {
        for i in 0..per_side {
            let c = fixed([(f64::from(i) + 0.5) * pitch, (f64::from(j) + 0.5) * pitch]);
            let r = (radius_px * 16.0).round() as i32;
            imgproc::circle(tile, c, r, colour, -1, imgproc::LINE_AA, SHIFT)?;
        }
    }
    Ok(())
}

/// `tile` repeated to one tile more than `size` each way, so any window of `size` can start at
/// any offset within a tile.
fn repeated(tile: &Mat, size: Size) -> opencv::Result<Mat> {
    let nx = (size.width + TILE - 1) / TILE + 1;
    let ny = (size.height + TILE - 1) / TILE + 1;
    core::repeat(tile, ny, nx)
}

fn noise_field(size: Size, sigma: f64) -> opencv::Result<Mat> {
    core::set_rng_seed(17)?;
    let zero = Scalar::all(0.0);
    let (w, h) = (size.width + NOISE_MARGIN, size.height + NOISE_MARGIN);
    let mut noise = Mat::new_rows_cols_with_default(h, w, core::CV_16SC3, zero)?;
    core::randn(&mut noise, &zero, &Scalar::all(sigma * FIXED))?;
    Ok(noise)
}
