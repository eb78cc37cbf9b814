//! Sans-IO codec of the Sutter MPC-200 host commands (PROTOCOLS.md "Sutter MPC-200": Sutter
//! "MPC-200 USB commands, v1.10"; ACQ4 acq4/drivers/SutterMPC200/mpc200.py). One type per wire
//! command, each with `to_bytes` and `parse_response`; the moves live in [`super::moves`], the
//! reply reader in [`super::reply`] (both re-exported here). No I/O, no clock.

pub use super::moves::{
    Calibrate, FastMove, Home, Interrupt, StraightLineMove, WorkPosition, position_bytes,
};
pub use super::reply::ReplyReader;
use std::time::Duration;

/// Every MPC-200 command is finished when the controller sends this byte (PROTOCOLS.md).
pub const COMPLETION: u8 = 0x0D;
/// The controller's answer to change drive when that drive is not connected ('E').
pub const NOT_CONNECTED: u8 = 0x45;
/// The stray byte that may start the first get-position reply after an interrupt ('I').
pub const STRAY_AFTER_INTERRUPT: u8 = 0x49;
/// Microsteps per µm: 16 (0.0625 µm per microstep, PROTOCOLS.md).
pub const MICROSTEPS_PER_UM: f64 = 16.0;
/// Highest position of an axis in microsteps: 400000 (25 mm, PROTOCOLS.md).
pub const MAX_MICROSTEPS: u32 = 400_000;
/// Pause between `53 V` and the 12 position bytes of a straight-line move: at least 30 ms.
pub const STRAIGHT_LINE_PAUSE: Duration = Duration::from_millis(30);

/// An axis position in MPC-200 microsteps (16 per µm).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Microsteps(pub u32);

impl Microsteps {
    /// `x_um` rounded to the nearest microstep, or None outside 0..=400000 microsteps or NaN.
    pub fn from_um(x_um: f64) -> Option<Self> {
        let s = (x_um * MICROSTEPS_PER_UM).round();
        (s.is_finite() && s >= 0.0 && s <= f64::from(MAX_MICROSTEPS)).then_some(Self(s as u32))
    }

    /// The position in µm.
    pub fn um(self) -> f64 {
        f64::from(self.0) / MICROSTEPS_PER_UM
    }
}

/// A reply that does not fit the command's documented answer.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ReplyError(pub String);

/// One piece of a command on the wire and the pause to keep after it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WireChunk {
    /// Bytes to send.
    pub bytes: Vec<u8>,
    /// Time to wait after sending them before the next chunk.
    pub pause_after: Duration,
}

/// One MPC-200 host command: its bytes and the documented reply (PROTOCOLS.md table).
pub trait Command {
    /// What the reply says.
    type Response;
    /// The command's name in logs and errors ("fast move").
    const NAME: &'static str;
    /// The command's bytes.
    fn to_bytes(&self) -> Vec<u8>;
    /// The bytes as sent in time; one chunk unless the command needs a pause inside.
    fn chunks(&self) -> Vec<WireChunk> {
        vec![WireChunk {
            bytes: self.to_bytes(),
            pause_after: Duration::ZERO,
        }]
    }
    /// Length of the reply including the final 0x0D.
    fn reply_len(&self) -> usize;
    /// True when a leading stray 'I' (after an interrupt) is to be skipped.
    fn skips_stray_i(&self) -> bool {
        false
    }
    /// Decode the reply of exactly [`Self::reply_len`] bytes.
    fn parse_response(&self, reply: &[u8]) -> Result<Self::Response, ReplyError>;
}

/// `reply` has `len` bytes and ends in 0x0D.
pub(super) fn check_frame(reply: &[u8], len: usize) -> Result<(), ReplyError> {
    if reply.len() != len {
        return Err(ReplyError(format!(
            "reply has {} bytes, expected {len}",
            reply.len()
        )));
    }
    match reply.last() {
        Some(&COMPLETION) => Ok(()),
        _ => Err(ReplyError(format!(
            "reply {} does not end in 0x0D",
            crate::devices::drivers::hex(reply)
        ))),
    }
}

/// A drive number 1..=4, else an error.
fn drive_byte(b: u8) -> Result<u8, ReplyError> {
    if (1..=4).contains(&b) {
        Ok(b)
    } else {
        Err(ReplyError(format!("drive number {b:#04x} is not 1..4")))
    }
}

/// Change drive `49 D` (D = 1..4). FW ≥ 1.06 answers `D 0D`, or `45 0D` when not connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChangeDrive {
    /// The drive to make active, 1..=4.
    pub drive: u8,
}

