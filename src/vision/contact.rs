//! Contact of the pipette with the gel by the frame difference method (seed 000 III-D, Fig. 5,
//! ref. [27]): in a 200 × 200 px region of interest at the target, the absolute difference
//! between consecutive frames; "slight contact with the gel produces pronounced surface
//! deformation and a large difference signal". Between two frames the lamp may flicker: its
//! gain is fitted (the difference regressed on the earlier frame) and removed first; the noise
//! σ is measured robustly on each difference; contact is a patch of pixels changed by more
//! than a few σ.

use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Parameters of [`FrameDifference`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactParams {
    /// Side of the square region of interest, px (seed 000 III-D: 200).
    pub roi_px: i32,
    /// Gaussian smoothing of each frame before differencing, σ in px.
    pub smooth_px: f64,
    /// A pixel changed when its difference exceeds this many robust noise σ…
    pub threshold_sigmas: f64,
    /// …and at least this many gray levels.
    pub threshold_floor: f64,
    /// Contact when at least this many pixels changed.
    pub min_changed_px: usize,
}

impl Default for ContactParams {
    /// 200 px, σ 2 px, 7 σ and 1.5 gray levels, 40 px.
    fn default() -> Self {
        Self {
            roi_px: 200,
            smooth_px: 2.0,
            threshold_sigmas: 7.0,
            threshold_floor: 1.5,
            min_changed_px: 40,
        }
    }
}

/// One frame difference.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Difference {
    /// Pixels of the region changed beyond the threshold.
    pub changed_px: usize,
    /// The threshold used, gray levels.
    pub threshold: f64,
    /// Largest change in the region, gray levels (after the lamp's gain is removed).
    pub peak: f64,
    /// The lamp's relative change between the two frames, fitted.
    pub gain_change: f64,
    /// True when the change is contact.
    pub contact: bool,
}

/// The frame difference method over a region of interest (seed 000 III-D).
pub struct FrameDifference {
    roi: Rect,
    params: ContactParams,
    previous: Option<Mat>,
}

const OP: &str = "frame difference";

impl FrameDifference {
    /// A detector over the `params.roi_px` square centred on `target_px` in frames of
    /// `frame_size` (the square shifted to lie inside the frame).
    pub fn new(
        target_px: [f64; 2],
        frame_size: (u32, u32),
        params: ContactParams,
    ) -> Result<Self, VisionError> {
        let (w, h) = (frame_size.0 as i32, frame_size.1 as i32);
        let side = params.roi_px;
        if side < 16 || side > w || side > h || !target_px.iter().all(|v| v.is_finite()) {
            return Err(VisionError::InvalidParams {
                op: OP,
                reason: format!(
                    "a {side} px region at {target_px:?} does not fit a {w} × {h} px frame"
                ),
            });
        }
        let x = (target_px[0].round() as i32 - side / 2).clamp(0, w - side);
        let y = (target_px[1].round() as i32 - side / 2).clamp(0, h - side);
        Ok(Self {
            roi: Rect::new(x, y, side, side),
            params,
            previous: None,
        })
    }

    /// The region of interest, px.
    pub fn roi(&self) -> Rect {
        self.roi
    }

    /// Take the next frame; the difference against the previous one (`None` for the first).
    pub fn push(&mut self, frame: &Mat) -> Result<Option<Difference>, VisionError> {
        let current = self.prepare(frame)?;
        let difference = match &self.previous {
            Some(previous) => Some(self.difference(previous, &current)?),
            None => None,
        };
        self.previous = Some(current);
        Ok(difference)
    }

    fn prepare(&self, frame: &Mat) -> Result<Mat, VisionError> {
        let (w, h) = (frame.cols(), frame.rows());
        if self.roi.x + self.roi.width > w || self.roi.y + self.roi.height > h {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: format!("{w} × {h} px frame does not hold the region {:?}", self.roi),
            });
        }
        let part = frame.roi(self.roi).op(OP)?;
        let mut gray = Mat::default();
        match part.channels() {
            1 => part.copy_to(&mut gray).op(OP)?,
            _ => imgproc::cvt_color_def(&part, &mut gray, imgproc::COLOR_BGR2GRAY).op(OP)?,
        }
        let mut f = Mat::default();
        gray.convert_to(&mut f, core::CV_32F, 1.0, 0.0).op(OP)?;
        let mut smooth = Mat::default();
        let s = self.params.smooth_px;
        imgproc::gaussian_blur(&f, &mut smooth, Size::new(0, 0), s, s, core::BORDER_REFLECT)
            .op(OP)?;
        Ok(smooth)
    }

    fn difference(&self, before: &Mat, after: &Mat) -> Result<Difference, VisionError> {
        let b = before.data_typed::<f32>().op(OP)?;
        let a = after.data_typed::<f32>().op(OP)?;
        let (mut sbb, mut sba) = (0.0f64, 0.0f64);
        for (&x, &y) in b.iter().zip(a) {
            sbb += f64::from(x) * f64::from(x);
            sba += f64::from(x) * f64::from(y - x);
        }
        let gain = if sbb > 0.0 { sba / sbb } else { 0.0 };
        let residual: Vec<f64> = b
            .iter()
            .zip(a)
            .map(|(&x, &y)| f64::from(y - x) - gain * f64::from(x))
            .collect();
        let mut sorted: Vec<f64> = residual.iter().step_by(7).copied().collect();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let mut dev: Vec<f64> = sorted.iter().map(|r| (r - median).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let sigma = dev[dev.len() / 2] * 1.4826;
        let p = &self.params;
        let threshold = (p.threshold_sigmas * sigma).max(p.threshold_floor);
        let (mut changed, mut peak) = (0usize, 0.0f64);
        for r in &residual {
            let d = (r - median).abs();
            peak = peak.max(d);
            changed += usize::from(d > threshold);
        }
        Ok(Difference {
            changed_px: changed,
            threshold,
            peak,
            gain_change: gain,
            contact: changed >= p.min_changed_px,
        })
    }
}
