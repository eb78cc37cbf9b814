//! The MPC-200 link under the [`crate::devices::Manipulator`] of [`super::manipulator`]:
//! [`Mpc200::send_command`] owns framing, reply checks, deadlines and hex trace logs
//! (PROTOCOLS.md "Sutter MPC-200"; ACQ4's mpc200.py waits for the 0x0D of every command the
//! same way). A move in flight and its pending 0x0D are kept by [`super::pending`].

use super::codec::{
    ChangeDrive, Command, DriveAnswer, DriveStatus, Firmware, FirmwareVersion, GetPosition, Home,
    Interrupt, Microsteps, ReplyReader,
};
use super::pending::PendingMove;
use crate::devices::drivers::hex;
use crate::devices::drivers::transport::{SerialTransport, Transport};
use crate::devices::{AxisLimits, DeviceError};
use crate::tasks::Cancel;
use std::time::{Duration, Instant};

/// MPC-200 link: 128000 baud, 8N1, no flow control (PROTOCOLS.md).
pub const BAUD: u32 = 128_000;

/// Longest single read while waiting for a reply: how often Stop is checked.
const READ_SLICE: Duration = Duration::from_millis(5);

/// Settings of one MPC-200 drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Mpc200Config {
    /// The drive (1..=4) that carries the needle.
    pub drive: u8,
    /// Soft limits in µm (the controller's range is 0..25000 µm per axis).
    pub limits_um: [AxisLimits; 3],
    /// Deadline for a reply to a command that does not move.
    pub reply_timeout: Duration,
    /// Expected fast-move speed in µm/s, for the move deadline (ACQ4 measured about 4650).
    pub fast_um_s: f64,
}

impl Default for Mpc200Config {
    fn default() -> Self {
        Self {
            drive: 1,
            limits_um: [AxisLimits::new(0.0, super::kinematics::TRAVEL_UM); 3],
            reply_timeout: Duration::from_millis(500),
            fast_um_s: super::kinematics::FAST_UM_S,
        }
    }
}

/// An MPC-200 drive as a [`crate::devices::Manipulator`].
pub struct Mpc200<T: Transport = SerialTransport> {
    pub(super) name: String,
    link: T,
    pub(super) config: Mpc200Config,
    /// The move begun by `start_move_to_um` whose 0x0D has not been read yet.
    pub(super) pending: Option<PendingMove>,
}

impl Mpc200<SerialTransport> {
    /// Open `path` at 128000 8N1 and connect to the configured drive.
    pub fn open(path: &str, config: Mpc200Config) -> Result<Self, DeviceError> {
        let name = format!("MPC-200 {path}");
        let port = serialport::new(path, BAUD)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .open()
            .map_err(|e| DeviceError::Disconnected {
                device: name.clone(),
                command: "open",
                reason: e.to_string(),
            })?;
        Self::connect(SerialTransport::new(port), name, config)
    }
}

impl<T: Transport> Mpc200<T> {
    /// Make the configured drive active; an 'E' answer is [`DeviceError::DriveNotConnected`].
    pub fn connect(link: T, name: String, config: Mpc200Config) -> Result<Self, DeviceError> {
        let mut d = Self {
            name,
            link,
            config,
            pending: None,
        };
        let drive = d.config.drive;
        let timeout = d.config.reply_timeout;
        match d.send_command(&ChangeDrive { drive }, timeout, None)? {
            DriveAnswer::Active(_) => Ok(d),
            DriveAnswer::NotConnected => Err(DeviceError::DriveNotConnected {
                device: d.name,
                command: ChangeDrive::NAME,
                drive,
            }),
        }
    }

    /// Send `command` and wait for its full reply until `timeout`. With `cancel`, a Stop while
    /// waiting interrupts the controller (`03`) and returns [`DeviceError::Cancelled`]. While a
    /// move begun by `start_move_to_um` still runs, nothing is sent and the answer is
    /// [`DeviceError::Busy`]: the MPC-200 ignores every command but interrupt during a move.
    pub fn send_command<C: Command>(
        &mut self,
        command: &C,
        timeout: Duration,
        cancel: Option<&Cancel>,
    ) -> Result<C::Response, DeviceError> {
        self.ensure_idle(C::NAME)?;
        self.exchange(command, timeout, cancel)
    }

    /// [`Mpc200::send_command`] without the in-flight check (interrupt is allowed during a move).
    pub(super) fn exchange<C: Command>(
        &mut self,
        command: &C,
        timeout: Duration,
        cancel: Option<&Cancel>,
    ) -> Result<C::Response, DeviceError> {
        self.write_command(command)?;
        let mut reader = ReplyReader::for_command(command);
        let deadline = Instant::now() + timeout;
        self.read_reply(&mut reader, C::NAME, deadline, timeout, cancel)?;
        self.parse_reply(command, &reader)
    }

