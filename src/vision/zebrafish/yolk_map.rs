//! The yolk map of the yolk test (robustness step after seed 001 Fig. 1a-vii): darkness and
//! colour, of the whole frame or of a window of it.

use opencv::core::{self, CV_8U, Mat, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use super::histogram::{histogram, histogram_median};
use crate::vision::error::{CvContext, VisionError};

const OP: &str = "yolk map";

/// The frame's colour and contrast images with the frame's chroma tint, from which
/// [`YolkMapSource::map_in`] computes the yolk map of any window.
pub struct YolkMapSource<'a> {
    bgr: &'a Mat,
    contrast: &'a Mat,
    chroma_weight: f64,
    /// Median chroma of the frame (white-balance tint), gray levels.
    tint: f64,
}

impl<'a> YolkMapSource<'a> {
    /// Prepares the yolk map of a frame: `bgr` the colour frame, `contrast` its specimen-bright
    /// contrast image, `chroma_weight` the weight `w` of colour. The tint is the median chroma
    /// of every `tint_sample_step`-th pixel of every `tint_sample_step`-th row (1 = all), an
    /// unbiased sample of the frame's chroma distribution.
    pub fn new(
        bgr: &'a Mat,
        contrast: &'a Mat,
        chroma_weight: f64,
        tint_sample_step: i32,
    ) -> Result<Self, VisionError> {
        let step = tint_sample_step.max(1);
        let sampled = if step > 1 {
            let size = Size::new((bgr.cols() / step).max(1), (bgr.rows() / step).max(1));
            let mut sampled = Mat::default();
            imgproc::resize(bgr, &mut sampled, size, 0.0, 0.0, imgproc::INTER_NEAREST).op(OP)?;
            chroma(&sampled)?
        } else {
            chroma(bgr)?
        };
        Ok(Self {
            bgr,
            contrast,
            chroma_weight,
            tint: histogram_median(&histogram(&sampled)?),
        })
    }

    /// Yolk map inside `window` (frame px): `(1 − w)·contrast + w·chroma`, chroma = `max − min`
    /// of B, G, R minus the frame's tint. The yolk is yellow-brown and more opaque than the
    /// transparent body (seed 001 Fig. 1a-i), so it is both dark and coloured; black eyes are
    /// dark only.
    pub fn map_in(&self, window: Rect) -> Result<Mat, VisionError> {
        let untinted_chroma = {
            let raw = chroma(&self.bgr.roi(window).op(OP)?.try_clone().op(OP)?)?;
            let mut out = Mat::default();
            let tint = Scalar::all(self.tint);
            core::subtract(&raw, &tint, &mut out, &core::no_array(), -1).op(OP)?;
            out
        };
        let w = self.chroma_weight;
        let mut map = Mat::default();
        let contrast = self.contrast.roi(window).op(OP)?;
        core::add_weighted(
            &contrast,
            1.0 - w,
            &untinted_chroma,
            w,
            0.0,
            &mut map,
            CV_8U,
        )
        .op(OP)?;
        Ok(map)
    }

    /// The yolk map of the whole frame (for the step image).
    pub fn whole_map(&self) -> Result<Mat, VisionError> {
        self.map_in(Rect::new(0, 0, self.bgr.cols(), self.bgr.rows()))
    }
}

/// Chroma `max − min` of B, G, R.
fn chroma(bgr: &Mat) -> Result<Mat, VisionError> {
    let mut channels: Vector<Mat> = Vector::new();
    core::split(bgr, &mut channels).op(OP)?;
    let (b, g, r) = (
        channels.get(0).op(OP)?,
        channels.get(1).op(OP)?,
        channels.get(2).op(OP)?,
    );
    let (mut hi, mut lo, mut t) = (Mat::default(), Mat::default(), Mat::default());
    core::max(&b, &g, &mut t).op(OP)?;
    core::max(&t, &r, &mut hi).op(OP)?;
    core::min(&b, &g, &mut t).op(OP)?;
    core::min(&t, &r, &mut lo).op(OP)?;
    let mut out = Mat::default();
    core::subtract(&hi, &lo, &mut out, &core::no_array(), -1).op(OP)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC1, CV_8UC3, Vec3b};

    #[test]
    fn window_maps_equal_the_whole_map_and_the_tint_is_removed() {
        let mut bgr = Mat::new_rows_cols_with_default(64, 80, CV_8UC3, Scalar::all(0.0)).unwrap();
        core::set_rng_seed(7).unwrap();
        core::randu(&mut bgr, &Scalar::all(100.0), &Scalar::all(110.0)).unwrap();
        for y in 20..30 {
            for x in 30..45 {
                *bgr.at_2d_mut::<Vec3b>(y, x).unwrap() = Vec3b::from([40, 120, 160]);
            }
        }
        let contrast = Mat::new_rows_cols_with_default(64, 80, CV_8UC1, Scalar::all(10.0)).unwrap();
        let all = YolkMapSource::new(&bgr, &contrast, 0.5, 1).unwrap();
        let sampled = YolkMapSource::new(&bgr, &contrast, 0.5, 4).unwrap();
        assert!(
            (all.tint - sampled.tint).abs() < 1.5,
            "{} vs {}",
            all.tint,
            sampled.tint
        );
        let whole = all.whole_map().unwrap();
        let window = Rect::new(25, 15, 30, 20);
        let part = all.map_in(window).unwrap();
        let mut diff = Mat::default();
        core::absdiff(&part, &whole.roi(window).unwrap(), &mut diff).unwrap();
        assert_eq!(core::count_non_zero(&diff).unwrap(), 0);
        let yolk = f64::from(*whole.at_2d::<u8>(25, 35).unwrap());
        let expected = 0.5 * 10.0 + 0.5 * (120.0 - all.tint);
        assert!(
            (yolk - expected).abs() <= 1.0,
            "yolk {yolk}, expected {expected}"
        );
        assert!(
            *whole.at_2d::<u8>(5, 5).unwrap() <= 6,
            "background near 0.5·10"
        );
    }
}
