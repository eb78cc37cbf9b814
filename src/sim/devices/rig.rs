//! The simulated rig of seed 001 Table 1 (MLS203 stage, MPC-385 manipulator, Nanoject III) and
//! its configuration, all sharing one [`SimWorld`].

use super::injector::SimInjector;
use super::manipulator::SimManipulator;
use super::stage::SimXyStage;
use super::world::SimWorld;
use crate::devices::drivers::sutter_mpc200::kinematics::{FAST_UM_S, TRAVEL_UM};
use crate::devices::drivers::thorlabs_apt::config::{
    MLS203_ACCEL_MM_S2, MLS203_TRAVEL_UM, MLS203_VMAX_MM_S,
};
use crate::devices::{AxisLimits, Clock, RealClock, VirtualClock};
use std::sync::Arc;

/// Configuration of the simulated rig: data-sheet kinematics and the rig's geometry. Every field
/// has a default, so a TOML file names only what it changes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SimRigConfig {
    /// MLS203 soft limits in µm: the full 110 × 75 mm travel (Thorlabs MLS203 data sheet).
    pub stage_limits_um: [AxisLimits; 2],
    /// MLS203 maximum velocity in mm/s (data sheet: 250 mm/s).
    pub stage_vmax_mm_s: f64,
    /// MLS203 acceleration in mm/s² (data sheet: 2000 mm/s²).
    pub stage_accel_mm_s2: f64,
    /// Stage position at start-up in µm (default: [`Self::dish_origin_um`], so groove M = 1, N = 1 is
    /// in view as at the start of seed 001 Fig. 6).
    pub stage_start_um: [f64; 2],
    /// Stage position in µm at which the dish reference point (the layout's well-coordinate
    /// origin) lies on the optical axis; see the convention in [`super::world`].
    pub dish_origin_um: [f64; 2],
    /// MPC-385 soft limits in µm: 25 mm per axis (MPC-200: 0..400000 microsteps, PROTOCOLS.md).
    pub manipulator_limits_um: [AxisLimits; 3],
    /// MPC-200 fast-move speed of each axis in µm/s ("about 4.65 mm/s", ACQ4's measurement,
    /// PROTOCOLS.md).
    pub manipulator_fast_um_s: f64,
    /// Manipulator position at start-up in µm (default: standby point A of seed 001, 2000 µm back
    /// from injection point B in x and z).
    pub manipulator_start_um: [f64; 3],
    /// Manipulator position in µm at which the needle tip touches the agarose surface on the
    /// optical axis (injection point B, seed 001 "Hardware system development").
    pub needle_tip_at_axis_um: [f64; 3],
    /// Nanoject III volume per injection at start-up, in nL.
    pub injector_volume_nl: f64,
    /// Nanoject III injection rate at start-up, in nL/s.
    pub injector_rate_nl_per_s: f64,
    /// Accepted volume per injection `[min, max]` in nL; see [`SimInjector`] for the source.
    pub injector_volume_range_nl: [f64; 2],
    /// Accepted injection rate `[min, max]` in nL/s; see [`SimInjector`] for the source.
    pub injector_rate_range_nl_per_s: [f64; 2],
    /// Append-only file counting every trigger pulse outside the process
    /// ([`super::pulse_log`]); none by default.
    pub pulse_log: Option<std::path::PathBuf>,
}

impl SimRigConfig {
    /// Test fixture: the default rig with the stage started in the middle of its travel, so
    /// moves of ±50 mm fit.
    #[cfg(test)]
    pub(crate) fn mid_travel() -> Self {
        Self {
            stage_start_um: [55_000.0, 37_500.0],
            ..Self::default()
        }
    }

    /// The injector's programming at start-up.
    pub fn injector_settings(&self) -> crate::devices::InjectorSettings {
        crate::devices::InjectorSettings {
            volume_nl: self.injector_volume_nl,
            rate_nl_per_s: self.injector_rate_nl_per_s,
        }
    }
}

