//! Simulated Sutter MPC-385 XYZ manipulator on an MPC-200 controller (seed 001 Table 1,
//! items 7–8; PROTOCOLS.md "Sutter MPC-200").

use crate::devices::kinematics::Segment;
use super::world::{SimWorld, positive};
use crate::devices::limits::check_soft_limits;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, Manipulator, MoveSpeed};
use crate::devices::drivers::sutter_mpc200::kinematics::{
    STRAIGHT_LINE_MAX_V, quantize_um, straight_line_speed_um_s,
};
use crate::tasks::Cancel;
use std::sync::Arc;

const NAME: &str = "MPC-385 (simulated)";

/// The simulated MPC-385. Moves run at constant speed (the controller's ramps are short
/// against the ~4.65 mm/s top speed and are not modelled):
/// - [`MoveSpeed::Fast`]: each axis independently at the configured fast speed, so a diagonal
///   move is not a straight line and the axes arrive at different times (MPC-200 `4D`);
/// - [`MoveSpeed::StraightLine`]: the longest axis at (v+1)·81.25 µm/s, the others
///   proportionally, all arriving together (MPC-200 `53 V`).
///
/// Targets are rounded to 1/16 µm; like the MPC-200, a move whose every axis differs from the
/// current position by less than 16 microsteps (1 µm) is ignored. Stop and
/// [`Manipulator::halt`] stop at once where the manipulator is (MPC-200 interrupt `03`).
pub struct SimManipulator {
    world: Arc<SimWorld>,
}

impl SimManipulator {
    /// The manipulator of the rig simulated by `world`.
    pub fn new(world: Arc<SimWorld>) -> Self {
        Self { world }
    }

    /// The segment for a move from `start_um` to `target_um`, or an error naming the setting.
    fn plan(
        &self,
        start_um: [f64; 3],
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<Segment<3>, DeviceError> {
        const OP: &str = "move_to_um";
        let now = self.world.clock().now();
        match speed {
            MoveSpeed::Fast => {
                let fast = self.world.config().manipulator_fast_um_s;
                let fast = positive(NAME, OP, "manipulator_fast_um_s", fast)?;
                Ok(Segment::independent(
                    now,
                    start_um,
                    target_um,
                    fast,
                    f64::INFINITY,
                ))
            }
            MoveSpeed::StraightLine { v } if v <= STRAIGHT_LINE_MAX_V => {
                Ok(Segment::straight_line(
                    now,
                    start_um,
                    target_um,
                    straight_line_speed_um_s(v),
                    f64::INFINITY,
                ))
            }
            MoveSpeed::StraightLine { v } => Err(DeviceError::InvalidArgument {
                device: NAME.to_string(),
                operation: OP,
                reason: format!("straight-line velocity {v} is outside 0..={STRAIGHT_LINE_MAX_V}"),
            }),
        }
    }

    fn stop_now(&self) {
        let now = self.world.clock().now();
        let stopped = self.world.manipulator_segment().stopped_at(now);
        self.world.set_manipulator_segment(stopped);
    }
}

impl Manipulator for SimManipulator {
    fn name(&self) -> &str {
        NAME
    }

    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        Ok(self.world.manipulator_position_um())
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        self.world.config().manipulator_limits_um
    }

