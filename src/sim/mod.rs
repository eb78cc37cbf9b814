//! The simulated microscope scene (DESIGN.md "The simulated rig"): the MAM dish of seed 001
//! Fig. 4–5 with specimens (Fig. 1a, 1c; embryos at their stage or dead, as the real images of
//! [`stage`] show them) and impurities in dish µm, and the renderer that turns a
//! view of it into the frames a stereo-microscope camera would grab (Fig. 7); [`imd`] is seed
//! 000's optical table with ArUco markers, context cameras and the sample holder.

pub mod camera_model;
pub mod dataset;
pub mod devices;
/// A second, independent generator of the holder's grid-search scans (seed 000 III-C) for the
/// centering tests, kept apart from the stereoscope renderer for the same reason as `synth` below.
pub mod holder_synth;
pub mod imd;
pub mod impurity;
pub mod plugin;
pub mod pty;
pub mod referee;
pub mod render;
pub mod scene;
pub mod specimen;
pub mod stage;
/// A second, independent frame generator for the recognition tests (OpenCV primitives, its own
/// look, light and a true scale off the nominal by up to ±15 %). It stays apart from the
/// MAM renderer on purpose: the detector must hold on frames the rig's own simulator did not
/// draw, so its tests are not the simulator agreeing with itself.
#[cfg(test)]
pub(crate) mod synth;

pub use camera_model::{CameraModel, Illumination, PixelMap, View};
pub use impurity::Impurity;
pub use render::{DeadSpecimen, GroundTruth, VisibleSpecimen, render};
pub use scene::{GrooveSite, Scene, SceneOptions};
pub use specimen::{Body, Chorion, Embryo, Larva, Specimen};
pub use stage::{EmbryoMix, Look, Stage};
