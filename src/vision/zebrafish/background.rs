//! Polarity and background flattening: the robustness steps in front of seed 001 eq. 2–9.
//!
//! The seed thresholds the gray image directly (Fig. 1a-ii → 1a-iv). Under transmitted light the
//! specimen is darker than the background, under dark-field or fluorescence it is brighter, and
//! uneven illumination shifts the background across the frame. These steps turn any frame into a
//! specimen-bright *contrast image* whose background sits near 0, which eq. 2–9 then threshold.

use opencv::core::{self, Mat, Point, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

use super::histogram::{histogram, histogram_median, histogram_quantile};
use crate::vision::error::{CvContext, VisionError};

/// Which way the specimen differs from its background (seed 001 Fig. 1a-iv: foreground = 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    /// Decide per frame with [`decide_polarity`].
    Auto,
    /// Bright-field / transmitted light: the specimen is darker than the background, so the
    /// image is inverted before thresholding.
    DarkSpecimen,
    /// Dark-field, fluorescence or a dark background: the specimen is brighter.
    BrightSpecimen,
}

/// How the background is taken from the shrunk frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackgroundRule {
    /// Median over the window: polarity-agnostic, needs the specimen to cover less than half
    /// of every window.
    Median,
    /// Grey closing (max then min over a disc of the window): the bright envelope under which
    /// dark specimens lie, however much of the window they fill (embryos and chorions side by
    /// side in a dish).
    BrightEnvelope,
    /// Grey opening: the dark envelope above which bright specimens lie (dark-field).
    DarkEnvelope,
}

/// The frame shrunk once so the background window is [`BACKGROUND_WINDOW_PX`] px, from which
/// every [`BackgroundRule`]'s estimate is made (speed step, issue 13: one area shrink per
/// frame, not one per rule).
pub struct BackgroundSource {
    small: Mat,
    size: Size,
    window_px: f64,
    sigma_px: f64,
}

/// Background window at the shrunk scale, px: the median or envelope over it is a few
/// thousand pixels of a smooth field, which a Gaussian then blurs further.
const BACKGROUND_WINDOW_PX: f64 = 21.0;

impl BackgroundSource {
    /// Prepares the background estimates of `gray` over a window of `window_px`, blurred by a
    /// Gaussian of `sigma_px` (both frame px).
    pub fn new(gray: &Mat, window_px: f64, sigma_px: f64) -> Result<Self, VisionError> {
        const OP: &str = "background estimate (shrink)";
        let size = gray.size().op(OP)?;
        let shrink = (window_px / BACKGROUND_WINDOW_PX).max(1.0);
        let small_size = Size::new(
            ((f64::from(size.width) / shrink).round() as i32).max(1),
            ((f64::from(size.height) / shrink).round() as i32).max(1),
        );
        let mut small = Mat::default();
        imgproc::resize(gray, &mut small, small_size, 0.0, 0.0, imgproc::INTER_AREA).op(OP)?;
        Ok(Self {
            small,
            size,
            window_px: window_px / shrink,
            sigma_px: sigma_px / shrink,
        })
    }

    /// Smooth background estimate: the `rule` over the window (removes anything smaller than
    /// it), then the Gaussian, enlarged to the frame.
    pub fn estimate(&self, rule: BackgroundRule) -> Result<Mat, VisionError> {
        const OP: &str = "background estimate";
        let small = &self.small;
        let largest_odd = |n: f64, limit: i32| {
            let k = (n.round() as i32).min(limit).max(1);
            if k % 2 == 0 { k - 1 } else { k }
        };
        let ksize = largest_odd(self.window_px, small.cols().min(small.rows())).max(1);
        let mut filtered = Mat::default();
        match rule {
            BackgroundRule::Median => imgproc::median_blur(small, &mut filtered, ksize).op(OP)?,
            BackgroundRule::BrightEnvelope | BackgroundRule::DarkEnvelope => {
                let size = Size::new(ksize, ksize);
                let disc = imgproc::get_structuring_element(
                    imgproc::MORPH_ELLIPSE,
                    size,
                    Point::new(-1, -1),
                )
                .op(OP)?;
                let op = if rule == BackgroundRule::BrightEnvelope {
                    imgproc::MORPH_CLOSE
                } else {
                    imgproc::MORPH_OPEN
                };
                imgproc::morphology_ex(
                    small,
                    &mut filtered,
                    op,
                    &disc,
                    Point::new(-1, -1),
                    1,
                    core::BORDER_REPLICATE,
                    imgproc::morphology_default_border_value().op(OP)?,
                )
                .op(OP)?;
            }
        }
        let smooth = if self.sigma_px > 0.3 {
            let mut blurred = Mat::default();
            let sigma = self.sigma_px;
            imgproc::gaussian_blur(
                &filtered,
                &mut blurred,
                Size::new(0, 0),
                sigma,
                sigma,
                core::BORDER_REPLICATE,
            )
            .op("background estimate (blur)")?;
            blurred
        } else {
            filtered
        };
        let mut background = Mat::default();
        imgproc::resize(
            &smooth,
            &mut background,
            self.size,
            0.0,
            0.0,
            imgproc::INTER_LINEAR,
        )
        .op(OP)?;
        Ok(background)
    }
}

