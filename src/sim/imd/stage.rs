//! The simulated IMD stage as a [`crate::devices::Manipulator`]: trapezoidal moves on each axis, targets rounded
//! to whole steps of 0.924 µm (seed 000 IV-A), soft limits checked before anything moves. Its
//! coordinates are the steps it was sent (the MM-500 cannot report positions, seed 000 II-A);
//! where that puts the holder on the table is for the context cameras to find out.

use super::world::ImdWorld;
use crate::devices::clock::Clock;
use crate::devices::kinematics::Segment;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, MoveSpeed};
use crate::sim::devices::mover::{AxesHost, MoveModel, SimMover};
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "IMD stage (simulated)";

/// The stage that carries the sample holder on the simulated IMD rig: the shared [`SimMover`]
/// with this stage's model. Every axis runs its own trapezoid at the configured speed and
/// acceleration (the requested [`MoveSpeed`] is ignored: the stage has one speed); targets
/// are rounded to whole steps of 0.924 µm.
pub type SimImdStage = SimMover<ImdStageModel>;

/// The IMD stage's move model, from the world's stage configuration.
pub struct ImdStageModel {
    world: Arc<ImdWorld>,
}

impl SimMover<ImdStageModel> {
    /// The stage of the rig simulated by `world`.
    pub fn new(world: Arc<ImdWorld>) -> Self {
        let host: Arc<dyn AxesHost> = world.clone();
        SimMover::with_model(host, ImdStageModel { world })
    }
}

impl AxesHost for ImdWorld {
    fn clock(&self) -> &Arc<dyn Clock> {
        ImdWorld::clock(self)
    }
    fn segment(&self) -> Segment<3> {
        self.stage_segment()
    }
    fn set_segment(&self, segment: Segment<3>) {
        self.set_stage_segment(segment);
    }
}

impl MoveModel for ImdStageModel {
    fn name(&self) -> &'static str {
        NAME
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

    fn quantize(&self, p: [f64; 3]) -> [f64; 3] {
        let step = self.world.stage_config().step_um;
        p.map(|x| (x / step).round() * step)
    }

    fn plan(
        &self,
        now: Duration,
        start: [f64; 3],
        target: [f64; 3],
        _speed: MoveSpeed,
    ) -> Result<Segment<3>, DeviceError> {
        let c = self.world.stage_config();
        Ok(Segment::independent(
            now,
            start,
            target,
            c.vmax_um_s,
            c.accel_um_s2,
        ))
    }

    fn ignores(&self, _start: [f64; 3], _target: [f64; 3]) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Manipulator;
    use crate::devices::clock::VirtualClock;
    use crate::sim::imd::ImdScene;
    use crate::sim::imd::world::ImdStageConfig;
    use crate::tasks::Cancel;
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