impl Default for SimRigConfig {
    fn default() -> Self {
        let needle_tip_at_axis_um = [12_500.0, 12_500.0, 10_000.0];
        let dish_origin_um = [20_000.0, 15_000.0];
        let [bx, by, bz] = needle_tip_at_axis_um;
        Self {
            stage_limits_um: MLS203_TRAVEL_UM.map(|max| AxisLimits::new(0.0, max)),
            stage_vmax_mm_s: MLS203_VMAX_MM_S,
            stage_accel_mm_s2: MLS203_ACCEL_MM_S2,
            stage_start_um: dish_origin_um,
            dish_origin_um,
            manipulator_limits_um: [AxisLimits::new(0.0, TRAVEL_UM); 3],
            manipulator_fast_um_s: FAST_UM_S,
            manipulator_start_um: [bx - 2000.0, by, bz + 2000.0],
            needle_tip_at_axis_um,
            injector_volume_nl: 2.0,
            injector_rate_nl_per_s: 5.0,
            injector_volume_range_nl: [0.5, 100.0],
            injector_rate_range_nl_per_s: [1.0, 50.0],
            pulse_log: None,
        }
    }
}

/// The simulated rig: one shared world and the three motion/injection devices acting on it.
pub struct SimRig {
    /// The shared state the devices move and the sim camera renders.
    pub world: Arc<SimWorld>,
    /// The simulated MLS203 XY stage.
    pub stage: SimXyStage,
    /// The simulated MPC-385 manipulator.
    pub manipulator: SimManipulator,
    /// The simulated Nanoject III.
    pub injector: SimInjector,
}

impl SimRig {
    /// A rig on `clock` with `config`, at rest at the configured start positions.
    pub fn new(clock: Arc<dyn Clock>, config: SimRigConfig) -> SimRig {
        let world = SimWorld::new(clock, config);
        SimRig {
            stage: SimXyStage::new(Arc::clone(&world)),
            manipulator: SimManipulator::new(Arc::clone(&world)),
            injector: SimInjector::new(Arc::clone(&world)),
            world,
        }
    }

    /// A rig on a fresh [`VirtualClock`]: rig time advances with the modelled motion, so runs
    /// are fast and give identical rig-time figures every time.
    pub fn virtual_time(config: SimRigConfig) -> SimRig {
        Self::new(Arc::new(VirtualClock::default()), config)
    }

    /// A rig on a fresh [`RealClock`]: devices take as long as the real ones would.
    pub fn real_time(config: SimRigConfig) -> SimRig {
        Self::new(Arc::new(RealClock::default()), config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{Injector, Manipulator, MoveSpeed, XyStage};
    use crate::tasks::Cancel;

    /// A scripted run: stage moves, an approach, an injection, a retreat; returns final figures.
    fn scripted_run() -> (std::time::Duration, [f64; 2], [f64; 3]) {
        let mut rig = SimRig::virtual_time(SimRigConfig::default());
        let c = Cancel::never();
        for (i, x) in [21_234.5, 27_000.25, 33_333.3].into_iter().enumerate() {
            let y = 15_000.0 + 4000.0 * i as f64;
            rig.stage.move_to_um([x, y], &c).unwrap();
            rig.manipulator
                .move_to_um(
                    [12_500.0, 12_500.0, 10_000.0],
                    MoveSpeed::StraightLine { v: 7 },
                    &c,
                )
                .unwrap();
            rig.injector.inject(&c).unwrap();
            rig.manipulator
                .move_to_um([10_500.0, 12_500.0, 12_000.0], MoveSpeed::Fast, &c)
                .unwrap();
        }
        let stage = rig.stage.position_um().unwrap();
        let manipulator = rig.manipulator.position_um().unwrap();
        (rig.world.clock().now(), stage, manipulator)
    }

    #[test]
    fn identical_scripts_give_bit_identical_rig_time() {
        let a = scripted_run();
        let b = scripted_run();
        assert_eq!(a, b);
        assert!(a.0 > std::time::Duration::from_secs(1));
    }

    #[test]
    fn default_rig_starts_at_standby_point_over_the_first_groove() {
        let rig = SimRig::virtual_time(SimRigConfig::default());
        assert_eq!(
            rig.world.stage_position_um(),
            rig.world.config().dish_origin_um
        );
        assert_eq!(rig.world.needle_tip_rel_axis_um(), [-2000.0, 0.0, 2000.0]);
        assert!(!rig.world.stage_is_moving() && !rig.world.manipulator_is_moving());
        assert!(rig.world.clock().is_virtual());
        assert!(
            !SimRig::real_time(SimRigConfig::default())
                .world
                .clock()
                .is_virtual()
        );
    }

    #[test]
    fn partial_toml_keeps_the_other_defaults() {
        let cfg: SimRigConfig = toml::from_str("stage_vmax_mm_s = 100.0").unwrap();
        assert_eq!(cfg.stage_vmax_mm_s, 100.0);
        assert_eq!(cfg.dish_origin_um, SimRigConfig::default().dish_origin_um);
    }
}
