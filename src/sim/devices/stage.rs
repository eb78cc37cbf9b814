//! Simulated Thorlabs MLS203 XY stage on a BBD103 controller (seed 001 Table 1, items 2–3).
//! Each axis is its own BBD103 bay and runs its own trapezoidal profile at the configured
//! maximum velocity and acceleration (MLS203 data sheet: 250 mm/s, 2000 mm/s²).

use super::world::{SimWorld, positive};
use crate::devices::kinematics::Segment;
use crate::devices::limits::check_soft_limits;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, XyStage};
use crate::tasks::Cancel;
use std::sync::Arc;

const NAME: &str = "MLS203 (simulated)";

/// The simulated MLS203 stage. A move blocks for its modelled duration in rig time; Stop gives a
/// profiled stop (decelerating at the configured acceleration, like BBD103 MOVE_STOP mode 2) and
/// [`XyStage::halt`] an immediate one (MOVE_STOP mode 1).
pub struct SimXyStage {
    world: Arc<SimWorld>,
}

impl SimXyStage {
    /// The stage of the rig simulated by `world`.
    pub fn new(world: Arc<SimWorld>) -> Self {
        Self { world }
    }
}

impl XyStage for SimXyStage {
    fn name(&self) -> &str {
        NAME
    }

    fn position_um(&mut self) -> Result<[f64; 2], DeviceError> {
        Ok(self.world.stage_position_um())
    }

    fn limits_um(&self) -> [AxisLimits; 2] {
        self.world.config().stage_limits_um
    }

    fn kinematics(&self) -> AxisKinematics {
        let cfg = self.world.config();
        AxisKinematics {
            vmax_um_s: 1000.0 * cfg.stage_vmax_mm_s,
            accel_um_s2: 1000.0 * cfg.stage_accel_mm_s2,
        }
    }

    /// Checks soft limits and the configured kinematics before anything changes, then moves
    /// from rest to rest, checking `cancel` at least every 5 ms of rig time. On Stop it
    /// decelerates to rest and returns [`DeviceError::Cancelled`].
    fn move_to_um(&mut self, target_um: [f64; 2], cancel: &Cancel) -> Result<(), DeviceError> {
        if cancel.is_cancelled() {
            return Err(DeviceError::cancelled(NAME, "move_to_um"));
        }
        self.start_move_to_um(target_um)?;
        self.wait_for_move(cancel)
    }

    /// Checks soft limits and the kinematics, then installs the move's segment; the world runs
    /// it while the caller does other things on the rig clock.
    fn start_move_to_um(&mut self, target_um: [f64; 2]) -> Result<(), DeviceError> {
        const OP: &str = "start_move_to_um";
        check_soft_limits(NAME, OP, target_um, self.limits_um())?;
        let cfg = self.world.config();
        let vmax_um_s = 1000.0 * positive(NAME, OP, "stage_vmax_mm_s", cfg.stage_vmax_mm_s)?;
        let accel_um_s2 = 1000.0 * positive(NAME, OP, "stage_accel_mm_s2", cfg.stage_accel_mm_s2)?;
        let now = self.world.clock().now();
        let start_um = self.world.stage_segment().position_at(now);
        let segment = Segment::independent(now, start_um, target_um, vmax_um_s, accel_um_s2);
        self.world.set_stage_segment(segment);
        Ok(())
    }

    /// Sleeps the rig clock in steps of at most 5 ms until the segment ends; on Stop,
    /// decelerates to rest and returns [`DeviceError::Cancelled`].
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let segment = self.world.stage_segment();
        if self.world.wait_until(segment.end(), cancel) {
            return Ok(());
        }
        let halted = segment.halted_at(self.world.clock().now());
        self.world.set_stage_segment(halted);
        self.world.wait_until(halted.end(), &Cancel::never());
        Err(DeviceError::cancelled(NAME, "move_to_um"))
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        let now = self.world.clock().now();
        let stopped = self.world.stage_segment().stopped_at(now);
        self.world.set_stage_segment(stopped);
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

    /// Rig time taken by one move from the start position.
    fn move_time_s(target_um: [f64; 2]) -> f64 {
        let mut rig = SimRig::virtual_time(SimRigConfig::mid_travel());
        let t0 = rig.world.clock().now();
        rig.stage.move_to_um(target_um, &Cancel::never()).unwrap();
        assert_eq!(rig.stage.position_um().unwrap(), target_um);
        assert!(!rig.world.stage_is_moving());
        (rig.world.clock().now() - t0).as_secs_f64()
    }

    #[test]
    fn ten_mm_move_takes_the_triangular_profile_time() {
        let t = move_time_s([65_000.0, 37_500.0]);
        assert!((t - 2.0 * (10.0_f64 / 2000.0).sqrt()).abs() < 2e-9, "{t}");
    }

    #[test]
    fn fifty_mm_move_takes_the_trapezoidal_profile_time() {
        let t = move_time_s([5_000.0, 37_500.0]);
        assert!((t - (50.0 / 250.0 + 250.0 / 2000.0)).abs() < 2e-9, "{t}");
    }

    #[test]
    fn diagonal_move_takes_the_longer_axis_time() {
        let t = move_time_s([5_000.0, 47_500.0]);
        assert!((t - 0.325).abs() < 2e-9, "{t}");
    }

    #[test]
    fn soft_limit_violation_changes_nothing() {
        let mut rig = SimRig::virtual_time(SimRigConfig::mid_travel());
        let before = rig.stage.position_um().unwrap();
        let err = rig
            .stage
            .move_to_um([120_000.0, 10_000.0], &Cancel::never())
            .unwrap_err();
        assert!(
            matches!(err, DeviceError::SoftLimit { axis: 'X', .. }),
            "{err}"
        );
        assert_eq!(rig.stage.position_um().unwrap(), before);
        assert_eq!(rig.world.clock().now(), Duration::ZERO);
    }

    #[test]
    fn stop_mid_move_decelerates_to_rest_and_reports_cancelled() {
        let stop = StopSignal::new();
        let clock = Arc::new(StopAt::new(&stop, Duration::from_millis(50)));
        let mut rig = SimRig::new(clock, SimRigConfig::mid_travel());
        let err = rig
            .stage
            .move_to_um([5_000.0, 37_500.0], &stop.token())
            .unwrap_err();
        assert!(matches!(err, DeviceError::Cancelled { .. }), "{err}");
        let x = rig.stage.position_um().unwrap()[0];
        assert!(x < 55_000.0 && x > 5_000.0, "{x}");
        assert!(!rig.world.stage_is_moving());
        // Stopped at 50 ms at 100 mm/s, then 2.5 mm and 50 ms of deceleration.
        let now = rig.world.clock().now().as_secs_f64();
        assert!((now - 0.1).abs() < 2e-9, "{now}");
        assert!((x - (55_000.0 - 2_500.0 - 2_500.0)).abs() < 1e-6, "{x}");
    }

    #[test]
    fn halt_stops_at_once_where_the_stage_is() {
        let mut rig = SimRig::virtual_time(SimRigConfig::mid_travel());
        rig.stage.halt().unwrap();
        assert_eq!(rig.stage.position_um().unwrap(), [55_000.0, 37_500.0]);
        assert!(!rig.world.stage_is_moving());
    }
}
