//! Real device drivers (DESIGN.md "Devices"): one module per vendor, each a pure codec (no I/O)
//! plus a thin driver over a [`transport::Transport`]. Wire facts come from PROTOCOLS.md only.
//!
//! | module | device | role | protocol source |
//! |---|---|---|---|
//! | [`sutter_mpc200`] | Sutter MPC-200 + MPC-385 | `Manipulator` | Sutter MPC-200 USB commands v1.10; ACQ4 |
//! | [`thorlabs_apt`] | Thorlabs BBD103 + MLS203 | `XyStage` | Thorlabs APT protocol issue 20; pylablib |
//! | [`nanoject`] | Drummond Nanoject III | `Injector` | trigger input only (no public command set) |
//!
//! RWD MM-500 and R-480 have no public protocol (PROTOCOLS.md) and no driver: a lab adds one by
//! implementing [`crate::devices::Manipulator`] (MM-500) or [`crate::devices::Injector`].

pub mod nanoject;
pub mod sutter_mpc200;
pub mod thorlabs_apt;
pub mod transport;

/// Bytes as space-separated hex for trace logs and error messages ("4D 80 38").
pub fn hex(bytes: &[u8]) -> String {
    let parts: Vec<String> = bytes.iter().map(|b| format!("{b:02X}")).collect();
    parts.join(" ")
}

/// The error for a reply that did not (fully) arrive before the deadline: a timeout when
/// nothing came, a protocol error naming the truncated bytes otherwise.
pub fn missing_reply(
    device: &str,
    command: &'static str,
    got: &[u8],
    after: std::time::Duration,
) -> crate::devices::DeviceError {
    if got.is_empty() {
        crate::devices::DeviceError::Timeout {
            device: device.to_string(),
            operation: command,
            after,
        }
    } else {
        crate::devices::DeviceError::Protocol {
            device: device.to_string(),
            command,
            reason: format!("truncated reply {} before the deadline", hex(got)),
        }
    }
}
