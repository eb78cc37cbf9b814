//! The MPC-200 drive as a [`Manipulator`]: soft limits first, the < 16 microstep quirk, move
//! deadlines, moves that run while the caller does other work (PROTOCOLS.md "Sutter MPC-200").

use super::codec::{Command, FastMove, Microsteps, StraightLineMove};
use super::driver::Mpc200;
use super::kinematics::straight_line_speed_um_s;
use super::pending::MoveCommand;
use crate::devices::drivers::transport::Transport;
use crate::devices::limits::check_soft_limits;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;

impl<T: Transport> Manipulator for Mpc200<T> {
    fn name(&self) -> &str {
        &self.name
    }

    /// While a started move runs the MPC-200 answers nothing but interrupt: checks (without
    /// waiting) whether its 0x0D came, and is [`DeviceError::Busy`] if not.
    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        Ok(self.position_microsteps()?.map(Microsteps::um))
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        self.config.limits_um
    }

    /// The fast-move speed of the config on every axis; the MPC-200 documents no ramps.
    fn kinematics(&self) -> AxisKinematics {
        AxisKinematics {
            vmax_um_s: self.config.fast_um_s,
            accel_um_s2: f64::INFINITY,
        }
    }

    /// Checks the soft limits first; skips a move below 16 microsteps on every axis (the
    /// controller would send no 0x0D: nothing is then in flight); sends the move and returns,
    /// keeping its 0x0D and deadline pending. A straight-line move keeps the ≥ 30 ms pause
    /// between `53 V` and the position bytes. [`DeviceError::Busy`] while a move still runs.
    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), DeviceError> {
        let op = match speed {
            MoveSpeed::Fast => FastMove::NAME,
            MoveSpeed::StraightLine { .. } => StraightLineMove::NAME,
        };
        check_soft_limits(&self.name, op, target_um, self.config.limits_um)?;
        let invalid = |reason: String| DeviceError::InvalidArgument {
            device: self.name.clone(),
            operation: op,
            reason,
        };
        let mut target = [Microsteps(0); 3];
        for (slot, &t) in target.iter_mut().zip(target_um.iter()) {
            *slot = Microsteps::from_um(t)
                .ok_or_else(|| invalid(format!("{t} µm is outside 0..25000 µm")))?;
        }
        let (command, speed_um_s) = match speed {
            MoveSpeed::Fast => (
                MoveCommand::Fast(FastMove { target }),
                self.config.fast_um_s,
            ),
            MoveSpeed::StraightLine { v } => {
                let cmd = StraightLineMove::new(v, target)
                    .ok_or_else(|| invalid(format!("velocity {v} is outside 0..=15")))?;
                (MoveCommand::StraightLine(cmd), straight_line_speed_um_s(v))
            }
        };
        self.ensure_idle(op)?;
        let start = self.position_microsteps()?;
        let steps = |i: usize| start[i].0.abs_diff(target[i].0);
        if (0..3).all(|i| steps(i) < 16) {
            return Ok(());
        }
        let longest_um = (0..3)
            .map(|i| f64::from(steps(i)) / 16.0)
            .fold(0.0, f64::max);
        let timeout = self.move_deadline(longest_um, speed_um_s);
        self.start_move(command, timeout)
    }

    /// Reads until the move's 0x0D, its deadline (a timeout naming the move) or Stop
    /// (interrupt `03`, then [`DeviceError::Cancelled`]).
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        self.wait_move(cancel)
    }

    /// A move is pending and its 0x0D has not arrived (checked without waiting).
    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        self.poll_move()
    }

    /// Interrupt `03` (allowed during a move) and wait for its 0x0D; ends a pending move.
    fn halt(&mut self) -> Result<(), DeviceError> {
        self.halt_move()
    }
}
