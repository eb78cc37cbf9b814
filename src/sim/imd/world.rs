//! The simulated IMD rig's state on the rig clock: where the stage is at any rig time, and
//! therefore where the holder and the stage markers are in the table frame (the ground truth
//! every IMD test compares against).

use super::pipette::{Delivery, PipetteMount};
use super::scene::ImdScene;
use crate::devices::AxisLimits;
use crate::devices::clock::Clock;
use crate::devices::kinematics::Segment;
use crate::sim::devices::world::wait_on_clock;
use crate::tasks::Cancel;
use nalgebra::Vector3;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Kinematics of the simulated 3-axis stage that carries the sample holder. It stands in for
/// seed 000's RWD MM-500, whose RS-422 protocol is not public (PROTOCOLS.md): step size from
/// seed 000 IV-A, speed, acceleration and travel chosen for a motorised micromanipulator.
#[derive(Clone, Debug, PartialEq)]
pub struct ImdStageConfig {
    /// Size of one step in µm (seed 000 IV-A: 0.924 µm).
    pub step_um: f64,
    /// Top speed per axis in µm/s.
    pub vmax_um_s: f64,
    /// Acceleration per axis in µm/s².
    pub accel_um_s2: f64,
    /// Soft limits of X, Y, Z in stage µm (the stage's own coordinates, 0 at power-on).
    pub limits_um: [AxisLimits; 3],
}

impl Default for ImdStageConfig {
    fn default() -> Self {
        Self {
            step_um: 0.924,
            vmax_um_s: 2_500.0,
            accel_um_s2: 10_000.0,
            limits_um: [
                AxisLimits::new(-25_000.0, 25_000.0),
                AxisLimits::new(-25_000.0, 25_000.0),
                AxisLimits::new(-5_000.0, 5_000.0),
            ],
        }
    }
}

/// The IMD rig's shared state: the scene, the clock, the stage's current move, the pipette on
/// the nano injector's manipulator and its current move, and the devices delivered so far.
pub struct ImdWorld {
    clock: Arc<dyn Clock>,
    scene: ImdScene,
    stage_config: ImdStageConfig,
    stage: Mutex<Segment<3>>,
    pipette: PipetteMount,
    pipette_axes: Mutex<Segment<3>>,
    deliveries: Mutex<Vec<Delivery>>,
}

impl ImdWorld {
    /// A world with the stage at rest at stage coordinates 0 and the default pipette.
    pub fn new(clock: Arc<dyn Clock>, scene: ImdScene, stage_config: ImdStageConfig) -> Arc<Self> {
        Self::with_pipette(clock, scene, stage_config, PipetteMount::default())
    }

    /// A world with the stage and the pipette's manipulator at rest at their coordinates 0.
    pub fn with_pipette(
        clock: Arc<dyn Clock>,
        scene: ImdScene,
        stage_config: ImdStageConfig,
        pipette: PipetteMount,
    ) -> Arc<Self> {
        let now = clock.now();
        Arc::new(Self {
            clock,
            scene,
            stage_config,
            stage: Mutex::new(Segment::at_rest(now, [0.0; 3])),
            pipette,
            pipette_axes: Mutex::new(Segment::at_rest(now, [0.0; 3])),
            deliveries: Mutex::new(Vec::new()),
        })
    }

    /// The pipette as mounted (truth).
    pub fn pipette(&self) -> &PipetteMount {
        &self.pipette
    }

    /// The pipette manipulator's current move.
    pub fn pipette_segment(&self) -> Segment<3> {
        *self.pipette_axes.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Replace the pipette manipulator's move.
    pub fn set_pipette_segment(&self, segment: Segment<3>) {
        *self.pipette_axes.lock().unwrap_or_else(|p| p.into_inner()) = segment;
    }

    /// The pipette's tip in the table frame, mm, at rig time `t` (truth).
    pub fn pipette_tip_mm_at(&self, t: Duration) -> Vector3<f64> {
        self.pipette.tip_mm(self.pipette_segment().position_at(t))
    }

    /// Record a device the nano injector delivered.
    pub fn log_delivery(&self, delivery: Delivery) {
        self.deliveries
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(delivery);
    }

    /// The devices delivered so far (truth, for judging a run).
    pub fn deliveries(&self) -> Vec<Delivery> {
        self.deliveries
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// The rig clock.
    pub fn clock(&self) -> &Arc<dyn Clock> {
        &self.clock
    }

    /// The scene (truth).
    pub fn scene(&self) -> &ImdScene {
        &self.scene
    }

    /// The stage kinematics.
    pub fn stage_config(&self) -> &ImdStageConfig {
        &self.stage_config
    }

    /// The stage's current move.
    pub fn stage_segment(&self) -> Segment<3> {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Replace the stage's move.
    pub fn set_stage_segment(&self, segment: Segment<3>) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = segment;
    }

    /// Stage coordinates in µm at rig time `t`.
    pub fn stage_um_at(&self, t: Duration) -> [f64; 3] {
        self.stage_segment().position_at(t)
    }

    /// The stage origin (holder centre) in the table frame, mm, at rig time `t` (truth).
    pub fn stage_origin_mm_at(&self, t: Duration) -> Vector3<f64> {
        self.scene.stage.table_from_stage_mm(self.stage_um_at(t))
    }

    /// Stage speed in mm/s at rig time `t` (drives the HD camera's jitter).
    pub fn stage_speed_mm_s_at(&self, t: Duration) -> f64 {
        let v = self.stage_segment().velocity_at(t);
        Vector3::from(v).norm() * 1e-3
    }

    /// True while the stage moves at rig time `t`.
    pub fn stage_is_moving_at(&self, t: Duration) -> bool {
        self.stage_segment().is_moving_at(t)
    }

    /// Wait on the rig clock until `until`, in steps of at most 5 ms, checking `cancel`. False
    /// when cancelled first.
    pub fn wait_until(&self, until: Duration, cancel: &Cancel) -> bool {
        wait_on_clock(self.clock.as_ref(), until, cancel)
    }
}