    /// Drop stale input, then send `command`'s chunks with their pauses.
    pub(super) fn write_command<C: Command>(&mut self, command: &C) -> Result<(), DeviceError> {
        self.link
            .purge_input()
            .map_err(|e| self.disconnected(C::NAME, e))?;
        for chunk in command.chunks() {
            tracing::trace!(device = %self.name, command = C::NAME, tx = %hex(&chunk.bytes));
            self.link
                .write_all(&chunk.bytes)
                .map_err(|e| self.disconnected(C::NAME, e))?;
            self.link.pause(chunk.pause_after);
        }
        Ok(())
    }

    /// Feed `reader` until its reply is complete. Past `deadline`: a timeout (or a truncated
    /// reply) naming `command`; on `cancel`: interrupt, then [`DeviceError::Cancelled`].
    pub(super) fn read_reply(
        &mut self,
        reader: &mut ReplyReader,
        command: &'static str,
        deadline: Instant,
        timeout: Duration,
        cancel: Option<&Cancel>,
    ) -> Result<(), DeviceError> {
        while !reader.is_complete() {
            if cancel.is_some_and(Cancel::is_cancelled) {
                return Err(self.interrupt_after_stop(command));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(super::super::missing_reply(
                    &self.name,
                    command,
                    reader.reply(),
                    timeout,
                ));
            }
            self.read_into(reader, command, (deadline - now).min(READ_SLICE))?;
        }
        Ok(())
    }

    /// Feed `reader` with what has already arrived, without waiting; true once complete.
    pub(super) fn poll_reply(
        &mut self,
        reader: &mut ReplyReader,
        command: &'static str,
    ) -> Result<bool, DeviceError> {
        while !reader.is_complete() {
            if self.read_into(reader, command, Duration::ZERO)? == 0 {
                break;
            }
        }
        Ok(reader.is_complete())
    }

    /// One read of at most `wait` into `reader`; the number of bytes read.
    fn read_into(
        &mut self,
        reader: &mut ReplyReader,
        command: &'static str,
        wait: Duration,
    ) -> Result<usize, DeviceError> {
        let mut buf = [0u8; 64];
        let n = self
            .link
            .read_some(&mut buf, wait)
            .map_err(|e| self.disconnected(command, e))?;
        if n > 0 {
            tracing::trace!(device = %self.name, command, rx = %hex(&buf[..n]));
            reader.feed(&buf[..n]);
        }
        Ok(n)
    }

    /// `command`'s complete reply decoded, or a protocol error naming it.
    pub(super) fn parse_reply<C: Command>(
        &self,
        command: &C,
        reader: &ReplyReader,
    ) -> Result<C::Response, DeviceError> {
        command
            .parse_response(reader.reply())
            .map_err(|e| DeviceError::Protocol {
                device: self.name.clone(),
                command: C::NAME,
                reason: e.0,
            })
    }

    fn disconnected(&self, command: &'static str, e: std::io::Error) -> DeviceError {
        DeviceError::Disconnected {
            device: self.name.clone(),
            command,
            reason: e.to_string(),
        }
    }

    /// Stop was pressed while waiting for `command`: send interrupt, wait for its 0x0D.
    fn interrupt_after_stop(&mut self, command: &'static str) -> DeviceError {
        let timeout = self.config.reply_timeout;
        match self.exchange(&Interrupt, timeout, None) {
            Ok(()) => DeviceError::cancelled(&self.name, command),
            Err(e) => e,
        }
    }

    /// Position in microsteps of the active drive.
    pub fn position_microsteps(&mut self) -> Result<[Microsteps; 3], DeviceError> {
        let timeout = self.config.reply_timeout;
        Ok(self.send_command(&GetPosition, timeout, None)?.microsteps)
    }

    /// Active drive and firmware version (FW ≥ 3).
    pub fn firmware(&mut self) -> Result<FirmwareVersion, DeviceError> {
        let timeout = self.config.reply_timeout;
        self.send_command(&Firmware, timeout, None)
    }

    /// The raw drive-status bytes `N n1 n2 n3 n4` (FW ≥ 3; their meaning is not documented).
    pub fn drive_status(&mut self) -> Result<[u8; 5], DeviceError> {
        let timeout = self.config.reply_timeout;
        self.send_command(&DriveStatus, timeout, None)
    }

    /// Go to the home position and wait for it, up to `timeout` (PROTOCOLS.md gives no
    /// duration for homing, so the caller chooses).
    pub fn home(&mut self, timeout: Duration, cancel: &Cancel) -> Result<(), DeviceError> {
        self.send_command(&Home, timeout, Some(cancel))
    }

    /// Deadline for a move of `distance_um` on the longest axis at `speed_um_s`: twice the
    /// expected time plus the reply timeout.
    pub(super) fn move_deadline(&self, distance_um: f64, speed_um_s: f64) -> Duration {
        let expected = Duration::try_from_secs_f64(2.0 * distance_um / speed_um_s)
            .unwrap_or(Duration::from_secs(3600));
        expected + self.config.reply_timeout
    }
}
