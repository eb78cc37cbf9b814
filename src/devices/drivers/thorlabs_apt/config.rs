//! BBD103 link constants and settings (PROTOCOLS.md "Thorlabs APT protocol": 115200 8N1,
//! RTS/CTS; the keep-alive; the MLS203 travel).

use super::frame::BAYS;
use crate::devices::AxisLimits;
use std::time::Duration;

/// APT link: 115200 baud, 8N1, RTS/CTS (PROTOCOLS.md).
pub const BAUD: u32 = 115_200;
/// Keep-alive period while status updates run: PROTOCOLS.md asks for at least one
/// MOT_ACK_DCSTATUSUPDATE a second; this driver sends one every 0.5 s.
pub const KEEPALIVE_PERIOD: Duration = Duration::from_millis(500);

/// MLS203 travel in µm, X and Y (Thorlabs MLS203 data sheet: 110 × 75 mm).
pub const MLS203_TRAVEL_UM: [f64; 2] = [110_000.0, 75_000.0];
/// MLS203 maximum velocity in mm/s (data sheet: 250 mm/s).
pub const MLS203_VMAX_MM_S: f64 = 250.0;
/// MLS203 maximum acceleration in mm/s² (data sheet: 2000 mm/s²).
pub const MLS203_ACCEL_MM_S2: f64 = 2000.0;

/// Settings of a BBD103 with an MLS203.
#[derive(Clone, Debug, PartialEq)]
pub struct Bbd103Config {
    /// Bay addresses of the X and Y axes (default 0x21, 0x22).
    pub bays: [u8; 2],
    /// Soft limits in µm (MLS203 travel 110 × 75 mm).
    pub limits_um: [AxisLimits; 2],
    /// Deadline for a reply to a command that does not move.
    pub reply_timeout: Duration,
    /// Deadline for homing (PROTOCOLS.md gives no homing duration; a rig file may change it).
    pub home_timeout: Duration,
}

impl Default for Bbd103Config {
    fn default() -> Self {
        Self {
            bays: [BAYS[0], BAYS[1]],
            limits_um: MLS203_TRAVEL_UM.map(|max| AxisLimits::new(0.0, max)),
            reply_timeout: Duration::from_millis(500),
            home_timeout: Duration::from_secs(60),
        }
    }
}
