//! The BBD103 + MLS203 as an [`XyStage`], and its operations: hardware info, status, home,
//! absolute and relative moves with status updates and keep-alive, immediate and profiled
//! stop, velocity parameters (PROTOCOLS.md "Thorlabs APT protocol").

use super::commands::{HardwareInfo, Motion, PositionCounter, StatusBits};
use super::config::{MLS203_ACCEL_MM_S2, MLS203_VMAX_MM_S};
use super::driver::Bbd103;
use super::messages::{HwInfo, Message, StopMode, VelParams};
use super::units::{self, Counts};
use crate::devices::drivers::transport::Transport;
use crate::devices::kinematics::Profile;
use crate::devices::limits::check_soft_limits;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, XyStage};
use crate::tasks::Cancel;
use std::time::Duration;

impl<T: Transport> Bbd103<T> {
    /// HW_GET_INFO of the rack (serial, model, type, firmware).
    pub fn hardware_info(&mut self) -> Result<HwInfo, DeviceError> {
        Ok(self.send_commands(&[HardwareInfo], None, None)?.remove(0))
    }

    /// Status bits of the X and Y bays (see [`super::messages::status`]).
    pub fn status_bits(&mut self) -> Result<[u32; 2], DeviceError> {
        let [x, y] = self.config.bays;
        let r = self.send_commands(
            &[StatusBits { addr: x }, StatusBits { addr: y }],
            None,
            None,
        )?;
        Ok([r[0], r[1]])
    }

    /// Set max velocity (mm/s) and acceleration (mm/s²) on both bays, min velocity 0.
    pub fn set_velocity(&mut self, vmax_mm_s: f64, accel_mm_s2: f64) -> Result<(), DeviceError> {
        let params = VelParams {
            min_velocity: 0,
            acceleration: units::accel_from_mm_s2(accel_mm_s2),
            max_velocity: units::velocity_from_mm_s(vmax_mm_s),
        };
        for (i, addr) in self.config.bays.into_iter().enumerate() {
            self.post(&Message::SetVelParams { addr, params }, "set velocity")?;
            self.velocity[i] = params;
        }
        Ok(())
    }

    /// The velocity parameters read at connect or last set.
    pub fn velocity(&self) -> [VelParams; 2] {
        self.velocity
    }

    /// Home both axes and wait for MOVE_HOMED from each within the home timeout.
    /// Stop: MOVE_STOP immediate, then [`DeviceError::Cancelled`].
    pub fn home(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        const OP: &str = "home";
        not_cancelled(&self.name, OP, cancel)?;
        let timeout = self.config.home_timeout;
        self.start_motion([Motion::Home, Motion::Home], timeout, OP)?;
        self.wait_motion(cancel)
    }

    /// Move by `delta_um` (MOVE_RELATIVE), checking the soft limits of the end point first,
    /// and wait for it (Stop as in [`Bbd103::home`]).
    pub fn move_relative_um(
        &mut self,
        delta_um: [f64; 2],
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        const OP: &str = "relative move";
        not_cancelled(&self.name, OP, cancel)?;
        self.ensure_idle(OP)?;
        let start = self.position_um()?;
        let target = [start[0] + delta_um[0], start[1] + delta_um[1]];
        check_soft_limits(&self.name, OP, target, self.config.limits_um)?;
        let counts = self.counts(OP, delta_um)?;
        let timeout = self.move_timeout(start, target);
        self.start_motion(counts.map(|c| Motion::Relative(c.0)), timeout, OP)?;
        self.wait_motion(cancel)
    }

    fn counts(&self, op: &'static str, um: [f64; 2]) -> Result<[Counts; 2], DeviceError> {
        let c = |x: f64| {
            Counts::from_um(x).ok_or_else(|| DeviceError::InvalidArgument {
                device: self.name.clone(),
                operation: op,
                reason: format!("{x} µm does not fit the position counter"),
            })
        };
        Ok([c(um[0])?, c(um[1])?])
    }