    fn kinematics(&self) -> AxisKinematics {
        AxisKinematics {
            vmax_um_s: self.world.config().manipulator_fast_um_s,
            accel_um_s2: f64::INFINITY,
        }
    }

    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        Ok(self.world.manipulator_is_moving())
    }

    /// Checks soft limits (on the microstep-rounded target) and the speed before anything
    /// changes, then moves, checking `cancel` at least every 5 ms of rig time.
    fn move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        if cancel.is_cancelled() {
            let target_um = target_um.map(quantize_um);
            check_soft_limits(NAME, "move_to_um", target_um, self.limits_um())?;
            self.plan(target_um, target_um, speed)?;
            return Err(DeviceError::cancelled(NAME, "move_to_um"));
        }
        self.start_move_to_um(target_um, speed)?;
        self.wait_for_move(cancel)
    }

    /// Checks soft limits and the speed, then installs the move's segment (a move below the
    /// 1 µm resolution is ignored, as by the MPC-200).
    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), DeviceError> {
        let target_um = target_um.map(quantize_um);
        check_soft_limits(NAME, "move_to_um", target_um, self.limits_um())?;
        let start_um = self.world.manipulator_position_um();
        let segment = self.plan(start_um, target_um, speed)?;
        let below_resolution = (0..3).all(|i| (target_um[i] - start_um[i]).abs() < 1.0);
        if !below_resolution {
            self.world.set_manipulator_segment(segment);
        }
        Ok(())
    }

    /// Sleeps the rig clock in steps of at most 5 ms until the segment ends; on Stop, stops at
    /// once where the manipulator is and returns [`DeviceError::Cancelled`].
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let end = self.world.manipulator_segment().end();
        if self.world.wait_until(end, cancel) {
            return Ok(());
        }
        self.stop_now();
        Err(DeviceError::cancelled(NAME, "move_to_um"))
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        self.stop_now();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::devices::world::testing::StopAt;
    use crate::sim::devices::{SimRig, SimRigConfig};
    use crate::tasks::StopSignal;
    use std::time::Duration;

    /// Rig time taken by one move from the standby point, and the rig afterwards.
    fn timed(target_um: [f64; 3], speed: MoveSpeed) -> (f64, SimRig) {
        let mut rig = SimRig::virtual_time(SimRigConfig::default());
        let t0 = rig.world.clock().now();
        rig.manipulator
            .move_to_um(target_um, speed, &Cancel::never())
            .unwrap();
        let t = (rig.world.clock().now() - t0).as_secs_f64();
        (t, rig)
    }

    #[test]
    fn fast_move_of_one_mm_takes_about_215_ms() {
        let (t, mut rig) = timed([11_500.0, 12_500.0, 12_000.0], MoveSpeed::Fast);
        assert!(
            (t - 1000.0 / 4650.0).abs() < 2e-9 && (t - 0.215).abs() < 1e-3,
            "{t}"
        );
        let p = rig.manipulator.position_um().unwrap();
        assert_eq!(p, [11_500.0, 12_500.0, 12_000.0]);
    }

    #[test]
    fn fast_move_axes_run_independently() {
        let (t, _) = timed([11_500.0, 14_500.0, 12_000.0], MoveSpeed::Fast);
        assert!((t - 2000.0 / 4650.0).abs() < 2e-9, "{t}");
    }

    #[test]
    fn straight_line_speed_follows_the_mpc200_formula() {
        assert_eq!(straight_line_speed_um_s(0), 81.25);
        assert_eq!(straight_line_speed_um_s(15), 1300.0);
        let (t0, _) = timed(
            [11_500.0, 12_500.0, 12_000.0],
            MoveSpeed::StraightLine { v: 0 },
        );
        assert!((t0 - 1000.0 / 81.25).abs() < 2e-9, "{t0}");
        let diagonal = [11_500.0, 12_000.0, 12_000.0];
        let (t15, _) = timed(diagonal, MoveSpeed::StraightLine { v: 15 });
        assert!((t15 - 1000.0 / 1300.0).abs() < 2e-9, "{t15}");
    }

    #[test]
    fn invalid_velocity_and_soft_limits_are_rejected_before_moving() {
        let mut rig = SimRig::virtual_time(SimRigConfig::default());
        let c = Cancel::never();
        let e = rig
            .manipulator
            .move_to_um([0.0; 3], MoveSpeed::StraightLine { v: 16 }, &c)
            .unwrap_err();
        assert!(matches!(e, DeviceError::InvalidArgument { .. }), "{e}");
        let e = rig
            .manipulator
            .move_to_um([0.0, 0.0, 25_001.0], MoveSpeed::Fast, &c)
            .unwrap_err();
        assert!(matches!(e, DeviceError::SoftLimit { axis: 'Z', .. }), "{e}");
        assert_eq!(rig.world.clock().now(), Duration::ZERO);
        assert_eq!(rig.world.needle_tip_rel_axis_um(), [-2000.0, 0.0, 2000.0]);
    }

    #[test]
    fn targets_round_to_microsteps_and_sub_micron_moves_are_ignored() {
        let (_, mut rig) = timed([11_500.03, 12_500.0, 12_000.0], MoveSpeed::Fast);
        assert_eq!(rig.manipulator.position_um().unwrap()[0], 11_500.0);
        let now = rig.world.clock().now();
        rig.manipulator
            .move_to_um(
                [11_500.9, 12_500.0, 12_000.0],
                MoveSpeed::Fast,
                &Cancel::never(),
            )
            .unwrap();
        assert_eq!(rig.world.clock().now(), now);
        assert_eq!(rig.manipulator.position_um().unwrap()[0], 11_500.0);
    }

    #[test]
    fn stop_mid_move_leaves_the_manipulator_where_it_is() {
        let stop = StopSignal::new();
        let clock = Arc::new(StopAt::new(&stop, Duration::from_millis(100)));
        let mut rig = SimRig::new(clock, SimRigConfig::default());
        let target = [11_500.0, 12_500.0, 12_000.0];
        let e = rig
            .manipulator
            .move_to_um(target, MoveSpeed::Fast, &stop.token())
            .unwrap_err();
        assert!(matches!(e, DeviceError::Cancelled { .. }), "{e}");
        assert_eq!(rig.world.clock().now(), Duration::from_millis(100));
        assert!(!rig.world.manipulator_is_moving());
        assert_eq!(rig.manipulator.position_um().unwrap()[0], 10_965.0);
        rig.manipulator.halt().unwrap();
        assert_eq!(rig.manipulator.position_um().unwrap()[0], 10_965.0);
    }
}