/// Robust noise level (gray levels, 1 σ) from the histogram of `|image − background|`: its
/// lower quartile / 0.3186 (the quartile of a half-normal), which the specimen hardly moves
/// while it covers < ~60 % of the frame (neighbouring embryos and chorions can fill most of a
/// 601 × 601 crop, where the median would already measure the specimen).
pub fn noise_sigma(abs_hist: &[u32; 256]) -> f64 {
    (histogram_quantile(abs_hist, 0.25) / 0.3186).max(1.0)
}

/// Auto polarity rule: with `t` = `sigmas` × the noise σ, sum the residuals darker than the
/// background by more than `t` and those brighter by more than `t`; the larger mass is the
/// specimen. Ties (including a blank frame) choose [`Polarity::DarkSpecimen`], the bright-field
/// case of seed 001 Fig. 1a-i. Residuals are against [`BackgroundSource::estimate`], not the border,
/// so vignetting and groove shadows at the frame edge do not decide it. Counted from the
/// histograms of the two one-sided residuals (`|residual|` is their sum), exactly as summing
/// the pixels.
pub fn decide_polarity(gray: &Mat, background: &Mat, sigmas: f64) -> Result<Polarity, VisionError> {
    const OP: &str = "auto polarity";
    let residual_histogram = |a: &Mat, b: &Mat| -> Result<[u32; 256], VisionError> {
        let mut diff = Mat::default();
        core::subtract(a, b, &mut diff, &core::no_array(), -1).op(OP)?;
        histogram(&diff)
    };
    let dark = residual_histogram(background, gray)?;
    let bright = residual_histogram(gray, background)?;
    let mut abs = [0u32; 256];
    for (level, a) in abs.iter_mut().enumerate() {
        *a = dark[level] + bright[level];
    }
    abs[0] -= (gray.rows() * gray.cols()) as u32;
    let t = sigmas * noise_sigma(&abs);
    let mass = |hist: &[u32; 256]| -> f64 {
        (0u8..=255)
            .zip(hist.iter())
            .filter(|&(level, _)| f64::from(level) > t)
            .map(|(level, &count)| f64::from(level) * f64::from(count))
            .sum()
    };
    Ok(if mass(&bright) > mass(&dark) {
        Polarity::BrightSpecimen
    } else {
        Polarity::DarkSpecimen
    })
}

/// The specimen-bright contrast image that is thresholded, its histogram and noise σ.
pub struct Contrast {
    /// Specimen bright, background dark; 8-bit 1-channel.
    pub image: Mat,
    /// Histogram `h(i)` of `image` (seed 001 eq. 2).
    pub histogram: [u32; 256],
    /// Noise σ of the flattened background in gray levels; 0.0 without flattening.
    pub noise_sigma: f64,
}

