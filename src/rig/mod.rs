//! The one place that builds a rig, real or simulated, from a rig file (issue 4 item 9, issue 10
//! item 1; the format is [`file`]).
//!
//! | module | what |
//! |---|---|
//! | [`raw`] | the TOML shapes and their checks per role |
//! | [`checks`] | axis tables, required and positive fields, driver names |
//! | [`spans`] | byte spans → `file line N: field` errors |
//! | [`mapped`] | axis mapping, signs and rig soft limits over any driver |
//! | [`open`] | [`open_rig`]: one opened device per role, the simulator's parts for `"sim"` |

pub(crate) mod checks;
pub mod file;
pub mod mapped;
pub mod open;
pub(crate) mod raw;
pub(crate) mod spans;

pub use mapped::Mapped;
pub use open::{RigNames, RigOptions, RigRoles, all_simulated, open_rig};

#[cfg(test)]
mod tests;
