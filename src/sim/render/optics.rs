//! Microscope optics and sensor: uneven illumination with vignetting (precomputed once per
//! camera), Gaussian defocus blur, sensor noise, and the grain tiles that texture yolk and cells
//! (the image formation behind seed 001 Fig. 1a-i and Fig. 7).

use crate::sim::CameraModel;
use opencv::core::{self, Mat, Rect, Scalar, Size, Vec3f};
use opencv::imgproc;
use opencv::prelude::*;
use std::cell::RefCell;

/// Per-camera images that do not change from frame to frame.
pub(super) struct OpticsCache {
    camera: CameraModel,
    /// Illumination gain, CV_8UC3, 255 = full light.
    gain: Mat,
    /// Unit-variance grain of yolk platelets (fine), CV_32FC1.
    pub fine_grain: Mat,
    /// Unit-variance grain of cells and tissue (coarse), CV_32FC1.
    pub coarse_grain: Mat,
    /// Sensor noise at the camera's sigma, CV_16SC3, `NOISE_MARGIN` px larger than the frame
    /// each way; a frame adds the window at an offset picked by its noise seed.
    noise: Mat,
}

/// Fixed seeds of OpenCV's RNG for the cached images, so every run renders the same textures.
const SEED_FINE_GRAIN: i32 = 1001;
const SEED_COARSE_GRAIN: i32 = 1002;
const SEED_MOTTLE: i32 = 1003;
const SEED_NOISE: i32 = 1004;

/// How far the noise window can shift: 257² distinct noise patterns.
const NOISE_MARGIN: i32 = 256;

thread_local! {
    /// One cache per thread (OpenCV images are built once per camera grabber thread).
    static CACHE: RefCell<Option<OpticsCache>> = const { RefCell::new(None) };
}

/// Run `f` with this thread's cache for `camera`, building it on first use or when the camera
/// model changed (about 60 ms once).
pub(super) fn with_cache<R>(
    camera: &CameraModel,
    f: impl FnOnce(&OpticsCache) -> opencv::Result<R>,
) -> opencv::Result<R> {
    let cache = match CACHE.take() {
        Some(cache) if cache.camera == *camera => cache,
        _ => OpticsCache::new(camera)?,
    };
    let result = f(&cache);
    CACHE.set(Some(cache));
    result
}

impl OpticsCache {
    fn new(camera: &CameraModel) -> opencv::Result<Self> {
        Ok(Self {
            camera: camera.clone(),
            gain: illumination_gain(camera)?,
            fine_grain: grain_tile(SEED_FINE_GRAIN, 1.2)?,
            coarse_grain: grain_tile(SEED_COARSE_GRAIN, 4.0)?,
            noise: noise_field(camera)?,
        })
    }

    /// The frame with zero-mean Gaussian sensor noise, the same for the same `seed` so a frame
    /// is reproducible: a window of the cached field at an offset derived from `seed`.
    pub fn with_noise(&self, img: Mat, seed: u64) -> opencv::Result<Mat> {
        if self.camera.noise_sigma <= 0.0 {
            return Ok(img);
        }
        let h = splitmix64(seed);
        let span = (NOISE_MARGIN + 1) as u64;
        let (ox, oy) = ((h % span) as i32, ((h >> 32) % span) as i32);
        let window = self.noise.roi(Rect::new(ox, oy, img.cols(), img.rows()))?;
        let mut noisy = Mat::default();
        core::add(&img, &window, &mut noisy, &core::no_array(), core::CV_8U)?;
        Ok(noisy)
    }

    /// The frame multiplied by the illumination gain.
    pub fn illuminated(&self, img: &Mat) -> opencv::Result<Mat> {
        let mut lit = Mat::default();
        core::multiply(img, &self.gain, &mut lit, 1.0 / 255.0, -1)?;
        Ok(lit)
    }
}

