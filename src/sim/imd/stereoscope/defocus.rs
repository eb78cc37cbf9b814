//! The defocus blur of the simulated stereoscope (seed 000 III-B: "defocus attenuates high
//! spatial frequencies"): a Gaussian, on a pyramid for large sigmas, in fixed point so that the
//! frame is rounded to 8 bits once, after the noise.

use opencv::core::{self, Mat, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Fixed-point scale of the blurred frame, so that rounding to 8 bits happens once, after the
/// noise (rounding the blurred frame itself would add a staircase whose Laplacian does not fall
/// with the blur).
pub(super) const FIXED: f64 = 16.0;

/// `img` (8-bit) in fixed point, blurred by a Gaussian of `sigma` px. Large blurs run on a
/// Gaussian pyramid: `L` levels of `pyrDown` (each adds a variance of 1 px² at its input scale),
/// a Gaussian of sigma ≥ 1 at the small scale, `L` levels of `pyrUp` (1 px² each at its output
/// scale), so the total variance is `σ²` exactly and the result grows smoothly with `σ`.
pub(super) fn defocused(img: &Mat, sigma: f64) -> opencv::Result<Mat> {
    let mut fixed_img = Mat::default();
    img.convert_to(&mut fixed_img, core::CV_16SC3, FIXED, 0.0)?;
    let border = core::BORDER_REFLECT;
    let size = img.size()?;
    let levels = (1..=5)
        .rev()
        .find(|&l| {
            let k = f64::from(1 << l);
            let small_enough = size.width.min(size.height) >> l >= 8;
            small_enough && sigma * sigma >= (5.0 * k * k - 2.0) / 3.0
        })
        .unwrap_or(0);
    let mut out = Mat::default();
    if levels == 0 {
        // A kernel out to 3σ (OpenCV picks 4σ for 16-bit images, a third slower).
        let k = 2 * (3.0 * sigma).ceil() as i32 + 1;
        imgproc::gaussian_blur(&fixed_img, &mut out, Size::new(k, k), sigma, sigma, border)?;
        return Ok(out);
    }
    let k = 1 << levels;
    let (pw, ph) = (
        (size.width + k - 1) / k * k - size.width,
        (size.height + k - 1) / k * k - size.height,
    );
    let mut cur = Mat::default();
    core::copy_make_border(&fixed_img, &mut cur, 0, ph, 0, pw, border, Scalar::all(0.0))?;
    for _ in 0..levels {
        let mut next = Mat::default();
        imgproc::pyr_down(&cur, &mut next, Size::new(0, 0), core::BORDER_DEFAULT)?;
        cur = next;
    }
    let kf = f64::from(k);
    let s = ((sigma * sigma - 2.0 * (kf * kf - 1.0) / 3.0) / (kf * kf)).sqrt();
    let mut soft = Mat::default();
    imgproc::gaussian_blur(&cur, &mut soft, Size::new(0, 0), s, s, border)?;
    cur = soft;
    for _ in 0..levels {
        let mut next = Mat::default();
        imgproc::pyr_up(&cur, &mut next, Size::new(0, 0), core::BORDER_DEFAULT)?;
        cur = next;
    }
    cur.roi(Rect::new(0, 0, size.width, size.height))?
        .copy_to(&mut out)?;
    Ok(out)
}
