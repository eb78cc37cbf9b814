//! Workflows over device roles: what each task does with the stage, the manipulator and the
//! injector, with the safety interlocks checked in one place.

pub mod batch;
pub mod calibration;
pub mod executor;
pub mod frames;
pub mod imd;
pub mod manual;
pub mod metrics;
pub mod points;
pub mod rig;
pub mod safety;
pub mod task;

pub use executor::{DEFAULT_OBJECTIVE, RunEnv, execute};
pub use points::InjectionPoints;
pub use rig::{RigDevices, RigEvent};
pub use task::{ManualTask, Task};
