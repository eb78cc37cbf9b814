//! The running rig behind the UI: the task board with its motion worker, the camera grabber,
//! and the telemetry the data display reads. The UI holds a [`RigHandle`] and never a device.

pub mod auto_run;
pub mod grabber;
pub mod imd;
pub mod sim_rig;
pub mod vision;

pub use grabber::{Grabber, LiveFrame};
pub use sim_rig::{SimRigHandle, SimRigOptions};
