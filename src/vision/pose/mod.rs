//! Stage pose from context cameras (seed 000 III-A): ArUco detection, per-camera PnP (the
//! baseline), bundle adjustment (eq. 2–3) and the constant-velocity Kalman filter (eq. 1).

pub mod aruco;
pub mod bundle;
pub mod edge_refine;
pub mod geometry;
pub mod kalman;
pub mod pipeline;
pub mod pnp;
pub mod rig;

pub use aruco::{MarkerDetector, MarkerObservation};
pub use rig::{CameraIntrinsics, PoseRig, StageMarker, StaticMarker};

#[cfg(test)]
mod tests;
