//! The one simulated three-axis mover (issue 10 item 1): seed 001's needle manipulator (MPC-385
//! on an MPC-200) and seed 000's holder stage are the same device here, a motion segment on the
//! rig clock driven through the [`Manipulator`] role, each with its own [`MoveModel`] (step
//! size, speeds, what a move looks like). Stop and halt stop at once where the axes are.

use crate::devices::clock::Clock;
use crate::devices::kinematics::Segment;
use crate::devices::limits::check_soft_limits;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, Manipulator, MoveSpeed};
use crate::sim::devices::world::wait_on_clock;
use crate::tasks::Cancel;
use std::sync::Arc;
use std::time::Duration;

/// Where a simulated mover's motion lives: the rig clock and the current segment.
pub trait AxesHost: Send + Sync {
    /// The rig clock.
    fn clock(&self) -> &Arc<dyn Clock>;
    /// The current move (at rest: a segment that has ended).
    fn segment(&self) -> Segment<3>;
    /// Replace the current move (a new move, a stop).
    fn set_segment(&self, segment: Segment<3>);
}

/// What distinguishes one simulated mover from another.
pub trait MoveModel: Send {
    /// The name used in logs and errors.
    fn name(&self) -> &'static str;
    /// Soft limits of X, Y and Z in µm.
    fn limits_um(&self) -> [AxisLimits; 3];
    /// Top speed and acceleration of one axis.
    fn kinematics(&self) -> AxisKinematics;
    /// `p` on the device's position grid (microsteps, motor steps).
    fn quantize(&self, p: [f64; 3]) -> [f64; 3];
    /// The move from `start` to `target` begun at `now` at `speed`; an unusable speed is an
    /// error naming it.
    fn plan(
        &self,
        now: Duration,
        start: [f64; 3],
        target: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<Segment<3>, DeviceError>;
    /// True when the device ignores a move this small (the MPC-200 ignores moves below 16
    /// microsteps on every axis).
    fn ignores(&self, start: [f64; 3], target: [f64; 3]) -> bool;
}

/// A simulated three-axis mover with its model.
pub struct SimMover<M: MoveModel> {
    host: Arc<dyn AxesHost>,
    model: M,
}

impl<M: MoveModel> SimMover<M> {
    /// A mover of `model` whose motion lives in `host`.
    pub fn with_model(host: Arc<dyn AxesHost>, model: M) -> Self {
        Self { host, model }
    }

    fn now(&self) -> Duration {
        self.host.clock().now()
    }

    fn stop_now(&self) {
        let stopped = self.host.segment().stopped_at(self.now());
        self.host.set_segment(stopped);
    }
}

impl<M: MoveModel> Manipulator for SimMover<M> {
    fn name(&self) -> &str {
        self.model.name()
    }

    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        Ok(self
            .model
            .quantize(self.host.segment().position_at(self.now())))
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        self.model.limits_um()
    }

    fn kinematics(&self) -> AxisKinematics {
        self.model.kinematics()
    }

    /// Checks the soft limits (on the target on the device's grid) and the speed before
    /// anything changes, even when Stop was already pressed; then moves and waits.
    fn move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        if cancel.is_cancelled() {
            let target_um = self.model.quantize(target_um);
            check_soft_limits(self.model.name(), "move_to_um", target_um, self.limits_um())?;
            self.model.plan(self.now(), target_um, target_um, speed)?;
            return Err(DeviceError::cancelled(self.model.name(), "move_to_um"));
        }
        self.start_move_to_um(target_um, speed)?;
        self.wait_for_move(cancel)
    }

    /// Checks soft limits and the speed, then installs the move's segment (a move the device
    /// ignores leaves it at rest).
    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), DeviceError> {
        let target_um = self.model.quantize(target_um);
        check_soft_limits(self.model.name(), "move_to_um", target_um, self.limits_um())?;
        let now = self.now();
        let start_um = self.host.segment().position_at(now);
        let segment = self.model.plan(now, start_um, target_um, speed)?;
        if !self.model.ignores(start_um, target_um) {
            self.host.set_segment(segment);
        }
        Ok(())
    }

    /// Sleeps the rig clock in steps of at most 5 ms until the segment ends; on Stop, stops at
    /// once where the axes are and returns [`DeviceError::Cancelled`].
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let end = self.host.segment().end();
        if wait_on_clock(self.host.clock().as_ref(), end, cancel) {
            return Ok(());
        }
        self.stop_now();
        Err(DeviceError::cancelled(self.model.name(), "move_to_um"))
    }

    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        Ok(self.host.segment().is_moving_at(self.now()))
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        self.stop_now();
        Ok(())
    }
}
