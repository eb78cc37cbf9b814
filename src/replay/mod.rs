//! Headless replay: run a vision pipeline over recorded images, one JSON line per image, so a
//! lab can check its own images and other tools can read the results; with hand labels, a
//! report of how the yolk detector did.

pub mod holder;
pub mod labels;
pub mod pose;
pub mod report;
pub mod tip;
pub mod yolk;

pub use yolk::{ReplayError, YolkRecord, replay_yolk};