/// Specimen-bright contrast image. Without `background` this is the seed's gray image
/// (Fig. 1a-ii), inverted when `specimen_is_dark`. With it, the frame is flattened:
/// dark specimens as transmittance loss `ref·(1 − gray/bg)` (illumination multiplies), bright
/// ones as excess `gray − bg` (light adds), `ref` being the median background level. The noise
/// σ comes from the histogram of `|residual|`, the sum of the two one-sided residuals'.
pub fn contrast_image(
    gray: &Mat,
    background: Option<&Mat>,
    specimen_is_dark: bool,
) -> Result<Contrast, VisionError> {
    const OP: &str = "contrast image (flattening)";
    let mut image = Mat::default();
    let Some(bg) = background else {
        if specimen_is_dark {
            core::bitwise_not(gray, &mut image, &core::no_array()).op(OP)?;
        } else {
            image = gray.try_clone().op(OP)?;
        }
        return Ok(Contrast {
            histogram: histogram(&image)?,
            image,
            noise_sigma: 0.0,
        });
    };
    let mut other_side = Mat::default();
    let no_mask = core::no_array();
    if specimen_is_dark {
        let reference = Scalar::all(median_level(bg)?.max(1.0));
        let mut flat = Mat::default();
        core::divide2(gray, bg, &mut flat, reference[0], -1).op(OP)?;
        core::subtract(&flat, &reference, &mut other_side, &no_mask, -1).op(OP)?;
        core::subtract(&reference, &flat, &mut image, &no_mask, -1).op(OP)?;
    } else {
        core::subtract(bg, gray, &mut other_side, &no_mask, -1).op(OP)?;
        core::subtract(gray, bg, &mut image, &no_mask, -1).op(OP)?;
    }
    let hist = histogram(&image)?;
    let mut abs = histogram(&other_side)?;
    for (a, h) in abs.iter_mut().zip(hist.iter()) {
        *a += h;
    }
    abs[0] -= (image.rows() * image.cols()) as u32;
    Ok(Contrast {
        image,
        histogram: hist,
        noise_sigma: noise_sigma(&abs),
    })
}

/// Median gray level of an 8-bit image, interpolated.
fn median_level(image: &Mat) -> Result<f64, VisionError> {
    Ok(histogram_median(&histogram(image)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC1, Point};

    /// A 400×300 frame lit from the left (gray 120 → 230) with a disk `disk_offset` levels off.
    fn lit_frame(disk_offset: f64) -> Mat {
        let mut row = Mat::new_rows_cols_with_default(1, 400, CV_8UC1, Scalar::all(0.0)).unwrap();
        for x in 0..400 {
            *row.at_2d_mut::<u8>(0, x).unwrap() = (120.0 + 110.0 * f64::from(x) / 399.0) as u8;
        }
        let frame = core::repeat(&row, 300, 1).unwrap();
        let mut disk =
            Mat::new_rows_cols_with_default(300, 400, CV_8UC1, Scalar::all(0.0)).unwrap();
        imgproc::circle(
            &mut disk,
            Point::new(200, 150),
            40,
            Scalar::all(255.0),
            -1,
            imgproc::LINE_8,
            0,
        )
        .unwrap();
        let mut out = frame.clone();
        if disk_offset < 0.0 {
            core::subtract(&frame, &Scalar::all(-disk_offset), &mut out, &disk, -1).unwrap();
        } else {
            core::add(&frame, &Scalar::all(disk_offset), &mut out, &disk, -1).unwrap();
        }
        out
    }

    #[test]
    fn auto_polarity_follows_the_specimen_not_the_lighting() {
        for (offset, expected) in [
            (-60.0, Polarity::DarkSpecimen),
            (20.0, Polarity::BrightSpecimen),
        ] {
            let frame = lit_frame(offset);
            let bg = BackgroundSource::new(&frame, 300.0, 20.0)
                .unwrap()
                .estimate(BackgroundRule::Median)
                .unwrap();
            assert_eq!(
                decide_polarity(&frame, &bg, 3.0).unwrap(),
                expected,
                "offset {offset}"
            );
        }
        let blank = Mat::new_rows_cols_with_default(50, 50, CV_8UC1, Scalar::all(90.0)).unwrap();
        assert_eq!(
            decide_polarity(&blank, &blank, 3.0).unwrap(),
            Polarity::DarkSpecimen
        );
    }

    #[test]
    fn flattening_removes_the_illumination_gradient() {
        let frame = lit_frame(-60.0);
        let bg = BackgroundSource::new(&frame, 300.0, 20.0)
            .unwrap()
            .estimate(BackgroundRule::Median)
            .unwrap();
        let flat = contrast_image(&frame, Some(&bg), true).unwrap();
        let at = |x, y| f64::from(*flat.image.at_2d::<u8>(y, x).unwrap());
        for (x, y) in [(10, 10), (390, 290), (100, 150), (300, 150)] {
            assert!(at(x, y) < 8.0, "background at ({x},{y}) = {}", at(x, y));
        }
        assert!(at(200, 150) > 40.0, "disk = {}", at(200, 150));
        let raw = contrast_image(&frame, None, true).unwrap();
        assert_eq!(
            *raw.image.at_2d::<u8>(0, 0).unwrap(),
            255 - *frame.at_2d::<u8>(0, 0).unwrap()
        );
    }
}
