//! Pure kinematics of the motion devices (sans-IO, STYLE.md "quinn-proto"): no clock reads, time
//! is an argument. The drivers use them for move deadlines and the simulator for its motion, so
//! both run the same profiles. A [`Profile`] is one axis's trapezoidal (or triangular) velocity
//! profile; a [`Segment`] is a multi-axis move.

mod profile;
mod segment;

pub use profile::Profile;
pub use segment::Segment;