/// The answer to [`ChangeDrive`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveAnswer {
    /// The drive is now active.
    Active(u8),
    /// The controller answered 'E': that drive is not connected.
    NotConnected,
}

impl Command for ChangeDrive {
    type Response = DriveAnswer;
    const NAME: &'static str = "change drive";
    fn to_bytes(&self) -> Vec<u8> {
        vec![0x49, self.drive]
    }
    fn reply_len(&self) -> usize {
        2
    }
    fn parse_response(&self, reply: &[u8]) -> Result<DriveAnswer, ReplyError> {
        check_frame(reply, 2)?;
        match reply[0] {
            NOT_CONNECTED => Ok(DriveAnswer::NotConnected),
            d if d == self.drive => Ok(DriveAnswer::Active(d)),
            d => Err(ReplyError(format!(
                "asked for drive {}, controller answered {d:#04x}",
                self.drive
            ))),
        }
    }
}

/// Get position `43`: answers `D xxxx yyyy zzzz 0D` (14 bytes, u32 LE microsteps). A position
/// beyond the documented travel (0..=400000 microsteps) is refused as garbage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GetPosition;

/// The answer to [`GetPosition`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    /// The active drive.
    pub drive: u8,
    /// X, Y, Z in microsteps.
    pub microsteps: [Microsteps; 3],
}

impl Command for GetPosition {
    type Response = Position;
    const NAME: &'static str = "get position";
    fn to_bytes(&self) -> Vec<u8> {
        vec![0x43]
    }
    fn reply_len(&self) -> usize {
        14
    }
    fn skips_stray_i(&self) -> bool {
        true
    }
    fn parse_response(&self, reply: &[u8]) -> Result<Position, ReplyError> {
        check_frame(reply, 14)?;
        let axis = |i: usize| {
            let b = [
                reply[1 + 4 * i],
                reply[2 + 4 * i],
                reply[3 + 4 * i],
                reply[4 + 4 * i],
            ];
            let steps = u32::from_le_bytes(b);
            if steps > MAX_MICROSTEPS {
                return Err(ReplyError(format!(
                    "axis {} at {steps} microsteps is beyond the travel 0..={MAX_MICROSTEPS}",
                    ['X', 'Y', 'Z'][i]
                )));
            }
            Ok(Microsteps(steps))
        };
        Ok(Position {
            drive: drive_byte(reply[0])?,
            microsteps: [axis(0)?, axis(1)?, axis(2)?],
        })
    }
}

/// Drive status `55` (FW ≥ 3): answers `N n1 n2 n3 n4 0D`, or nothing when no device is
/// connected. PROTOCOLS.md gives only the reply's shape, not what N and n1..n4 mean, so the
/// bytes are returned as they came.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DriveStatus;

impl Command for DriveStatus {
    type Response = [u8; 5];
    const NAME: &'static str = "drive status";
    fn to_bytes(&self) -> Vec<u8> {
        vec![0x55]
    }
    fn reply_len(&self) -> usize {
        6
    }
    fn parse_response(&self, reply: &[u8]) -> Result<[u8; 5], ReplyError> {
        check_frame(reply, 6)?;
        Ok([reply[0], reply[1], reply[2], reply[3], reply[4]])
    }
}

/// Active drive and firmware `4B` (FW ≥ 3): `D minorBCD majorBCD 0D`; v3.15 → `01 15 03 0D`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Firmware;

/// The answer to [`Firmware`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FirmwareVersion {
    /// The active drive.
    pub drive: u8,
    /// Major version (3 for v3.15).
    pub major: u8,
    /// Minor version (15 for v3.15).
    pub minor: u8,
}

/// A packed BCD byte as a number, or an error for a nibble above 9.
fn from_bcd(b: u8) -> Result<u8, ReplyError> {
    let (hi, lo) = (b >> 4, b & 0x0F);
    if hi > 9 || lo > 9 {
        return Err(ReplyError(format!("{b:#04x} is not BCD")));
    }
    Ok(hi * 10 + lo)
}

impl Command for Firmware {
    type Response = FirmwareVersion;
    const NAME: &'static str = "firmware";
    fn to_bytes(&self) -> Vec<u8> {
        vec![0x4B]
    }
    fn reply_len(&self) -> usize {
        4
    }
    fn parse_response(&self, reply: &[u8]) -> Result<FirmwareVersion, ReplyError> {
        check_frame(reply, 4)?;
        Ok(FirmwareVersion {
            drive: drive_byte(reply[0])?,
            minor: from_bcd(reply[1])?,
            major: from_bcd(reply[2])?,
        })
    }
}
