//! The BBD103 link: open with the setup sequence, and [`Bbd103::send_commands`], which owns
//! framing, reply checks, deadlines, the status-update keep-alive and hex trace logs
//! (PROTOCOLS.md "Thorlabs APT protocol"; pylablib's kinesis.py and thorlabs-apt-device).
//! Waiting for a move in flight ([`super::motion`]) runs through the same read loop.

use super::commands::AptCommand;
pub use super::config::{BAUD, Bbd103Config, KEEPALIVE_PERIOD};
use super::frame::{BAYS, FrameParser, Side};
use super::messages::{Message, StatusBlock, VelParams};
use super::motion::PendingMove;
use crate::devices::DeviceError;
use crate::devices::drivers::hex;
use crate::devices::drivers::transport::{SerialTransport, Transport};
use crate::tasks::Cancel;
use std::time::{Duration, Instant};

/// Longest single read while waiting: how often Stop and the keep-alive are checked.
const READ_SLICE: Duration = Duration::from_millis(5);

/// A BBD103 controller driving an MLS203 as an [`crate::devices::XyStage`].
pub struct Bbd103<T: Transport = SerialTransport> {
    pub(super) name: String,
    link: T,
    pub(super) config: Bbd103Config,
    parser: FrameParser,
    pub(super) velocity: [VelParams; 2],
    last_status: [Option<StatusBlock>; 2],
    updates_on: bool,
    last_ack: Instant,
    /// The move begun by `start_move_to_um` that still owes its MOVE_COMPLETED messages.
    pub(super) pending: Option<PendingMove>,
}

impl Bbd103<SerialTransport> {
    /// Open `path` with the setup sequence (115200 8N1, wait 50 ms, purge, wait 50 ms, RTS/CTS,
    /// raise RTS; ENOTTY from the RTS ioctl on a pseudo-terminal is not fatal), then connect.
    pub fn open(path: &str, config: Bbd103Config) -> Result<Self, DeviceError> {
        let name = format!("BBD103 {path}");
        let gone = |e: serialport::Error| DeviceError::Disconnected {
            device: name.clone(),
            command: "open",
            reason: e.to_string(),
        };
        let mut port = serialport::new(path, BAUD)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .open()
            .map_err(gone)?;
        std::thread::sleep(Duration::from_millis(50));
        port.clear(serialport::ClearBuffer::All).map_err(gone)?;
        std::thread::sleep(Duration::from_millis(50));
        port.set_flow_control(serialport::FlowControl::Hardware)
            .map_err(gone)?;
        if let Err(e) = port.write_request_to_send(true) {
            tracing::debug!(device = %name, "raising RTS failed (a pseudo-terminal?): {e}");
        }
        Self::connect(SerialTransport::new(port), name, config)
    }
}

impl<T: Transport> Bbd103<T> {
    /// Stop stray status updates, check both bays are occupied, enable their channels and read
    /// their velocity parameters.
    pub fn connect(link: T, name: String, config: Bbd103Config) -> Result<Self, DeviceError> {
        let mut d = Self {
            name,
            link,
            config,
            parser: FrameParser::at(Side::Host),
            velocity: [VelParams::default(); 2],
            last_status: [None; 2],
            updates_on: true,
            last_ack: Instant::now(),
            pending: None,
        };
        d.set_updates(false)?;
        d.link.purge_input().map_err(|e| d.gone("connect", e))?;
        let bays = d.config.bays;
        for (i, &addr) in bays.iter().enumerate() {
            let bay = addr.wrapping_sub(BAYS[0]);
            let used = d.send_commands(&[super::commands::BayUsed { bay }], None, None)?;
            if used != [true] {
                return Err(DeviceError::DriveNotConnected {
                    device: d.name.clone(),
                    command: "bay used",
                    drive: bay + 1,
                });
            }
            d.post(
                &Message::SetChanEnable { addr, enable: true },
                "enable channel",
            )?;
            let v = d.send_commands(&[super::commands::GetVelocity { addr }], None, None)?;
            d.velocity[i] = v[0];
        }
        Ok(d)
    }

    fn gone(&self, command: &'static str, e: std::io::Error) -> DeviceError {
        DeviceError::Disconnected {
            device: self.name.clone(),
            command,
            reason: e.to_string(),
        }
    }

    /// Send a message that has no reply.
    pub fn post(&mut self, m: &Message, command: &'static str) -> Result<(), DeviceError> {
        let bytes = m.to_bytes();
        tracing::trace!(device = %self.name, command, tx = %hex(&bytes));
        self.link
            .write_all(&bytes)
            .map_err(|e| self.gone(command, e))
    }

    /// Start or stop the 10 Hz status updates on both bays.
    pub fn set_updates(&mut self, on: bool) -> Result<(), DeviceError> {
        for addr in self.config.bays {
            let m = if on {
                Message::StartUpdates { addr }
            } else {
                Message::StopUpdates { addr }
            };
            self.post(&m, "status updates")?;
        }
        self.updates_on = on;
        self.last_ack = Instant::now();
        Ok(())
    }

    /// The newest status block of each axis from the update messages, if any arrived.
    pub fn last_status(&self) -> [Option<StatusBlock>; 2] {
        self.last_status
    }

