//! Image shift between two frames by phase correlation (seed 001 "Preparation for the
//! experimental study", issue 5 item 2), made robust to what does not move with the stage.
//!
//! Phase correlation whitens the cross-power spectrum, so every frequency votes equally and a
//! linear filter applied to both frames cancels out. Two things in a microscope frame do not move
//! with the dish: the illumination (vignetting, lamp tilt, diffuser mottle), which votes for
//! zero shift, and the sensor's fixed-pattern noise, which in the simulated camera is a cached
//! field read at a different offset in every frame and so votes for a random shift through the
//! many high-frequency bins. Shrinking the frame by [`DOWNSAMPLE`] with area averaging drops those
//! high-frequency bins altogether, leaving the bins where the dish's texture dominates;
//! subtracting a heavy blur flattens the illumination and a Hanning window stops the frame edges
//! from voting. The shrunk size is one at which OpenCV's phase correlation has no half-pixel bias
//! ([`unbiased_size`]: a 2448 px wide frame is shrunk to 600, not 612, px).

use super::error::{CalibrationError, vision};
use crate::vision::phase_correlation::unbiased_size;
use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Integer shrink factor before correlating: keeps the frequencies below a quarter of Nyquist.
const DOWNSAMPLE: i32 = 4;

/// Sigma in full-resolution px of the blur whose subtraction flattens the illumination.
const FLATTEN_SIGMA_PX: f64 = 40.0;

/// A shift measured between two frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Shift {
    /// How far the content of the second frame moved relative to the first, in full-resolution
    /// px (u right, v down).
    pub shift_px: [f64; 2],
    /// OpenCV's peak response: about 1 for a clean shift, well below 0.5 for noise.
    pub response: f64,
}

/// Prepares frames of one size and correlates them.
pub(super) struct ShiftMeter {
    window: Mat,
    full: Size,
    small: Size,
}

impl ShiftMeter {
    /// A meter for frames like `frame` (same size and type).
    pub fn new(frame: &Mat) -> Result<Self, CalibrationError> {
        let full = frame.size().map_err(vision("read the frame size"))?;
        let unbiased = |n: i32| unbiased_size(n).map_err(vision("choose the correlation size"));
        let small = Size::new(
            unbiased(full.width / DOWNSAMPLE)?,
            unbiased(full.height / DOWNSAMPLE)?,
        );
        if small.width < 16 || small.height < 16 {
            return Err(CalibrationError::FrameTooSmall {
                width: full.width,
                height: full.height,
            });
        }
        let mut window = Mat::default();
        imgproc::create_hanning_window(&mut window, small, core::CV_64F)
            .map_err(vision("create the Hanning window"))?;
        Ok(Self {
            window,
            full,
            small,
        })
    }

    /// The frame size in px this meter expects.
    pub fn frame_size(&self) -> [i32; 2] {
        [self.full.width, self.full.height]
    }

    /// A frame as flattened, shrunk `f64` gray, ready for [`Self::shift`].
    pub fn prepare(&self, frame: &Mat) -> Result<Mat, CalibrationError> {
        let size = frame.size().map_err(vision("read the frame size"))?;
        if size != self.full {
            return Err(CalibrationError::FrameSizeChanged {
                expected: [self.full.width, self.full.height],
                got: [size.width, size.height],
            });
        }
        let gray = if frame.channels() == 1 {
            frame.clone()
        } else {
            let mut gray = Mat::default();
            imgproc::cvt_color_def(frame, &mut gray, imgproc::COLOR_BGR2GRAY)
                .map_err(vision("convert the frame to gray"))?;
            gray
        };
        let mut gray_f = Mat::default();
        gray.convert_to_def(&mut gray_f, core::CV_64F)
            .map_err(vision("convert the frame to float"))?;
        let mut small = Mat::default();
        imgproc::resize(
            &gray_f,
            &mut small,
            self.small,
            0.0,
            0.0,
            imgproc::INTER_AREA,
        )
        .map_err(vision("shrink the frame"))?;
        let sigma = FLATTEN_SIGMA_PX / f64::from(DOWNSAMPLE);
        let mut illumination = Mat::default();
        imgproc::gaussian_blur(
            &small,
            &mut illumination,
            Size::new(0, 0),
            sigma,
            sigma,
            core::BORDER_REFLECT,
        )
        .map_err(vision("blur out the illumination"))?;
        let mut flat = Mat::default();
        core::subtract_def(&small, &illumination, &mut flat)
            .map_err(vision("flatten the illumination"))?;
        Ok(flat)
    }