/// A smooth gain field: a radial vignetting falloff and a slight tilt of the lamp, warmer at one
/// side, computed on a coarse grid and interpolated to the sensor size, times a faint mottle of
/// the diffuser and the agarose's uneven thickness.
fn illumination_gain(camera: &CameraModel) -> opencv::Result<Mat> {
    let (gw, gh) = (33, 27);
    let mut grid = Vec::with_capacity(gw * gh);
    for j in 0..gh {
        for i in 0..gw {
            let x = i as f64 / (gw - 1) as f64 * 2.0 - 1.0;
            let y = j as f64 / (gh - 1) as f64 * 2.0 - 1.0;
            let r2 = (x * x + y * y * 0.64) / 1.64;
            let g = (1.0 - camera.vignetting * r2) * (1.0 - 0.05 * (x + 0.6 * y));
            let warm = 1.0 + 0.015 * x;
            grid.push(Vec3f::from([
                (255.0 * g / warm) as f32,
                (255.0 * g) as f32,
                (255.0 * g * warm).min(255.0) as f32,
            ]));
        }
    }
    let small = Mat::new_rows_cols_with_data(gh as i32, gw as i32, &grid)?;
    let mut big = Mat::default();
    let size = Size::new(camera.width as i32, camera.height as i32);
    imgproc::resize(&small, &mut big, size, 0.0, 0.0, imgproc::INTER_CUBIC)?;
    core::set_rng_seed(SEED_MOTTLE)?;
    let mut blotches = Mat::new_rows_cols_with_default(
        size.height / 48,
        size.width / 48,
        core::CV_32FC1,
        Scalar::all(0.0),
    )?;
    core::randn(&mut blotches, &Scalar::all(0.0), &Scalar::all(1.0))?;
    let mut mottle = Mat::default();
    imgproc::resize(&blotches, &mut mottle, size, 0.0, 0.0, imgproc::INTER_CUBIC)?;
    let mottle = blurred(&mottle, 16.0)?;
    let mut mottle3 = Mat::default();
    imgproc::cvt_color(&mottle, &mut mottle3, imgproc::COLOR_GRAY2BGR, 0)?;
    let mut factor = Mat::default();
    mottle3.convert_to(&mut factor, core::CV_32FC3, 0.008, 1.0)?;
    let mut gain = Mat::default();
    core::multiply(&big, &factor, &mut gain, 1.0, core::CV_8UC3)?;
    Ok(gain)
}

/// A 512 × 512 tile of Gaussian noise smoothed to `grain_px` and rescaled to unit variance.
fn grain_tile(seed: i32, grain_px: f64) -> opencv::Result<Mat> {
    core::set_rng_seed(seed)?;
    let mut raw = Mat::new_rows_cols_with_default(512, 512, core::CV_32FC1, Scalar::all(0.0))?;
    core::randn(&mut raw, &Scalar::all(0.0), &Scalar::all(1.0))?;
    let smooth = blurred(&raw, grain_px)?;
    let (mut mean, mut sd) = (Mat::default(), Mat::default());
    core::mean_std_dev(&smooth, &mut mean, &mut sd, &core::no_array())?;
    let s = *sd.at::<f64>(0)?;
    let mut tile = Mat::default();
    smooth.convert_to(&mut tile, core::CV_32F, 1.0 / s.max(1e-6), 0.0)?;
    Ok(tile)
}

/// `src` blurred by a Gaussian of `sigma` px. Large blurs run on a copy shrunk by an integer
/// factor `k` (padded to a multiple of `k` so every window keeps the same pixel grid), which
/// looks the same at a fraction of the cost.
pub(super) fn blurred(
    src: &(impl core::ToInputArray + MatTraitConst),
    sigma: f64,
) -> opencv::Result<Mat> {
    let mut dst = Mat::default();
    let border = core::BORDER_REFLECT;
    if sigma <= 6.0 {
        imgproc::gaussian_blur(src, &mut dst, Size::new(0, 0), sigma, sigma, border)?;
        return Ok(dst);
    }
    let k = (sigma / 3.0).floor().clamp(2.0, 8.0) as i32;
    let size = src.size()?;
    let small_size = Size::new((size.width + k - 1) / k, (size.height + k - 1) / k);
    let (pad_x, pad_y) = (
        small_size.width * k - size.width,
        small_size.height * k - size.height,
    );
    let mut padded = Mat::default();
    let zero = Scalar::all(0.0);
    core::copy_make_border(src, &mut padded, 0, pad_y, 0, pad_x, border, zero)?;
    let mut small = Mat::default();
    imgproc::resize(
        &padded,
        &mut small,
        small_size,
        0.0,
        0.0,
        imgproc::INTER_AREA,
    )?;
    let s = ((sigma / f64::from(k)).powi(2) - 0.25).max(0.25).sqrt();
    let mut soft = Mat::default();
    imgproc::gaussian_blur(&small, &mut soft, Size::new(0, 0), s, s, border)?;
    let mut big = Mat::default();
    let big_size = Size::new(small_size.width * k, small_size.height * k);
    imgproc::resize(&soft, &mut big, big_size, 0.0, 0.0, imgproc::INTER_LINEAR)?;
    big.roi(Rect::new(0, 0, size.width, size.height))?
        .copy_to(&mut dst)?;
    Ok(dst)
}

/// Gaussian noise of the camera's sigma, `NOISE_MARGIN` px larger than the frame each way.
fn noise_field(camera: &CameraModel) -> opencv::Result<Mat> {
    core::set_rng_seed(SEED_NOISE)?;
    let (w, h) = (camera.width as i32, camera.height as i32);
    let m = NOISE_MARGIN;
    let zero = Scalar::all(0.0);
    let mut noise = Mat::new_rows_cols_with_default(h + m, w + m, core::CV_16SC3, zero)?;
    core::randn(&mut noise, &zero, &Scalar::all(camera.noise_sigma))?;
    Ok(noise)
}

/// SplitMix64: spreads consecutive seeds over the whole u64 range.
pub(crate) fn splitmix64(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