    /// Twice the trapezoidal-profile time of the longer axis at the bays' velocity
    /// parameters, plus the reply timeout (home timeout if the parameters are unusable).
    fn move_timeout(&self, start: [f64; 2], target: [f64; 2]) -> Duration {
        let longest = (0..2)
            .map(|i| {
                let v = units::mm_s_from_velocity(self.velocity[i].max_velocity) * 1000.0;
                let a = units::mm_s2_from_accel(self.velocity[i].acceleration) * 1000.0;
                if v > 0.0 && a > 0.0 {
                    Profile::new(start[i], target[i], v, a).duration()
                } else {
                    f64::INFINITY
                }
            })
            .fold(0.0, f64::max);
        Duration::try_from_secs_f64(2.0 * longest)
            .map_or(self.config.home_timeout, |d| d + self.config.reply_timeout)
    }
}

/// [`DeviceError::Cancelled`] when Stop was raised before `operation` began: nothing moves.
fn not_cancelled(
    device: &str,
    operation: &'static str,
    cancel: &Cancel,
) -> Result<(), DeviceError> {
    if cancel.is_cancelled() {
        return Err(DeviceError::cancelled(device, operation));
    }
    Ok(())
}

impl<T: Transport> XyStage for Bbd103<T> {
    fn name(&self) -> &str {
        &self.name
    }

    fn position_um(&mut self) -> Result<[f64; 2], DeviceError> {
        let [x, y] = self.config.bays;
        let q = [PositionCounter { addr: x }, PositionCounter { addr: y }];
        let r = self.send_commands(&q, None, None)?;
        Ok([Counts(r[0]).um(), Counts(r[1]).um()])
    }

    fn limits_um(&self) -> [AxisLimits; 2] {
        self.config.limits_um
    }

    /// The lower of the two bays' velocity parameters (read at connect or last set); the
    /// MLS203 data sheet's 250 mm/s and 2000 mm/s² where a bay's value is unusable.
    fn kinematics(&self) -> AxisKinematics {
        let lowest = |f: fn(&VelParams) -> f64, datasheet: f64| {
            let v = self.velocity.iter().map(f).fold(f64::INFINITY, f64::min);
            if v.is_finite() && v > 0.0 {
                v
            } else {
                datasheet
            }
        };
        AxisKinematics {
            vmax_um_s: lowest(
                |p| units::mm_s_from_velocity(p.max_velocity) * 1000.0,
                MLS203_VMAX_MM_S * 1000.0,
            ),
            accel_um_s2: lowest(
                |p| units::mm_s2_from_accel(p.acceleration) * 1000.0,
                MLS203_ACCEL_MM_S2 * 1000.0,
            ),
        }
    }

    /// Soft limits first, then status updates on and MOVE_ABSOLUTE on both bays; returns at
    /// once, both MOVE_COMPLETED pending. [`DeviceError::Busy`] while a motion still runs.
    fn start_move_to_um(&mut self, target_um: [f64; 2]) -> Result<(), DeviceError> {
        const OP: &str = "absolute move";
        check_soft_limits(&self.name, OP, target_um, self.config.limits_um)?;
        let counts = self.counts(OP, target_um)?;
        self.ensure_idle(OP)?;
        let start = self.position_um()?;
        let timeout = self.move_timeout(start, target_um);
        self.start_motion(counts.map(|c| Motion::Absolute(c.0)), timeout, OP)
    }

    /// Reads until both bays sent MOVE_COMPLETED (keep-alive meanwhile), the deadline, or Stop
    /// (MOVE_STOP immediate, wait for MOVE_STOPPED, then [`DeviceError::Cancelled`]).
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        self.wait_motion(cancel)
    }

    /// MOVE_STOP immediate on both bays and wait for MOVE_STOPPED; ends a pending motion.
    fn halt(&mut self) -> Result<(), DeviceError> {
        self.stop(StopMode::Immediate)
    }
}
