//! The running rig behind the UI and the headless commands: the rig handle with its task board,
//! motion worker and telemetry poller, the camera grabber, the vision worker, the IMD rig, and
//! the headless batch and set-up.

pub mod grabber;
pub mod headless;
pub mod imd;
pub mod rig;
pub mod vision;

pub use grabber::{Grabber, LiveFrame};
pub use rig::{RigHandle, RigStartError, RigStartOptions, StoredSetup};
