//! The rig as the motion worker sees it: device roles behind the safety interlocks. The fields
//! are private, so a task cannot reach a device except through a checked operation.

use crate::devices::{
    Clock, DeviceError, Injector, InjectorSettings, Manipulator, MoveSpeed, RealClock, Telemetry,
    XyStage,
};
use crate::tasks::{Cancel, StopAware};
use crate::workflow::InjectionPoints;
use crate::workflow::safety::{
    InterlockError, check_may_inject, check_needle_move, check_stage_may_move,
};
use std::sync::Arc;

/// What the motion worker reports besides task progress.
#[derive(Clone, Debug, PartialEq)]
pub enum RigEvent {
    /// The injector was programmed.
    InjectorProgrammed(InjectorSettings),
    /// One injection was delivered and confirmed.
    Injected { volume_nl: f64 },
    /// Progress of Auto microinjection (M, N, A, B, C, outcomes, metrics).
    Batch(crate::workflow::batch::BatchEvent),
    /// Injection point B was taught (and stored); standby A follows from it.
    Taught(InjectionPoints),
    /// A visual calibration was made (and stored).
    Calibrated(crate::workflow::calibration::StageFromPixel),
}

/// An error of a workflow step: a device error or a refused motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorkflowError {
    /// A device failed or was stopped.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// A safety interlock refused the motion; nothing moved.
    #[error(transparent)]
    Interlock(#[from] InterlockError),
    /// After a stop or failure, a device could not be halted; the needle was still brought
    /// back to standby A (or that failed too: `retract`).
    #[error("{cause}; halting failed: {halt}{}", retract.as_ref().map(|r| format!("; retracting to standby A failed: {r}")).unwrap_or_default())]
    HaltFailed {
        /// What ended the work (the stop, or the first error).
        cause: String,
        /// The halt that failed.
        halt: DeviceError,
        /// The retraction's error, if it failed too.
        retract: Option<Box<WorkflowError>>,
    },
}

impl StopAware for WorkflowError {
    fn is_stop(&self) -> bool {
        matches!(self, WorkflowError::Device(e) if e.is_stop())
    }
}

/// The stage, manipulator and injector, reachable only through interlocked operations. Moves
/// may overlap (one started, the other started, then both waited for, all from one thread);
/// `RigDevices` remembers what is in flight so the interlocks hold during the overlap.
pub struct RigDevices {
    stage: Box<dyn XyStage>,
    manipulator: Box<dyn Manipulator>,
    injector: Box<dyn Injector>,
    points: InjectionPoints,
    clock: Arc<dyn Clock>,
    telemetry: Telemetry,
    stage_moving: bool,
    /// Start and target of the needle move in flight: its z is known without asking the
    /// manipulator, which cannot answer mid-move (the MPC-200 answers only when done).
    needle_move_um: Option<([f64; 3], [f64; 3])>,
    /// The Stop token of the work in progress, for the waits a caller does not see (a
    /// position asked while the needle is still moving).
    cancel: Cancel,
}

impl RigDevices {
    /// Assemble the rig with the taught standby and injection points, on a real clock.
    pub fn new(
        stage: Box<dyn XyStage>,
        manipulator: Box<dyn Manipulator>,
        injector: Box<dyn Injector>,
        points: InjectionPoints,
    ) -> Self {
        Self {
            stage,
            manipulator,
            injector,
            points,
            clock: Arc::new(RealClock::default()),
            telemetry: Telemetry::new(),
            stage_moving: false,
            needle_move_um: None,
            cancel: Cancel::never(),
        }
    }

    /// The Stop token of the task now running: the rig's own waits end on it too.
    pub fn watch(&mut self, cancel: &Cancel) {
        self.cancel = cancel.clone();
    }

    /// The same rig on `clock` (the simulated world's clock, so rig-time figures are virtual).
    pub fn with_clock(self, clock: Arc<dyn Clock>) -> Self {
        Self { clock, ..self }
    }

    /// The same rig reporting confirmed injections to `telemetry` (the one its roles report to).
    pub fn with_telemetry(self, telemetry: Telemetry) -> Self {
        Self { telemetry, ..self }
    }

    /// The rig clock.
    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    /// Use newly taught standby and injection points (they set the needle's safe height).
    pub fn set_points(&mut self, points: InjectionPoints) {
        self.points = points;
    }

    /// The standby and injection points in force.
    pub fn points(&self) -> InjectionPoints {
        self.points
    }

    /// Stage position in µm.
    pub fn stage_um(&mut self) -> Result<[f64; 2], DeviceError> {
        self.stage.position_um()
    }

    /// Needle (manipulator) position in µm; waits for a needle move in flight to end first
    /// (a manipulator cannot report its position mid-move), a wait Stop ends
    /// ([`Self::watch`]).
    pub fn needle_um(&mut self) -> Result<[f64; 3], DeviceError> {
        if self.needle_move_um.is_some() {
            let cancel = self.cancel.clone();
            self.wait_needle(&cancel).map_err(|e| match e {
                WorkflowError::Device(d) => d,
                other => DeviceError::Failed {
                    device: self.manipulator.name().to_string(),
                    operation: "position",
                    reason: other.to_string(),
                },
            })?;
        }
        self.manipulator.position_um()
    }

