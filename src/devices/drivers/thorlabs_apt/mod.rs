//! Thorlabs APT protocol: BBD103 brushless controller with an MLS203 XY stage (PROTOCOLS.md
//! "Thorlabs APT protocol").
//!
//! | module | what |
//! |---|---|
//! | [`frame`] | headers, short/long frames, the chunk-tolerant frame parser |
//! | [`messages`] | the typed messages of PROTOCOLS.md's table, status bits |
//! | [`wire`] | message → frame byte layouts |
//! | [`decode`] | frame → message |
//! | [`units`] | counts ↔ mm, velocity and acceleration scaling of the BBD10x |
//! | [`commands`] | one type per host command, with its reply |
//! | [`config`] | link constants and [`Bbd103Config`] |
//! | [`driver`] | open, setup sequence, `send_commands` (framing, deadlines, keep-alive) |
//! | [`motion`] | a motion in flight: start, poll, wait, stop (MOVE_STOP) |
//! | [`stage`] | the [`crate::devices::XyStage`] and the stage operations |

pub mod commands;
pub mod config;
pub mod decode;
pub mod driver;
pub mod frame;
pub mod messages;
pub mod motion;
pub mod stage;
pub mod units;
pub mod wire;

pub use driver::{Bbd103, Bbd103Config};

#[cfg(test)]
mod motion_tests;
#[cfg(test)]
mod scripted_tests;
#[cfg(test)]
mod tests;
