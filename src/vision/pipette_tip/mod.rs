//! The glass pipette's tip in the stereoscope image (seed 000 III-D): "we localize the pipette
//! tip in the image", in coarse alignment and, defocused at first, in fine alignment. The seed
//! segments the pipette with a learned detector and takes "the mean of ten samples near the
//! mask's bottom-left extremity", kept for about a second "to stabilize and reject outliers".
//!
//! Here a [`TipLocator`] finds the tip in one frame; the default is the classical
//! [`GlassTipLocator`] (`glass`: the glass as a thin dark structure, its axis, and its end
//! fitted to a blurred tapered bar, so the estimate holds from focused to well defocused
//! views); [`TipStabiliser`] (`stabilise`) keeps the sightings of about a second and rejects
//! outliers. [`BackgroundTipLocator`] (`background`) runs the same steps on the darkening
//! against a frame of the scene without the pipette, which the workflow takes before the
//! pipette enters the view. A learned detector would be another [`TipLocator`].

mod background;
mod glass;
mod profile;
mod stabilise;

#[cfg(test)]
mod tests;

pub use background::BackgroundTipLocator;
pub use glass::{GlassTipLocator, GlassTipParams};
pub use stabilise::{StableTip, TipStabiliser};

use crate::vision::VisionError;
use opencv::core::Mat;

/// A pipette tip seen in one frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TipSighting {
    /// The tip, px (sub-pixel).
    pub tip_px: [f64; 2],
    /// Unit vector in the image along the pipette's axis, from the tip towards the glass.
    pub axis: [f64; 2],
    /// The blur of the tip's end the fit found, px (σ of a Gaussian): small in focus.
    pub blur_px: f64,
    /// The coarse estimate: the mean of the ten mask pixels nearest the extremity (seed 000
    /// III-D), px.
    pub coarse_px: [f64; 2],
}

/// Finds a pipette's tip in a frame (seed 000 III-D's detector role).
pub trait TipLocator {
    /// The locator's name, for reports.
    fn name(&self) -> &str;
    /// The tip in `image` (8-bit BGR or gray), or `None` when no pipette is seen.
    fn locate(&mut self, image: &Mat) -> Result<Option<TipSighting>, VisionError>;
}
