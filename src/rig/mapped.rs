//! [`Mapped`]: the rig file's axis mapping, signs and soft limits as a thin wrapper over any
//! stage or manipulator driver (issue 4 item 9). Rig coordinates are `rig[i] = sign_i ·
//! device[axis_i]`; every target is checked against the rig's soft limits (DESIGN.md
//! "Invariants") before the wrapped driver is asked for anything, so nothing is sent. Every
//! position the driver answers and every move it starts or ends goes to the rig's
//! [`Telemetry`], which the data display reads.

use crate::devices::limits::check_soft_limits;
use crate::devices::{
    AxisKinematics, AxisLimits, DeviceError, Manipulator, MoveSpeed, Telemetry, XyStage,
};
use crate::rig::file::RigAxis;
use crate::tasks::Cancel;
use crate::tasks::StopAware;

/// A device role `D` (`dyn XyStage` or `dyn Manipulator`) seen through the rig's `N` axes.
pub struct Mapped<D: ?Sized, const N: usize> {
    axes: [RigAxis; N],
    inner: Box<D>,
    telemetry: Telemetry,
}

impl<D: ?Sized, const N: usize> Mapped<D, N> {
    /// `inner` with `axes`; `axes` must name every device axis once (the rig-file parser
    /// checks this, so a repeated axis here is a bug).
    pub fn new(inner: Box<D>, axes: [RigAxis; N], telemetry: Telemetry) -> Self {
        let mut seen = [false; N];
        for a in &axes {
            assert!(
                a.device_axis < N && !std::mem::replace(&mut seen[a.device_axis], true),
                "bug: rig axes {axes:?} are not a permutation of the device axes"
            );
        }
        Self {
            axes,
            inner,
            telemetry,
        }
    }

    /// Rig position from a device position.
    pub fn rig_from_device(&self, device_um: [f64; N]) -> [f64; N] {
        self.axes.map(|a| a.sign * device_um[a.device_axis])
    }

    /// Device position from a rig position.
    pub fn device_from_rig(&self, rig_um: [f64; N]) -> [f64; N] {
        let mut d = [0.0; N];
        for (a, &r) in self.axes.iter().zip(rig_um.iter()) {
            d[a.device_axis] = a.sign * r;
        }
        d
    }

    /// The rig's soft limits of each rig axis.
    pub fn rig_limits_um(&self) -> [AxisLimits; N] {
        self.axes.map(|a| a.limits_um)
    }

    /// The device target of a rig target, after checking it against the rig's soft limits
    /// (nothing reaches the wrapped driver when the check fails).
    fn device_target(
        &self,
        device: &str,
        operation: &'static str,
        target_um: [f64; N],
    ) -> Result<[f64; N], DeviceError> {
        check_soft_limits(device, operation, target_um, self.rig_limits_um())?;
        Ok(self.device_from_rig(target_um))
    }

    /// The wrapped driver.
    pub fn inner_mut(&mut self) -> &mut D {
        &mut self.inner
    }

    /// A device error also goes to the telemetry's error line.
    fn reported<T>(&self, result: Result<T, DeviceError>) -> Result<T, DeviceError> {
        if let Err(e) = &result
            && !e.is_stop()
        {
            self.telemetry.error(e.to_string());
        }
        result
    }
}

impl XyStage for Mapped<dyn XyStage, 2> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn position_um(&mut self) -> Result<[f64; 2], DeviceError> {
        let d = self.inner.position_um();
        let rig = self.reported(d).map(|d| self.rig_from_device(d))?;
        self.telemetry.stage_at(rig);
        Ok(rig)
    }

    fn limits_um(&self) -> [AxisLimits; 2] {
        self.rig_limits_um()
    }

    fn kinematics(&self) -> AxisKinematics {
        self.inner.kinematics()
    }

    fn start_move_to_um(&mut self, target_um: [f64; 2]) -> Result<(), DeviceError> {
        let d = self.device_target(self.name(), "start_move_to_um", target_um)?;
        let started = self.inner.start_move_to_um(d);
        self.reported(started)?;
        self.telemetry.stage_moving_to(Some(target_um));
        Ok(())
    }

    /// A move that ended reports its target; one that was stopped reads where it halted.
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let ended = self.inner.wait_for_move(cancel);
        if ended.is_ok() {
            self.telemetry.stage_arrived();
        } else {
            self.telemetry.stage_moving_to(None);
            let _ = self.position_um();
        }
        self.reported(ended)
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        let halted = self.inner.halt();
        self.telemetry.stage_moving_to(None);
        let _ = self.position_um();
        self.reported(halted)
    }
}

