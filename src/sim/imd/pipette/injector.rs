//! The simulated nano injector (seed 000 II-A: an RWD R-480 Nano Injector; IV-B, Fig. 7): a
//! silver wire driven down the pipette's bore pushes the loaded device out of the tip, then
//! retracts. Through the [`Injector`] role its programmed volume is the wire's displacement.
//! The R-480's command set and ranges are not public: the accepted ranges here (1–500 nL at
//! 1–200 nL/s) are chosen, to be checked against the device's manual before a real rig uses it.

use super::gel::{indentation_um, over_gel};
use crate::devices::{DeviceError, Injector, InjectorSettings};
use crate::sim::imd::stereoscope::SampleHolder;
use crate::sim::imd::world::ImdWorld;
use crate::tasks::Cancel;
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "nano injector (simulated)";
const VOLUME_RANGE_NL: [f64; 2] = [1.0, 500.0];
const RATE_RANGE_NL_S: [f64; 2] = [1.0, 200.0];

/// One actuation of the nano injector, as the world saw it (truth, for judging a run).
#[derive(Clone, Debug, PartialEq)]
pub struct Delivery {
    /// Rig time the wire was fully advanced.
    pub t: Duration,
    /// The tip in the table frame then, mm.
    pub tip_mm: [f64; 3],
    /// The tip relative to the holder's top-face centre then, mm (table axes).
    pub tip_from_holder_mm: [f64; 3],
    /// True when a device was in the pipette and left it.
    pub device_released: bool,
    /// True when the tip was over the gel and below its surface: the device is in the gel.
    pub into_gel: bool,
    /// How far below the gel's surface the tip was, µm.
    pub depth_um: f64,
}

/// The simulated nano injector, loaded with one device (seed 000 IV-B: two MOTEs alternated and
/// reused, loaded by hand).
pub struct SimNanoInjector {
    world: Arc<ImdWorld>,
    holder: SampleHolder,
    settings: InjectorSettings,
    loaded: bool,
}

impl SimNanoInjector {
    /// The injector of `world`, whose gel is that of `holder`, loaded with a device; 50 nL at
    /// 50 nL/s (one second of wire travel).
    pub fn new(world: Arc<ImdWorld>, holder: SampleHolder) -> Self {
        Self {
            world,
            holder,
            settings: InjectorSettings {
                volume_nl: 50.0,
                rate_nl_per_s: 50.0,
            },
            loaded: true,
        }
    }

    /// Load the next device into the pipette (by hand, seed 000 V).
    pub fn reload(&mut self) {
        self.loaded = true;
    }

    fn check(&self, operation: &'static str, s: InjectorSettings) -> Result<(), DeviceError> {
        let checks = [
            ("volume", s.volume_nl, VOLUME_RANGE_NL, "nL"),
            ("rate", s.rate_nl_per_s, RATE_RANGE_NL_S, "nL/s"),
        ];
        for (what, value, [min, max], unit) in checks {
            if !(value.is_finite() && value >= min && value <= max) {
                return Err(DeviceError::InvalidArgument {
                    device: NAME.to_string(),
                    operation,
                    reason: format!("{what} {value} {unit} is outside [{min}, {max}] {unit}"),
                });
            }
        }
        Ok(())
    }
}

impl Injector for SimNanoInjector {
    fn name(&self) -> &str {
        NAME
    }

    fn settings(&self) -> InjectorSettings {
        self.settings
    }

    fn set_settings(&mut self, settings: InjectorSettings) -> Result<(), DeviceError> {
        self.check("set_settings", settings)?;
        self.settings = settings;
        Ok(())
    }

    /// Advances the wire over volume/rate of rig time (Stop in the middle: `Cancelled`, the
    /// device stays in the pipette, nothing is logged), then records a [`Delivery`] where the
    /// tip is.
    fn inject(&mut self, cancel: &Cancel) -> Result<f64, DeviceError> {
        const OP: &str = "inject";
        let s = self.settings;
        self.check(OP, s)?;
        let duration = Duration::from_secs_f64(s.volume_nl / s.rate_nl_per_s);
        let end = self.world.clock().now().saturating_add(duration);
        if cancel.is_cancelled() || !self.world.wait_until(end, cancel) {
            return Err(DeviceError::cancelled(NAME, OP));
        }
        let now = self.world.clock().now();
        let tip = self.world.pipette_tip_mm_at(now);
        let holder = self.world.stage_origin_mm_at(now);
        let depth_um = indentation_um(&self.holder, &holder, &tip);
        self.world.log_delivery(Delivery {
            t: now,
            tip_mm: tip.into(),
            tip_from_holder_mm: (tip - holder).into(),
            device_released: self.loaded,
            into_gel: self.loaded && depth_um > 0.0 && over_gel(&self.holder, &holder, &tip),
            depth_um,
        });
        self.loaded = false;
        Ok(s.volume_nl)
    }
}
