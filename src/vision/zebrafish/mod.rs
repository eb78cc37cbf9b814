//! Zebrafish embryo centre and larval yolk centre (seed 001 "Machine vision algorithm
//! development", eq. 1–11, Fig. 1–2): each step a pure function whose output image the UI's
//! step windows show; [`detect_yolk`] runs them in order.
//!
//! | step | seed | module |
//! |---|---|---|
//! | input to 8-bit BGR, mean gray | eq. 1, Fig. 1a-ii | [`gray`] |
//! | polarity, background flattening | robustness | [`background`] |
//! | histogram | eq. 2, Fig. 1a-iii | [`histogram`] |
//! | Kapur (or Otsu) threshold, binarise | eq. 2–9, Fig. 1a-iv | [`threshold`] |
//! | low-pass filter, excessive dilation | eq. 10–11, Fig. 1a-v/vi | [`morphology`] |
//! | wall rejection | robustness | [`walls`] |
//! | particle analysis | Fig. 1a-vii | [`regions`] |
//! | HoughCircles | Fig. 1a-vii | [`circles`] |
//! | circle search window at a reduced scale | speed | [`search`] |
//! | yolk map (inside the search windows) | robustness | [`yolk_map`] |
//! | blob candidates, yolk contrast | robustness | [`yolk`] |
//! | region of interest, target | Fig. 1a-viii | [`target`], [`outcome`] |
//! | yolk rim score and fit, nearest specimen, opaque / no-edge refusals | robustness | [`rim`], [`rim_choice`] |
//! | step images | Fig. 1a-iii, 1a-viii | [`render`] |
//! | time of each step | speed | [`step_clock`] |
//! | parameters, TOML file | Fig. 3a | [`params`], [`params_file`] |

pub mod background;
pub mod circles;
pub mod detect;
pub mod gray;
pub mod histogram;
pub mod morphology;
pub mod outcome;
pub mod params;
pub mod params_file;
pub mod regions;
pub mod render;
pub mod rim;
pub mod rim_choice;
pub mod search;
pub mod step_clock;
pub mod target;
pub mod threshold;
pub mod walls;
pub mod yolk;
pub mod yolk_map;

#[cfg(test)]
mod figures;
#[cfg(test)]
mod scenarios;

pub use detect::{StepImages, YolkDetection, detect_yolk, detect_yolk_fast};
pub use params::YolkParams;
pub use params_file::ParamsError;
pub use target::{NotFoundReason, Outcome};