    /// Send every command, then wait until each has its reply or `timeout` (default: the
    /// reply timeout) passes. Garbage is an error at once; with `cancel`, Stop ends the wait
    /// with [`DeviceError::Cancelled`] (the caller then stops the motion). While a move begun by
    /// `start_move_to_um` runs, stale input is not purged and its MOVE_COMPLETED / MOVE_STOPPED
    /// arriving meanwhile are kept for it (the BBD103 answers requests during a move).
    pub fn send_commands<C: AptCommand>(
        &mut self,
        commands: &[C],
        timeout: Option<Duration>,
        cancel: Option<&Cancel>,
    ) -> Result<Vec<C::Response>, DeviceError> {
        let timeout = timeout.unwrap_or(self.config.reply_timeout);
        if self.pending.is_none() {
            self.drop_stale_input(C::NAME)?;
        }
        for c in commands {
            self.post(&c.to_message(), C::NAME)?;
        }
        let mut replies: Vec<Option<C::Response>> = commands.iter().map(|_| None).collect();
        if !commands.is_empty() {
            let deadline = Instant::now() + timeout;
            self.read_until(C::NAME, deadline, timeout, cancel, |m| {
                for (c, slot) in commands.iter().zip(replies.iter_mut()) {
                    if slot.is_none()
                        && let Some(r) = c.parse_response(m)
                    {
                        *slot = Some(r);
                        break;
                    }
                }
                replies.iter().all(Option::is_some)
            })?;
        }
        Ok(replies.into_iter().flatten().collect())
    }

    /// Drop every byte received and not yet read, and any partial frame.
    pub(super) fn drop_stale_input(&mut self, command: &'static str) -> Result<(), DeviceError> {
        self.link.purge_input().map_err(|e| self.gone(command, e))?;
        self.parser = FrameParser::at(Side::Host);
        Ok(())
    }

    /// Read messages until `take` says all it waits for arrived, sending the keep-alive while
    /// status updates run. Past `deadline`: a timeout (or truncated frame) naming `command`;
    /// with `cancel`, Stop ends the wait with [`DeviceError::Cancelled`].
    pub(super) fn read_until(
        &mut self,
        command: &'static str,
        deadline: Instant,
        timeout: Duration,
        cancel: Option<&Cancel>,
        mut take: impl FnMut(&Message) -> bool,
    ) -> Result<(), DeviceError> {
        loop {
            if cancel.is_some_and(Cancel::is_cancelled) {
                return Err(DeviceError::cancelled(&self.name, command));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(self.missing_reply(command, timeout));
            }
            let wait = (deadline - now).min(READ_SLICE);
            if self.read_messages(command, wait, &mut take)?.1 {
                return Ok(());
            }
        }
    }

    /// Everything that has already arrived, read without waiting (status updates and the ends
    /// of a pending move are noted; nothing else is waited for).
    pub(super) fn read_arrived(&mut self, command: &'static str) -> Result<(), DeviceError> {
        loop {
            let (n, _) = self.read_messages(command, Duration::ZERO, &mut |_| false)?;
            if n == 0 {
                return Ok(());
            }
        }
    }

    /// Send the keep-alive if due, then one read of at most `wait`: each whole message updates
    /// [`Self::last_status`] and the pending move, then goes to `take`. Returns the bytes read
    /// and whether `take` said done.
    fn read_messages(
        &mut self,
        command: &'static str,
        wait: Duration,
        take: &mut impl FnMut(&Message) -> bool,
    ) -> Result<(usize, bool), DeviceError> {
        if self.updates_on && self.last_ack.elapsed() >= KEEPALIVE_PERIOD {
            for addr in self.config.bays {
                self.post(&Message::AckStatus { addr }, "keep-alive")?;
            }
            self.last_ack = Instant::now();
        }
        let mut buf = [0u8; 256];
        let n = self
            .link
            .read_some(&mut buf, wait)
            .map_err(|e| self.gone(command, e))?;
        if n == 0 {
            return Ok((0, false));
        }
        tracing::trace!(device = %self.name, command, rx = %hex(&buf[..n]));
        self.parser.feed(&buf[..n]);
        let mut done = false;
        while let Some(frame) = self.parser.next_frame() {
            let protocol = |reason: String| DeviceError::Protocol {
                device: self.name.clone(),
                command,
                reason,
            };
            let frame = frame.map_err(|e| protocol(e.to_string()))?;
            let Some(m) = Message::from_frame(&frame).map_err(|e| protocol(e.to_string()))? else {
                continue;
            };
            self.note_status(&m);
            if let Some(p) = &mut self.pending {
                p.record(&m);
            }
            done |= take(&m);
        }
        Ok((n, done))
    }

    fn note_status(&mut self, m: &Message) {
        if let Message::StatusUpdate { addr, status } = m
            && let Some(i) = self.config.bays.iter().position(|b| b == addr)
        {
            self.last_status[i] = Some(*status);
        }
    }

    fn missing_reply(&mut self, command: &'static str, after: Duration) -> DeviceError {
        let partial = self.parser.pending().to_vec();
        if self.pending.is_none() {
            self.parser = FrameParser::at(Side::Host);
        }
        super::super::missing_reply(&self.name, command, &partial, after)
    }
}
