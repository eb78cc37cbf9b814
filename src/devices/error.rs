//! Device errors: each names the device and the operation (probe-rs style).

use std::time::Duration;

/// An error from a device, naming the device and the operation that failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceError {
    /// The target lies outside an axis's soft limits; nothing was moved.
    #[error(
        "{device}: {operation}: target {target_um:.1} µm on axis {axis} is outside the soft limits [{min_um:.1}, {max_um:.1}] µm; nothing moved"
    )]
    SoftLimit {
        device: String,
        operation: &'static str,
        axis: char,
        target_um: f64,
        min_um: f64,
        max_um: f64,
    },
    /// Stop was pressed during the operation; the device was halted.
    #[error("{device}: {operation} stopped by the operator")]
    Cancelled {
        device: String,
        operation: &'static str,
    },
    /// The device did not answer within the deadline.
    #[error("{device}: {operation}: no answer within {after:?}")]
    Timeout {
        device: String,
        operation: &'static str,
        after: Duration,
    },
    /// A setting or argument the device cannot accept.
    #[error("{device}: {operation}: {reason}")]
    InvalidArgument {
        device: String,
        operation: &'static str,
        reason: String,
    },
    /// A move begun by `start_move_to_um` is still running and the device cannot do
    /// `operation` meanwhile (the Sutter MPC-200 answers nothing but interrupt during a move,
    /// PROTOCOLS.md); nothing was sent.
    #[error("{device}: {operation}: busy: {reason}")]
    Busy {
        device: String,
        operation: &'static str,
        reason: String,
    },
    /// Any other failure, with the device's own words where it gave some.
    #[error("{device}: {operation} failed: {reason}")]
    Failed {
        device: String,
        operation: &'static str,
        reason: String,
    },
    /// The device answered with bytes that break its protocol (garbage, a truncated or
    /// malformed reply); `command` is the command whose reply it was.
    #[error("{device}: {command}: protocol error: {reason}")]
    Protocol {
        device: String,
        command: &'static str,
        reason: String,
    },
    /// The port went away (unplugged, closed by the other end) during `command`.
    #[error("{device}: {command}: port disconnected: {reason}")]
    Disconnected {
        device: String,
        command: &'static str,
        reason: String,
    },
    /// The controller reports that the addressed drive or axis is not connected (Sutter
    /// MPC-200 answers 'E' to change drive, PROTOCOLS.md).
    #[error("{device}: {command}: drive {drive} is not connected")]
    DriveNotConnected {
        device: String,
        command: &'static str,
        drive: u8,
    },
}

impl crate::tasks::StopAware for DeviceError {
    fn is_stop(&self) -> bool {
        matches!(self, DeviceError::Cancelled { .. })
    }
}

impl DeviceError {
    /// The error a device returns after Stop interrupted `operation`.
    pub fn cancelled(device: &str, operation: &'static str) -> Self {
        DeviceError::Cancelled {
            device: device.to_string(),
            operation,
        }
    }
}