impl Manipulator for Mapped<dyn Manipulator, 3> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        let d = self.inner.position_um();
        let rig = self.reported(d).map(|d| self.rig_from_device(d))?;
        self.telemetry.needle_at(rig);
        Ok(rig)
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        self.rig_limits_um()
    }

    fn kinematics(&self) -> AxisKinematics {
        self.inner.kinematics()
    }

    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), DeviceError> {
        let d = self.device_target(self.name(), "start_move_to_um", target_um)?;
        let started = self.inner.start_move_to_um(d, speed);
        self.reported(started)?;
        self.telemetry.needle_moving_to(Some(target_um));
        Ok(())
    }

    /// A move that ended reports its target; one that was stopped reads where it halted.
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let ended = self.inner.wait_for_move(cancel);
        if ended.is_ok() {
            self.telemetry.needle_arrived();
        } else {
            self.telemetry.needle_moving_to(None);
            let _ = self.position_um();
        }
        self.reported(ended)
    }

    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        let moving = self.inner.is_moving();
        self.reported(moving)
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        let halted = self.inner.halt();
        self.telemetry.needle_moving_to(None);
        let _ = self.position_um();
        self.reported(halted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A stage that records every call and sits at (100, 200).
    struct Recorder(Arc<Mutex<Vec<String>>>);
    impl XyStage for Recorder {
        fn name(&self) -> &str {
            "recorder"
        }
        fn position_um(&mut self) -> Result<[f64; 2], DeviceError> {
            self.0.lock().unwrap().push("position".into());
            Ok([100.0, 200.0])
        }
        fn limits_um(&self) -> [AxisLimits; 2] {
            [AxisLimits::new(-1e9, 1e9); 2]
        }
        fn kinematics(&self) -> AxisKinematics {
            AxisKinematics {
                vmax_um_s: 1.0,
                accel_um_s2: 1.0,
            }
        }
        fn start_move_to_um(&mut self, t: [f64; 2]) -> Result<(), DeviceError> {
            self.0.lock().unwrap().push(format!("move {t:?}"));
            Ok(())
        }
        fn wait_for_move(&mut self, _: &Cancel) -> Result<(), DeviceError> {
            Ok(())
        }
        fn halt(&mut self) -> Result<(), DeviceError> {
            Ok(())
        }
    }

    fn axis(device_axis: usize, sign: f64, min: f64, max: f64) -> RigAxis {
        RigAxis {
            device_axis,
            sign,
            limits_um: AxisLimits::new(min, max),
        }
    }

    #[test]
    fn swaps_and_flips_axes_and_refuses_targets_outside_the_rig_limits() {
        let log = Arc::new(Mutex::new(Vec::new()));
        let inner: Box<dyn XyStage> = Box::new(Recorder(Arc::clone(&log)));
        let axes = [axis(1, 1.0, 0.0, 1000.0), axis(0, -1.0, -500.0, 0.0)];
        let telemetry = Telemetry::new();
        let mut m = Mapped::new(inner, axes, telemetry.clone());
        assert_eq!(m.position_um().unwrap(), [200.0, -100.0]);
        m.move_to_um([300.0, -50.0], &Cancel::never()).unwrap();
        let e = m.move_to_um([300.0, 10.0], &Cancel::never()).unwrap_err();
        assert!(matches!(e, DeviceError::SoftLimit { axis: 'Y', .. }), "{e}");
        let e = m
            .move_to_um([f64::NAN, -1.0], &Cancel::never())
            .unwrap_err();
        assert!(matches!(e, DeviceError::SoftLimit { axis: 'X', .. }), "{e}");
        let e = m.start_move_to_um([2000.0, -1.0]).unwrap_err();
        assert!(matches!(e, DeviceError::SoftLimit { axis: 'X', .. }), "{e}");
        m.start_move_to_um([1.0, -2.0]).unwrap();
        m.wait_for_move(&Cancel::never()).unwrap();
        let moves = ["position", "move [50.0, 300.0]", "move [2.0, 1.0]"];
        assert_eq!(*log.lock().unwrap(), moves);
        assert_eq!(m.limits_um()[1], AxisLimits::new(-500.0, 0.0));
        let reported = telemetry.reports().stage.unwrap();
        assert_eq!(
            reported.position_um,
            [1.0, -2.0],
            "the move ended at its target"
        );
        assert_eq!(reported.moving_to_um, None);
    }

    #[test]
    #[should_panic(expected = "bug: rig axes")]
    fn repeated_device_axis_is_a_bug() {
        let inner: Box<dyn XyStage> = Box::new(Recorder(Arc::default()));
        let axes = [axis(0, 1.0, 0.0, 1.0), axis(0, 1.0, 0.0, 1.0)];
        let _ = Mapped::new(inner, axes, Telemetry::new());
    }
}