    /// The stage's and the manipulator's top speeds and accelerations.
    pub fn kinematics(
        &self,
    ) -> (
        crate::devices::AxisKinematics,
        crate::devices::AxisKinematics,
    ) {
        (self.stage.kinematics(), self.manipulator.kinematics())
    }

    /// The injector's programmed settings.
    pub fn injector_settings(&self) -> InjectorSettings {
        self.injector.settings()
    }

    /// Move the stage and wait, after the interlock check of [`Self::start_stage_move`].
    pub fn move_stage_to(
        &mut self,
        target_um: [f64; 2],
        cancel: &Cancel,
    ) -> Result<(), WorkflowError> {
        self.start_stage_move(target_um)?;
        self.wait_stage(cancel)
    }

    /// Start a stage move, after checking the needle is at or above its safe height and, if it
    /// is moving, that its move ends there too.
    pub fn start_stage_move(&mut self, target_um: [f64; 2]) -> Result<(), WorkflowError> {
        let (needle_z_um, target_z) = match self.needle_move_um {
            Some((from, to)) => (from[2], Some(to[2])),
            None => (self.manipulator.position_um()?[2], None),
        };
        check_stage_may_move(needle_z_um, target_z, self.points.safe_height_um())?;
        self.stage.start_move_to_um(target_um)?;
        self.stage_moving = true;
        Ok(())
    }

    /// Wait for the stage move in progress (halting it on `cancel`).
    pub fn wait_stage(&mut self, cancel: &Cancel) -> Result<(), WorkflowError> {
        let result = self.stage.wait_for_move(cancel);
        self.stage_moving = false;
        Ok(result?)
    }

    /// Move the needle and wait, after the interlock check of [`Self::start_needle_move`].
    pub fn move_needle_to(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), WorkflowError> {
        if cancel.is_cancelled() {
            return Err(WorkflowError::Device(DeviceError::cancelled(
                self.manipulator.name(),
                "move_to_um",
            )));
        }
        self.start_needle_move(target_um, speed)?;
        self.wait_needle(cancel)
    }

    /// Start a needle move; while the stage moves, only to a target at or above the safe height.
    pub fn start_needle_move(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), WorkflowError> {
        check_needle_move(
            self.stage_moving,
            target_um[2],
            self.points.safe_height_um(),
        )?;
        let from_um = match self.needle_move_um {
            Some(_) => {
                let cancel = self.cancel.clone();
                self.wait_needle(&cancel)?;
                self.manipulator.position_um()?
            }
            None => self.manipulator.position_um()?,
        };
        self.manipulator.start_move_to_um(target_um, speed)?;
        self.needle_move_um = Some((from_um, target_um));
        Ok(())
    }

    /// Wait for the needle move in progress (halting it on `cancel`).
    pub fn wait_needle(&mut self, cancel: &Cancel) -> Result<(), WorkflowError> {
        let result = self.manipulator.wait_for_move(cancel);
        self.needle_move_um = None;
        Ok(result?)
    }

    /// Program the injector.
    pub fn set_injector(&mut self, settings: InjectorSettings) -> Result<(), WorkflowError> {
        Ok(self.injector.set_settings(settings)?)
    }

    /// Deliver one injection with the stage at rest; returns the confirmed volume in nL.
    pub fn inject(&mut self, cancel: &Cancel) -> Result<f64, WorkflowError> {
        check_may_inject(self.stage_moving)?;
        let volume = self.injector.inject(cancel)?;
        self.telemetry.injected();
        Ok(volume)
    }

    /// Halt the stage and the manipulator; both are tried even if the first fails.
    pub fn halt_all(&mut self) -> Result<(), DeviceError> {
        let stage = self.stage.halt();
        let manipulator = self.manipulator.halt();
        self.stage_moving = false;
        self.needle_move_um = None;
        stage.and(manipulator)
    }

    /// Bring the needle to standby point A: from below the safe height it backs out along the
    /// straight line from where it is at the puncture speed (seed 001 Fig. 7a-v), from above
    /// at the fast speed.
    pub fn retract_to_standby(&mut self, cancel: &Cancel) -> Result<(), WorkflowError> {
        let speed = if self.needle_um()?[2] < self.points.safe_height_um() {
            crate::workflow::manual::PUNCTURE_SPEED
        } else {
            MoveSpeed::Fast
        };
        let standby = self.points.standby_point_um;
        self.move_needle_to(standby, speed, cancel)
    }

    /// What Stop (or a failure) does to any work on the rig: halt everything, then, with the
    /// needle below its safe height, retract it to standby point A
    /// ([`Self::retract_to_standby`]) on a token the same Stop cannot cancel. The retraction
    /// runs even when a halt failed; the failure is reported with `cause`.
    pub fn stop_and_retract(&mut self, cause: &str) -> Result<(), WorkflowError> {
        let halted = self.halt_all();
        let needle_low = self
            .manipulator
            .position_um()
            .map(|p| p[2] < self.points.safe_height_um());
        let retracted = match needle_low {
            Ok(false) => Ok(()),
            Ok(true) | Err(_) => self.retract_to_standby(&Cancel::never()),
        };
        match (halted, retracted) {
            (Ok(()), r) => r,
            (Err(halt), r) => Err(WorkflowError::HaltFailed {
                cause: cause.to_string(),
                halt,
                retract: r.err().map(Box::new),
            }),
        }
    }
}
