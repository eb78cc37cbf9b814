//! The simulated rig's shared state: one [`SimWorld`] behind an `Arc`, read and moved by the sim
//! stage, manipulator, injector and camera. Positions are interpolated from the current motion
//! [`Segment`] at the clock's `now()`, so a camera sees the stage mid-move and a virtual clock
//! gives the same figures on every run.
//!
//! Frames and conventions:
//! - Stage position (µm, MLS203 axes) names the dish point under the optical axis:
//!   dish point on axis = `stage_um − dish_origin_um`.
//! - Needle tip relative to the optical axis = manipulator position − `needle_tip_at_axis_um`:
//!   x, y in the image plane relative to the axis, z = height above the agarose surface
//!   (seed 001 "Hardware system development": injection point B, tip on the axis touching agarose).
//! - Focus is the microscope's focal plane relative to the agarose surface; 0 is in focus.

use super::rig::SimRigConfig;
use crate::devices::drivers::sutter_mpc200::kinematics::quantize_um;
use crate::devices::kinematics::Segment;
use crate::devices::{Clock, DeviceError};
use crate::tasks::Cancel;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

/// Longest single wait on the rig clock while a device runs, so Stop is seen within 5 ms.
pub const WAIT_STEP: Duration = Duration::from_millis(5);

/// One completed injection, logged by the sim injector (seed 001 Fig. 6, "inject").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectionRecord {
    /// Rig time at which the injection completed.
    pub t: Duration,
    /// Stage position in µm at that time.
    pub stage_um: [f64; 2],
    /// Needle tip relative to the optical axis in µm (z = height above the agarose surface).
    pub needle_tip_rel_axis_um: [f64; 3],
    /// Delivered volume in nL.
    pub volume_nl: f64,
}

#[derive(Debug)]
struct WorldState {
    stage: Segment<2>,
    manipulator: Segment<3>,
    focus_um: f64,
    injections: Vec<InjectionRecord>,
}

/// The simulated rig's shared state and clock (DESIGN.md "The simulated rig").
pub struct SimWorld {
    clock: Arc<dyn Clock>,
    config: SimRigConfig,
    state: Mutex<WorldState>,
}

impl SimWorld {
    /// A rig at rest at the configured start positions, in focus, with no injections yet.
    pub fn new(clock: Arc<dyn Clock>, config: SimRigConfig) -> Arc<SimWorld> {
        let now = clock.now();
        let state = WorldState {
            stage: Segment::at_rest(now, config.stage_start_um),
            manipulator: Segment::at_rest(now, config.manipulator_start_um.map(quantize_um)),
            focus_um: 0.0,
            injections: Vec::new(),
        };
        Arc::new(SimWorld {
            clock,
            config,
            state: Mutex::new(state),
        })
    }

    /// The rig clock (real or virtual).
    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    /// The rig's configuration.
    pub fn config(&self) -> &SimRigConfig {
        &self.config
    }

    /// The state, recovered if a thread panicked while holding the lock (every update is a
    /// single assignment, so the state is never half-written).
    fn lock(&self) -> MutexGuard<'_, WorldState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// MLS203 stage position in µm now, interpolated mid-move.
    pub fn stage_position_um(&self) -> [f64; 2] {
        self.lock().stage.position_at(self.clock.now())
    }

    /// MPC-385 position in µm now, interpolated mid-move and rounded to the controller's
    /// 1/16 µm microsteps.
    pub fn manipulator_position_um(&self) -> [f64; 3] {
        let p = self.lock().manipulator.position_at(self.clock.now());
        p.map(quantize_um)
    }

    /// Needle tip relative to the optical axis in µm: x, y from the axis, z = height above the
    /// agarose surface (manipulator position − `needle_tip_at_axis_um`).
    pub fn needle_tip_rel_axis_um(&self) -> [f64; 3] {
        let p = self.manipulator_position_um();
        let b = self.config.needle_tip_at_axis_um;
        [p[0] - b[0], p[1] - b[1], p[2] - b[2]]
    }

