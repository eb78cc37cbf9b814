//! The micromanipulator carrying the nano injector on the simulated IMD rig (seed 000 II-A: the
//! second RWD MM-500) as a [`crate::devices::Manipulator`]: the same three-axis mover as the
//! holder stage (0.924 µm steps, trapezoidal moves), its axes the table's, its motion the
//! world's pipette segment.

use crate::devices::clock::Clock;
use crate::devices::kinematics::Segment;
use crate::devices::{AxisKinematics, AxisLimits, DeviceError, MoveSpeed};
use crate::sim::devices::mover::{AxesHost, MoveModel, SimMover};
use crate::sim::imd::world::ImdWorld;
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "injector manipulator (simulated)";

/// The injector's manipulator: the shared [`SimMover`] with [`PipetteAxesModel`].
pub type SimPipetteManipulator = SimMover<PipetteAxesModel>;

/// Where the injector manipulator's motion lives in the world.
struct PipetteAxes(Arc<ImdWorld>);

impl AxesHost for PipetteAxes {
    fn clock(&self) -> &Arc<dyn Clock> {
        self.0.clock()
    }
    fn segment(&self) -> Segment<3> {
        self.0.pipette_segment()
    }
    fn set_segment(&self, segment: Segment<3>) {
        self.0.set_pipette_segment(segment);
    }
}

/// The injector manipulator's move model: the stage's step, speed and acceleration (the same
/// MM-500), ±25 mm travel on every axis.
pub struct PipetteAxesModel {
    world: Arc<ImdWorld>,
}

impl SimMover<PipetteAxesModel> {
    /// The injector manipulator of the rig simulated by `world`.
    pub fn new(world: Arc<ImdWorld>) -> Self {
        let host: Arc<dyn AxesHost> = Arc::new(PipetteAxes(world.clone()));
        SimMover::with_model(host, PipetteAxesModel { world })
    }
}

impl MoveModel for PipetteAxesModel {
    fn name(&self) -> &'static str {
        NAME
    }

    fn limits_um(&self) -> [AxisLimits; 3] {
        [AxisLimits::new(-25_000.0, 25_000.0); 3]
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
