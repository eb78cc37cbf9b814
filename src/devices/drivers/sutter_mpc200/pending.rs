//! A move in flight on the MPC-200 (PROTOCOLS.md "Sutter MPC-200": a move is finished when the
//! controller sends 0x0D; only interrupt `03` is allowed meanwhile). [`Mpc200::start_move`]
//! sends the move and returns; its pending reply and deadline stay here until
//! [`Mpc200::wait_move`] reads the 0x0D, a non-blocking poll finds it, or [`Mpc200::halt_move`]
//! interrupts the move.

use super::codec::{Command, FastMove, Interrupt, ReplyReader, StraightLineMove};
use super::driver::Mpc200;
use crate::devices::DeviceError;
use crate::devices::drivers::transport::Transport;
use crate::tasks::Cancel;
use std::time::{Duration, Instant};

/// The two MPC-200 moves that end with a 0x0D (PROTOCOLS.md table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MoveCommand {
    /// Fast move `4D`.
    Fast(FastMove),
    /// Straight-line move `53 V`.
    StraightLine(StraightLineMove),
}

impl MoveCommand {
    /// The command's name in logs and errors.
    pub fn name(&self) -> &'static str {
        match self {
            MoveCommand::Fast(_) => FastMove::NAME,
            MoveCommand::StraightLine(_) => StraightLineMove::NAME,
        }
    }
}

/// A move sent and not yet finished: the reply still owed and its deadline.
#[derive(Debug)]
pub struct PendingMove {
    command: MoveCommand,
    reader: ReplyReader,
    deadline: Instant,
    timeout: Duration,
}

impl<T: Transport> Mpc200<T> {
    /// Send `command` and return at once; its 0x0D is owed within `timeout`.
    pub(super) fn start_move(
        &mut self,
        command: MoveCommand,
        timeout: Duration,
    ) -> Result<(), DeviceError> {
        self.ensure_idle(command.name())?;
        let reader = match &command {
            MoveCommand::Fast(c) => {
                self.write_command(c)?;
                ReplyReader::for_command(c)
            }
            MoveCommand::StraightLine(c) => {
                self.write_command(c)?;
                ReplyReader::for_command(c)
            }
        };
        self.pending = Some(PendingMove {
            command,
            reader,
            deadline: Instant::now() + timeout,
            timeout,
        });
        Ok(())
    }

    /// True while the pending move runs: reads what has arrived without waiting. A move past
    /// its deadline is a timeout naming the move; either way an ended move is no longer pending.
    pub(super) fn poll_move(&mut self) -> Result<bool, DeviceError> {
        let Some(mut p) = self.pending.take() else {
            return Ok(false);
        };
        if self.poll_reply(&mut p.reader, p.command.name())? {
            return self.finish_move(&p).map(|()| false);
        }
        if Instant::now() >= p.deadline {
            return Err(super::super::missing_reply(
                &self.name,
                p.command.name(),
                p.reader.reply(),
                p.timeout,
            ));
        }
        self.pending = Some(p);
        Ok(true)
    }

    /// [`DeviceError::Busy`] naming `operation` while the pending move still runs.
    pub(super) fn ensure_idle(&mut self, operation: &'static str) -> Result<(), DeviceError> {
        if !self.poll_move()? {
            return Ok(());
        }
        let running = self.pending.as_ref().map_or("move", |p| p.command.name());
        Err(DeviceError::Busy {
            device: self.name.clone(),
            operation,
            reason: format!(
                "a {running} is still running and the MPC-200 answers only interrupt meanwhile"
            ),
        })
    }

    /// Wait for the pending move's 0x0D until its deadline; on `cancel`, interrupt (`03`, wait
    /// for its 0x0D) and return [`DeviceError::Cancelled`]. At once when nothing is pending.
    pub(super) fn wait_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let Some(mut p) = self.pending.take() else {
            return Ok(());
        };
        let (name, deadline, timeout) = (p.command.name(), p.deadline, p.timeout);
        self.read_reply(&mut p.reader, name, deadline, timeout, Some(cancel))?;
        self.finish_move(&p)
    }

    /// Interrupt (`03`) and wait for its 0x0D; the pending move, if any, ends with it. The
    /// move's own 0x0D, if it came first, is dropped with the stale input before the `03`.
    pub(super) fn halt_move(&mut self) -> Result<(), DeviceError> {
        self.pending = None;
        let timeout = self.config.reply_timeout;
        self.exchange(&Interrupt, timeout, None)
    }

    fn finish_move(&self, p: &PendingMove) -> Result<(), DeviceError> {
        match &p.command {
            MoveCommand::Fast(c) => self.parse_reply(c, &p.reader),
            MoveCommand::StraightLine(c) => self.parse_reply(c, &p.reader),
        }
    }
}
