//! A motion in flight on the BBD103 (PROTOCOLS.md "Thorlabs APT protocol": MOVE_ABSOLUTE,
//! MOVE_RELATIVE or MOVE_HOME per bay, each ended by MOVE_COMPLETED, MOVE_HOMED or
//! MOVE_STOPPED; status updates with the keep-alive meanwhile; MOVE_STOP). The motion is sent
//! and the driver returns; which bays still owe their end and the deadline stay in
//! [`PendingMove`] until [`Bbd103::wait_motion`] (or a poll) sees both ends, or a stop ends it.

use super::commands::{AptCommand, Motion, MotionEnd, Move};
use super::driver::Bbd103;
use super::messages::{Message, StopMode};
use crate::devices::DeviceError;
use crate::devices::drivers::transport::Transport;
use crate::tasks::Cancel;
use std::time::{Duration, Instant};

/// A motion of both bays sent and not yet ended.
pub struct PendingMove {
    operation: &'static str,
    moves: [Move; 2],
    ends: [Option<MotionEnd>; 2],
    deadline: Instant,
    timeout: Duration,
}

impl PendingMove {
    /// Keep `m` if it ends a bay's motion; true once both bays have ended.
    pub fn record(&mut self, m: &Message) -> bool {
        for (mv, end) in self.moves.iter().zip(self.ends.iter_mut()) {
            if end.is_none()
                && let Some(e) = mv.parse_response(m)
            {
                *end = Some(e);
            }
        }
        self.is_done()
    }

    /// True once both bays have ended.
    pub fn is_done(&self) -> bool {
        self.ends.iter().all(Option::is_some)
    }
}

impl<T: Transport> Bbd103<T> {
    /// Drop stale input, turn status updates on and send one motion per bay (X, Y); returns at
    /// once, the ends owed within `timeout`.
    pub(super) fn start_motion(
        &mut self,
        motions: [Motion; 2],
        timeout: Duration,
        operation: &'static str,
    ) -> Result<(), DeviceError> {
        self.ensure_idle(operation)?;
        self.drop_stale_input(operation)?;
        let [x, y] = self.config.bays;
        let [mx, my] = motions;
        let moves = [
            Move {
                addr: x,
                motion: mx,
            },
            Move {
                addr: y,
                motion: my,
            },
        ];
        self.set_updates(true)?;
        for m in &moves {
            self.post(&m.to_message(), operation)?;
        }
        self.pending = Some(PendingMove {
            operation,
            moves,
            ends: [None; 2],
            deadline: Instant::now() + timeout,
            timeout,
        });
        Ok(())
    }

    /// True while the pending motion runs: reads what has arrived without waiting. A motion
    /// past its deadline is a timeout naming it; an ended motion is no longer pending.
    pub(super) fn poll_motion(&mut self) -> Result<bool, DeviceError> {
        let Some(operation) = self.pending.as_ref().map(|p| p.operation) else {
            return Ok(false);
        };
        self.read_arrived(operation)?;
        let Some(p) = self.pending.take() else {
            return Ok(false);
        };
        if p.is_done() {
            let outcome = self.check_ends(&p);
            return self.end_updates(outcome).map(|()| false);
        }
        if Instant::now() >= p.deadline {
            let e = DeviceError::Timeout {
                device: self.name.clone(),
                operation,
                after: p.timeout,
            };
            return self.end_updates(Err(e)).map(|()| false);
        }
        self.pending = Some(p);
        Ok(true)
    }

    /// [`DeviceError::Busy`] naming `operation` while the pending motion still runs.
    pub(super) fn ensure_idle(&mut self, operation: &'static str) -> Result<(), DeviceError> {
        if !self.poll_motion()? {
            return Ok(());
        }
        let running = self.pending.as_ref().map_or("move", |p| p.operation);
        Err(DeviceError::Busy {
            device: self.name.clone(),
            operation,
            reason: format!("an {running} is still running: wait for it or halt it first"),
        })
    }

    /// Read until both bays ended, the deadline (a timeout naming the motion) or Stop: MOVE_STOP
    /// immediate on both bays, wait for MOVE_STOPPED, then [`DeviceError::Cancelled`]. Any other
    /// failure but a pulled cable (a garbled update, the deadline) also halts both bays before
    /// its error returns, so no move runs on unwatched. Status updates go off at the end. At
    /// once when nothing is pending.
    pub(super) fn wait_motion(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let Some(mut p) = self.pending.take() else {
            return Ok(());
        };
        let outcome = if p.is_done() {
            Ok(())
        } else {
            let (op, deadline, timeout) = (p.operation, p.deadline, p.timeout);
            self.read_until(op, deadline, timeout, Some(cancel), |m| p.record(m))
        };
        let outcome = match outcome {
            Err(DeviceError::Cancelled { .. }) => self
                .send_stops(StopMode::Immediate)
                .and(Err(DeviceError::cancelled(&self.name, p.operation))),
            Err(e @ DeviceError::Disconnected { .. }) => Err(e),
            Err(e) => {
                if let Err(halt) = self.send_stops(StopMode::Immediate) {
                    tracing::warn!(device = %self.name, "halting after a failed move: {halt}");
                }
                Err(e)
            }
            Ok(()) => self.check_ends(&p),
        };
        self.end_updates(outcome)
    }

    /// Stop both axes (MOVE_STOP, immediate or profiled) and wait for MOVE_STOPPED; a pending
    /// motion ends with it.
    pub fn stop(&mut self, mode: StopMode) -> Result<(), DeviceError> {
        let was_moving = self.pending.take().is_some();
        let outcome = self.send_stops(mode);
        if was_moving {
            self.end_updates(outcome)
        } else {
            outcome
        }
    }

    fn send_stops(&mut self, mode: StopMode) -> Result<(), DeviceError> {
        let stops = self.config.bays.map(|addr| Move {
            addr,
            motion: Motion::Stop(mode),
        });
        let timeout = Some(self.config.reply_timeout + Duration::from_secs(1));
        self.send_commands(&stops, timeout, None).map(|_| ())
    }

    /// A MOVE_STOPPED the host did not ask for (a limit, a motion error) fails the motion.
    fn check_ends(&self, p: &PendingMove) -> Result<(), DeviceError> {
        if p.ends
            .iter()
            .any(|e| matches!(e, Some(MotionEnd::Stopped(_))))
        {
            return Err(DeviceError::Failed {
                device: self.name.clone(),
                operation: p.operation,
                reason: "the controller reported MOVE_STOPPED before the target".into(),
            });
        }
        Ok(())
    }

    /// Status updates off after a motion, unless the port is gone; then `outcome`.
    fn end_updates(&mut self, outcome: Result<(), DeviceError>) -> Result<(), DeviceError> {
        if !matches!(outcome, Err(DeviceError::Disconnected { .. })) {
            self.set_updates(false)?;
        }
        outcome
    }
}
