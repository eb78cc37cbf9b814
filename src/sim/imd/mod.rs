//! The simulated IMD rig of seed 000 (Fig. 1–2): an optical table with ArUco markers seen by
//! three context cameras, a stage carrying the sample holder, and the stereoscope camera.

pub mod context_cameras;
pub mod context_view;
pub mod experiment;
pub mod pipette;
pub mod rig;
pub mod scene;
pub mod stage;
pub mod stereoscope;
pub mod world;

pub use context_view::{ContextRenderer, project_table_points, render_context_view};
pub use scene::{CameraJitter, ContextCameraTruth, ImdScene, StagePlacement};
pub use stage::SimImdStage;
pub use world::{ImdStageConfig, ImdWorld};
