//! Headless replay: run a vision pipeline over recorded images, one JSON line per image, so a
//! lab can check its own images and other tools can read the results.

pub mod pose;
pub mod yolk;

pub use yolk::{ReplayError, YolkRecord, replay_yolk};
