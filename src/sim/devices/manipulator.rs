//! Simulated Sutter MPC-385 XYZ manipulator on an MPC-200 controller (seed 001 Table 1,
//! items 7–8; PROTOCOLS.md "Sutter MPC-200").

use super::mover::{AxesHost, MoveModel, SimMover};
use super::world::{SimWorld, positive};
use crate::devices::clock::Clock;
use crate::devices::drivers::sutter_mpc200::kinematics::{
    STRAIGHT_LINE_MAX_V, quantize_um, straight_line_speed_um_s,
};
use crate::devices::kinematics::Segment;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, MoveSpeed};
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "MPC-385 (simulated)";

/// The simulated MPC-385: the shared [`SimMover`] with the MPC-200's move model. Moves run at
/// constant speed (the controller's ramps are short against the ~4.65 mm/s top speed and are
/// not modelled):
/// - [`MoveSpeed::Fast`]: each axis independently at the configured fast speed, so a diagonal
///   move is not a straight line and the axes arrive at different times (MPC-200 `4D`);
/// - [`MoveSpeed::StraightLine`]: the longest axis at (v+1)·81.25 µm/s, the others
///   proportionally, all arriving together (MPC-200 `53 V`).
///
/// Targets are rounded to 1/16 µm; like the MPC-200, a move whose every axis differs from the
/// current position by less than 16 microsteps (1 µm) is ignored. Stop and
/// [`crate::devices::Manipulator::halt`] stop at once where the manipulator is (MPC-200
/// interrupt `03`).
pub type SimManipulator = SimMover<Mpc385>;

/// The MPC-385's move model, with its speeds and travel from the world's configuration.
pub struct Mpc385 {
    world: Arc<SimWorld>,
}

impl SimMover<Mpc385> {
    /// The manipulator of the rig simulated by `world`.
    pub fn new(world: Arc<SimWorld>) -> Self {
        let host: Arc<dyn AxesHost> = world.clone();
        SimMover::with_model(host, Mpc385 { world })
    }
}

impl AxesHost for SimWorld {
    fn clock(&self) -> &Arc<dyn Clock> {
        SimWorld::clock(self)
    }
    fn segment(&self) -> Segment<3> {
        self.manipulator_segment()
    }
    fn set_segment(&self, segment: Segment<3>) {
        self.set_manipulator_segment(segment);
    }
}

impl MoveModel for Mpc385 {
    fn name(&self) -> &'static str {
        NAME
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

    fn quantize(&self, p: [f64; 3]) -> [f64; 3] {
        p.map(quantize_um)
    }

    fn plan(
        &self,
        now: Duration,
        start_um: [f64; 3],
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<Segment<3>, DeviceError> {
        const OP: &str = "move_to_um";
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

    fn ignores(&self, start: [f64; 3], target: [f64; 3]) -> bool {
        (0..3).all(|i| (target[i] - start[i]).abs() < 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Manipulator;
    use crate::sim::devices::world::testing::StopAt;
    use crate::sim::devices::{SimRig, SimRigConfig};
    use crate::tasks::Cancel;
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