    /// Microscope focus relative to the agarose surface in µm (0 = in focus).
    pub fn focus_um(&self) -> f64 {
        self.lock().focus_um
    }

    /// Set the microscope focus relative to the agarose surface in µm.
    pub fn set_focus_um(&self, z: f64) {
        self.lock().focus_um = z;
    }

    /// True while the stage is in motion.
    pub fn stage_is_moving(&self) -> bool {
        self.lock().stage.is_moving_at(self.clock.now())
    }

    /// True while the manipulator is in motion.
    pub fn manipulator_is_moving(&self) -> bool {
        self.lock().manipulator.is_moving_at(self.clock.now())
    }

    /// Every completed injection so far, oldest first.
    pub fn injections(&self) -> Vec<InjectionRecord> {
        self.lock().injections.clone()
    }

    /// The stage's current motion segment.
    pub(crate) fn stage_segment(&self) -> Segment<2> {
        self.lock().stage
    }

    /// Replace the stage's motion (a new move, a halt).
    pub(crate) fn set_stage_segment(&self, segment: Segment<2>) {
        self.lock().stage = segment;
    }

    /// The manipulator's current motion segment.
    pub(crate) fn manipulator_segment(&self) -> Segment<3> {
        self.lock().manipulator
    }

    /// Replace the manipulator's motion (a new move, a stop).
    pub(crate) fn set_manipulator_segment(&self, segment: Segment<3>) {
        self.lock().manipulator = segment;
    }

    /// Append a completed injection to the log.
    pub(crate) fn log_injection(&self, record: InjectionRecord) {
        self.lock().injections.push(record);
    }

    /// Wait on the rig clock until `until` in steps of at most [`WAIT_STEP`], checking `cancel`
    /// before each step. Real clock: sleeps, so a live camera sees the motion; virtual clock:
    /// each step advances rig time at once. False when cancelled first.
    pub(crate) fn wait_until(&self, until: Duration, cancel: &Cancel) -> bool {
        wait_on_clock(self.clock.as_ref(), until, cancel)
    }
}

/// Wait on `clock` until `until` in steps of at most [`WAIT_STEP`], checking `cancel` before
/// each step. Real clock: sleeps; virtual clock: each step advances rig time at once. False when
/// cancelled first.
pub(crate) fn wait_on_clock(clock: &dyn Clock, until: Duration, cancel: &Cancel) -> bool {
    loop {
        let now = clock.now();
        if now >= until {
            return true;
        }
        if cancel.is_cancelled() {
            return false;
        }
        clock.sleep((until - now).min(WAIT_STEP));
    }
}

/// `value` when it is a finite number > 0, else an InvalidArgument naming the config field.
pub(crate) fn positive(
    device: &str,
    operation: &'static str,
    field: &str,
    value: f64,
) -> Result<f64, DeviceError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DeviceError::InvalidArgument {
            device: device.to_string(),
            operation,
            reason: format!("configured {field} = {value} must be a finite number > 0"),
        })
    }
}

/// Test helpers shared by the sim devices' tests and the integration tests.
pub mod testing {
    use crate::devices::{Clock, VirtualClock};
    use crate::tasks::StopSignal;
    use std::time::Duration;

    /// A virtual clock that raises Stop once rig time reaches `at`, as an operator pressing Stop
    /// mid-operation would, but deterministically.
    pub struct StopAt {
        inner: VirtualClock,
        stop: StopSignal,
        at: Duration,
    }

    impl StopAt {
        /// Virtual time from 0 that raises `stop` once it reaches `at`.
        pub fn new(stop: &StopSignal, at: Duration) -> Self {
            Self {
                inner: VirtualClock::default(),
                stop: stop.clone(),
                at,
            }
        }
    }

    impl Clock for StopAt {
        fn now(&self) -> Duration {
            self.inner.now()
        }
        fn sleep(&self, d: Duration) {
            self.inner.sleep(d);
            if self.inner.now() >= self.at {
                self.stop.raise();
            }
        }
        fn is_virtual(&self) -> bool {
            true
        }
    }
}