    /// How far the content of `moved` shifted relative to `base` (both from [`Self::prepare`]).
    pub fn shift(&self, base: &Mat, moved: &Mat) -> Result<Shift, CalibrationError> {
        let mut response = 0.0;
        let p = imgproc::phase_correlate(base, moved, &self.window, Some(&mut response))
            .map_err(vision("phase correlation"))?;
        let scale = [
            f64::from(self.full.width) / f64::from(self.small.width),
            f64::from(self.full.height) / f64::from(self.small.height),
        ];
        Ok(Shift {
            shift_px: [p.x * scale[0], p.y * scale[1]],
            response,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Rect, Scalar};

    /// A textured 640 × 512 BGR frame: smoothed random blobs, cut from a larger field at
    /// (`dx`, `dy`), under a fixed vignetting gain.
    fn frame(dx: i32, dy: i32) -> Mat {
        frame_of(640, 512, dx, dy)
    }

    /// [`frame`] at `width` × `height`.
    fn frame_of(width: i32, height: i32, dx: i32, dy: i32) -> Mat {
        core::set_rng_seed(7).unwrap();
        let mut field = Mat::new_rows_cols_with_default(
            height + 188,
            width + 160,
            core::CV_32FC1,
            Scalar::all(0.0),
        )
        .unwrap();
        core::randn(&mut field, &Scalar::all(128.0), &Scalar::all(60.0)).unwrap();
        let mut smooth = Mat::default();
        imgproc::gaussian_blur_def(&field, &mut smooth, Size::new(0, 0), 3.0).unwrap();
        let cut = smooth
            .roi(Rect::new(60 + dx, 60 + dy, width, height))
            .unwrap();
        let mut gain =
            Mat::new_rows_cols_with_default(height, width, core::CV_32FC1, Scalar::all(0.0))
                .unwrap();
        let (cu, cv) = (width as f32 / 2.0, height as f32 / 2.0);
        for v in 0..height {
            for u in 0..width {
                let r2 = ((u as f32 - cu) / cu).powi(2) + ((v as f32 - cv) / cv).powi(2);
                *gain.at_2d_mut::<f32>(v, u).unwrap() = 1.0 - 0.3 * r2;
            }
        }
        let mut lit = Mat::default();
        core::multiply_def(&cut, &gain, &mut lit).unwrap();
        let mut gray8 = Mat::default();
        lit.convert_to_def(&mut gray8, core::CV_8U).unwrap();
        let mut bgr = Mat::default();
        imgproc::cvt_color_def(&gray8, &mut bgr, imgproc::COLOR_GRAY2BGR).unwrap();
        bgr
    }

    #[test]
    fn content_moving_left_and_down_is_a_negative_u_positive_v_shift() {
        let base = frame(0, 0);
        let moved = frame(40, -24);
        let meter = ShiftMeter::new(&base).unwrap();
        let s = meter
            .shift(
                &meter.prepare(&base).unwrap(),
                &meter.prepare(&moved).unwrap(),
            )
            .unwrap();
        assert!((s.shift_px[0] + 40.0).abs() < 0.5, "{s:?}");
        assert!((s.shift_px[1] - 24.0).abs() < 0.5, "{s:?}");
        assert!(s.response > 0.5, "{s:?}");
    }

    /// A 972 px wide frame shrinks to 243 px, which OpenCV's DFT takes as it is (3⁵, odd): the
    /// correlation would report 0.5 shrunk px (2 frame px) between identical frames.
    #[test]
    fn a_frame_whose_shrunk_width_is_odd_shows_no_shift_against_itself() {
        let base = frame_of(972, 512, 0, 0);
        let moved = frame_of(972, 512, 12, 0);
        let meter = ShiftMeter::new(&base).unwrap();
        let prepared = meter.prepare(&base).unwrap();
        let same = meter.shift(&prepared, &prepared).unwrap();
        assert!(same.shift_px[0].abs() < 0.05, "{same:?}");
        let s = meter
            .shift(&prepared, &meter.prepare(&moved).unwrap())
            .unwrap();
        assert!((s.shift_px[0] + 12.0).abs() < 0.5, "{s:?}");
    }

    #[test]
    fn a_frame_of_another_size_is_refused() {
        let meter = ShiftMeter::new(&frame(0, 0)).unwrap();
        let other =
            Mat::new_rows_cols_with_default(100, 100, core::CV_8UC3, Scalar::all(0.0)).unwrap();
        assert!(matches!(
            meter.prepare(&other),
            Err(CalibrationError::FrameSizeChanged { .. })
        ));
    }
}
