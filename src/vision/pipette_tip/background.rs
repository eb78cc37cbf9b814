//! The tip against a view of the same scene without the pipette (seed 000 III-D: the gel is moved
//! to the margin "to reduce visual interference with subsequent tip detection"). The classical
//! locator takes the glass for whatever is darker than its surroundings, so the cavity's wall
//! and the medium's rim compete with it; with the stage at rest and the pipette still outside
//! the view, one frame of the scene is kept, and the glass is then what darkened against it:
//! `(background − frame) / background`, in per cent, which is the glass's own opacity whatever
//! lies under it. Everything after that (regions, axis, the blurred-end fit) is
//! [`super::GlassTipLocator`]'s.

use super::glass::{gray_f32, locate_in};
use super::{GlassTipParams, TipLocator, TipSighting};
use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Scalar};
use opencv::prelude::*;

const OP: &str = "pipette tip against the background";

/// Background levels below this are not divided by (the dark stage around the holder): gray
/// levels.
const MIN_BACKGROUND: f64 = 24.0;

/// Smallest elongation of the darkened region taken for the pipette: against the background
/// only the glass darkens, and a tip just inside the view's edge the glass comes from shows a
/// short, wide piece of it (elongation 3–4 on the simulated stereoscope, where the glass
/// locator's 4 refused 25 of 200 frames).
const MIN_ELONGATION: f64 = 3.0;

/// The classical locator on the darkening against a background frame.
#[derive(Clone, Debug)]
pub struct BackgroundTipLocator {
    /// The glass locator's parameters (its median window is not used).
    pub params: GlassTipParams,
    background: Mat,
}

impl BackgroundTipLocator {
    /// A locator against `background` (8-bit BGR or gray, the pipette out of view), with the
    /// default parameters.
    pub fn new(background: &Mat) -> Result<Self, VisionError> {
        Ok(Self {
            params: GlassTipParams {
                min_elongation: MIN_ELONGATION,
                ..GlassTipParams::default()
            },
            background: gray_f32(background)?,
        })
    }
}

impl TipLocator for BackgroundTipLocator {
    fn name(&self) -> &str {
        "darkening against the background + blurred-end fit"
    }

    fn locate(&mut self, image: &Mat) -> Result<Option<TipSighting>, VisionError> {
        let gray = gray_f32(image)?;
        if gray.size().op(OP)? != self.background.size().op(OP)? {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: format!(
                    "frame {} × {} px, background {} × {} px",
                    gray.cols(),
                    gray.rows(),
                    self.background.cols(),
                    self.background.rows()
                ),
            });
        }
        let mut drop = Mat::default();
        core::subtract_def(&self.background, &gray, &mut drop).op(OP)?;
        let mut floor = Mat::default();
        core::max(&self.background, &Scalar::all(MIN_BACKGROUND), &mut floor).op(OP)?;
        let mut dark = Mat::default();
        core::divide2(&drop, &floor, &mut dark, 100.0, -1).op(OP)?;
        locate_in(&gray, &self.params, Some(&dark))
    }
}
