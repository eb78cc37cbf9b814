//! What the MPC-200 + MPC-385 move like (PROTOCOLS.md "Sutter MPC-200"): 16 microsteps per µm,
//! straight-line moves at (V+1)·81.25 µm/s on the longest axis, fast moves at about 4.65 mm/s
//! (ACQ4's measurement), 25 mm of travel per axis. The driver uses these for its deadlines and
//! the simulator imports them, so both move alike.

pub use super::codec::MICROSTEPS_PER_UM;

/// MPC-200 straight-line speed step: velocity `v` runs the longest axis at (v+1)·81.25 µm/s.
pub const STRAIGHT_LINE_STEP_UM_S: f64 = 81.25;

/// Highest MPC-200 straight-line velocity step.
pub const STRAIGHT_LINE_MAX_V: u8 = 15;

/// Fast-move speed of each axis in µm/s ("about 4.65 mm/s", ACQ4's measurement).
pub const FAST_UM_S: f64 = 4650.0;

/// Travel of each MPC-385 axis in µm (MPC-200: 0..400000 microsteps).
pub const TRAVEL_UM: f64 = 25_000.0;

/// `x_um` rounded to the MPC-200's microstep grid (1/16 µm).
pub fn quantize_um(x_um: f64) -> f64 {
    (x_um * MICROSTEPS_PER_UM).round() / MICROSTEPS_PER_UM
}

/// Speed of the longest axis in a straight-line move at velocity step `v`: (v+1)·81.25 µm/s
/// (MPC-200 command `53 V`).
pub fn straight_line_speed_um_s(v: u8) -> f64 {
    (f64::from(v) + 1.0) * STRAIGHT_LINE_STEP_UM_S
}
