//! Sutter MPC-200 controller with MPC-385 manipulators (PROTOCOLS.md "Sutter MPC-200").
//!
//! | module | what |
//! |---|---|
//! | [`codec`] | host commands (`to_bytes`, `parse_response`): queries, shared types |
//! | [`moves`] | the move commands (fast, straight line, interrupt, home, …) |
//! | [`reply`] | the reply reader (byte count, stray 'I') |
//! | [`host_decoder`] | the controller's side: host bytes → commands (for the simulator) |
//! | [`kinematics`] | microsteps, straight-line and fast speeds, travel |
//! | [`driver`] | the link: connect, `send_command` (framing, deadlines, Stop) |
//! | [`pending`] | a move in flight: its pending 0x0D, deadline, wait, poll, interrupt |
//! | [`manipulator`] | the [`crate::devices::Manipulator`] |

pub mod codec;
pub mod driver;
pub mod host_decoder;
pub mod kinematics;
pub mod manipulator;
pub mod moves;
pub mod pending;
pub mod reply;

pub use driver::{Mpc200, Mpc200Config};

#[cfg(test)]
mod pending_tests;
#[cfg(test)]
mod tests;
