//! The simulated IMD rig of seed 000 (Fig. 1–2): an optical table with ArUco markers seen by
//! three context cameras, a stage carrying the sample holder, and the stereoscope camera.

pub mod scene;

pub use scene::{CameraJitter, ContextCameraTruth, ImdScene, StagePlacement};
