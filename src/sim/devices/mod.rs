//! The simulated rig (DESIGN.md "The simulated rig"): seed 001 Table 1's motion devices with the
//! real parts' kinematics, sharing one [`SimWorld`] whose clock may be virtual.
//!
//! | module | what |
//! |---|---|
//! | [`world`] | the shared state: clock, config, stage/manipulator motion, focus, injection log |
//! | [`stage`] | Thorlabs MLS203 on BBD103 |
//! | [`mover`] | the one simulated three-axis mover (needle manipulator, IMD stage) |
//! | [`manipulator`] | Sutter MPC-385 on MPC-200: the mover with its move model |
//! | [`injector`] | Drummond Nanoject III |
//! | [`pulse_log`] | its trigger pulses, counted in a file outside the process |
//! | [`rig`] | the configuration and the assembled rig |
//! | [`camera`] | the microscope camera over the simulated MAM scene |

pub mod camera;
pub mod injector;
pub mod manipulator;
pub mod mover;
pub mod pulse_log;
pub mod rig;
pub mod stage;
pub mod world;

pub use injector::SimInjector;
pub use manipulator::SimManipulator;
pub use rig::{SimRig, SimRigConfig};
pub use stage::SimXyStage;
pub use world::{InjectionRecord, SimWorld};
