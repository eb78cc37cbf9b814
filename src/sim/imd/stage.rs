//! The simulated IMD stage as a [`Manipulator`]: trapezoidal moves on each axis, targets rounded
//! to whole steps of 0.924 µm (seed 000 IV-A), soft limits checked before anything moves. Its
//! coordinates are the steps it was sent (the MM-500 cannot report positions, seed 000 II-A);
//! where that puts the holder on the table is for the context cameras to find out.

use super::world::ImdWorld;
use crate::devices::limits::check_soft_limits;
use crate::devices::kinematics::Segment;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use std::sync::Arc;

const NAME: &str = "IMD stage (simulated)";

/// The stage that carries the sample holder on the simulated IMD rig.
pub struct SimImdStage {
    world: Arc<ImdWorld>,
}

impl SimImdStage {
    /// The stage of the rig simulated by `world`.
    pub fn new(world: Arc<ImdWorld>) -> Self {
        Self { world }
    }

    fn quantize(&self, target_um: [f64; 3]) -> [f64; 3] {
        let step = self.world.stage_config().step_um;
        target_um.map(|x| (x / step).round() * step)
    }

    fn stop_now(&self) {
        let now = self.world.clock().now();
        let stopped = self.world.stage_segment().stopped_at(now);
        self.world.set_stage_segment(stopped);
    }
}

impl Manipulator for SimImdStage {
    fn name(&self) -> &str {
        NAME
    }

    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        Ok(self.world.stage_um_at(self.world.clock().now()))
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        self.world.stage_config().limits_um
    }

    fn kinematics(&self) -> AxisKinematics {
        let c = self.world.stage_config();
        AxisKinematics {
            vmax_um_s: c.vmax_um_s,
            accel_um_s2: c.accel_um_s2,
        }
    }

    fn move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        if cancel.is_cancelled() {
            check_soft_limits(
                NAME,
                "move_to_um",
                self.quantize(target_um),
                self.limits_um(),
            )?;
            return Err(DeviceError::cancelled(NAME, "move_to_um"));
        }
        self.start_move_to_um(target_um, speed)?;
        self.wait_for_move(cancel)
    }

    /// Every axis runs its own trapezoid at the configured speed and acceleration (`speed` is
    /// ignored: this stage has one speed).
    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        _speed: MoveSpeed,
    ) -> Result<(), DeviceError> {
        let target_um = self.quantize(target_um);
        check_soft_limits(NAME, "move_to_um", target_um, self.limits_um())?;
        let now = self.world.clock().now();
        let start_um = self.world.stage_um_at(now);
        let c = self.world.stage_config();
        let segment = Segment::independent(now, start_um, target_um, c.vmax_um_s, c.accel_um_s2);
        self.world.set_stage_segment(segment);
        Ok(())
    }

    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        let end = self.world.stage_segment().end();
        if self.world.wait_until(end, cancel) {
            return Ok(());
        }
        self.stop_now();
        Err(DeviceError::cancelled(NAME, "move_to_um"))
    }

    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        let now = self.world.clock().now();
        Ok(self.world.stage_is_moving_at(now))
    }

    fn halt(&mut self) -> Result<(), DeviceError> {
        self.stop_now();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::clock::VirtualClock;
    use crate::sim::imd::ImdScene;
    use crate::sim::imd::world::ImdStageConfig;
    use std::time::Duration;

    fn stage() -> (SimImdStage, Arc<ImdWorld>) {
        let clock: Arc<dyn crate::devices::clock::Clock> = Arc::new(VirtualClock::default());
        let world = ImdWorld::new(clock, ImdScene::default(), ImdStageConfig::default());
        (SimImdStage::new(world.clone()), world)
    }

    #[test]
    fn ten_mm_move_takes_the_trapezoid_time_and_lands_on_whole_steps() {
        let (mut s, world) = stage();
        s.move_to_um([10_000.0, 0.0, 0.0], MoveSpeed::Fast, &Cancel::never())
            .unwrap();
        let t = world.clock().now().as_secs_f64();
        // 0.25 s ramp up and down (2.5 mm/s at 10 mm/s²) covering 0.625 mm, 9.375 mm cruising.
        let expect = 0.5 + (10_000.0 / 0.924_f64).round() * 0.924 / 2_500.0 - 0.25;
        assert!((t - expect).abs() < 1e-6, "{t} vs {expect}");
        let p = s.position_um().unwrap();
        assert!((p[0] / 0.924 - (p[0] / 0.924).round()).abs() < 1e-9);
        assert!(!s.is_moving().unwrap());
    }

    #[test]
    fn soft_limits_refuse_before_anything_moves() {
        let (mut s, world) = stage();
        let err = s.move_to_um([0.0, 0.0, 9_000.0], MoveSpeed::Fast, &Cancel::never());
        assert!(
            matches!(err, Err(DeviceError::SoftLimit { axis: 'Z', .. })),
            "{err:?}"
        );
        assert_eq!(world.clock().now(), Duration::ZERO);
    }

    #[test]
    fn the_holder_follows_the_stage_through_its_placement_on_the_table() {
        let (mut s, world) = stage();
        let before = world.stage_origin_mm_at(world.clock().now());
        s.move_to_um([5_000.0, 0.0, 0.0], MoveSpeed::Fast, &Cancel::never())
            .unwrap();
        let after = world.stage_origin_mm_at(world.clock().now());
        let d = after - before;
        let yaw = world.scene().stage.yaw_deg.to_radians();
        assert!((d.norm() - 5.0 * 1.004).abs() < 2e-3, "{d}");
        assert!((d.y.atan2(d.x) - yaw).abs() < 1e-3);
    }

    #[test]
    fn halt_stops_where_the_stage_is() {
        let (mut s, world) = stage();
        s.start_move_to_um([10_000.0, 0.0, 0.0], MoveSpeed::Fast)
            .unwrap();
        world.clock().sleep(Duration::from_secs(1));
        assert!(s.is_moving().unwrap());
        s.halt().unwrap();
        let p = s.position_um().unwrap();
        assert!(p[0] > 1_000.0 && p[0] < 3_000.0, "{p:?}");
        assert!(!s.is_moving().unwrap());
    }
}
