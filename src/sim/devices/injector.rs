//! Simulated Drummond Nanoject III microinjector (seed 001 Table 1, item 5).
//!
//! The Nanoject III has no public command set (PROTOCOLS.md): volume and rate are set on the
//! device and an injection is triggered. Range of settings: no data sheet giving the Nanoject
//! III's programmable volume and rate ranges was found (searched the reference docs and pages
//! corpora). The default accepted ranges in [`SimRigConfig`](super::SimRigConfig), 0.5–100 nL
//! per injection at 1–50 nL/s, are deliberately conservative: they cover the settings found in
//! published methods that name the Nanoject III (1–5 nL/s; 20–30 nL per pulse) and the 1–5 nL
//! doses of zebrafish embryo injection, and every rig setting must be checked against the real
//! device's manual before use.

use super::pulse_log::{Pulse, PulseLog};
use super::world::{InjectionRecord, SimWorld};
use crate::devices::{DeviceError, Injector, InjectorSettings};
use crate::tasks::Cancel;
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "Nanoject III (simulated)";

/// The simulated Nanoject III. An injection takes volume/rate of rig time; Stop during it
/// returns [`DeviceError::Cancelled`] and logs nothing, so the injection log (like the journal)
/// holds only completed injections.
pub struct SimInjector {
    world: Arc<SimWorld>,
    settings: InjectorSettings,
}

impl SimInjector {
    /// The injector of the rig simulated by `world`, with the configured start-up settings.
    pub fn new(world: Arc<SimWorld>) -> Self {
        let settings = world.config().injector_settings();
        Self { world, settings }
    }

    /// `settings` checked against the configured ranges (both values > 0 and finite).
    fn check(&self, operation: &'static str, s: InjectorSettings) -> Result<(), DeviceError> {
        let cfg = self.world.config();
        let checks = [
            ("volume", s.volume_nl, cfg.injector_volume_range_nl, "nL"),
            (
                "rate",
                s.rate_nl_per_s,
                cfg.injector_rate_range_nl_per_s,
                "nL/s",
            ),
        ];
        for (what, value, [min, max], unit) in checks {
            if !(value > 0.0 && value.is_finite() && value >= min && value <= max) {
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

impl Injector for SimInjector {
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

    /// Waits volume/rate of rig time, checking `cancel` at least every 5 ms, then logs an
    /// [`InjectionRecord`] with the stage and needle positions at completion.
    fn inject(&mut self, cancel: &Cancel) -> Result<f64, DeviceError> {
        const OP: &str = "inject";
        let s = self.settings;
        self.check(OP, s)?;
        let duration = Duration::try_from_secs_f64(s.volume_nl / s.rate_nl_per_s).map_err(|e| {
            DeviceError::InvalidArgument {
                device: NAME.to_string(),
                operation: OP,
                reason: format!("injection time volume/rate: {e}"),
            }
        })?;
        if cancel.is_cancelled() {
            return Err(DeviceError::cancelled(NAME, OP));
        }
        if let Some(log) = &self.world.config().pulse_log {
            let pulse = Pulse {
                stage_um: self.world.stage_position_um(),
                needle_tip_rel_axis_um: self.world.needle_tip_rel_axis_um(),
                volume_nl: s.volume_nl,
            };
            PulseLog::new(log)
                .record(&pulse)
                .map_err(|e| DeviceError::Failed {
                    device: NAME.to_string(),
                    operation: OP,
                    reason: format!("cannot record the trigger pulse in {}: {e}", log.display()),
                })?;
        }
        let end = self.world.clock().now().saturating_add(duration);
        if !self.world.wait_until(end, cancel) {
            return Err(DeviceError::cancelled(NAME, OP));
        }
        self.world.log_injection(InjectionRecord {
            t: self.world.clock().now(),
            stage_um: self.world.stage_position_um(),
            needle_tip_rel_axis_um: self.world.needle_tip_rel_axis_um(),
            volume_nl: s.volume_nl,
        });
        Ok(s.volume_nl)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::devices::world::testing::StopAt;
    use crate::sim::devices::{SimRig, SimRigConfig};
    use crate::tasks::StopSignal;

    fn settings(volume_nl: f64, rate_nl_per_s: f64) -> InjectorSettings {
        InjectorSettings {
            volume_nl,
            rate_nl_per_s,
        }
    }

    #[test]
    fn injection_takes_volume_over_rate_and_is_logged() {
        let mut rig = SimRig::virtual_time(SimRigConfig::mid_travel());
        rig.injector.set_settings(settings(4.6, 2.3)).unwrap();
        assert_eq!(rig.injector.inject(&Cancel::never()).unwrap(), 4.6);
        let t = rig.world.clock().now().as_secs_f64();
        assert!((t - 2.0).abs() < 2e-9, "{t}");
        let log = rig.world.injections();
        assert_eq!(log.len(), 1);
        assert_eq!(log[0].volume_nl, 4.6);
        assert_eq!(log[0].t, rig.world.clock().now());
        assert_eq!(log[0].stage_um, [55_000.0, 37_500.0]);
        assert_eq!(log[0].needle_tip_rel_axis_um, [-2000.0, 0.0, 2000.0]);
    }

    #[test]
    fn invalid_settings_are_rejected_and_kept_unchanged() {
        let mut rig = SimRig::virtual_time(SimRigConfig::mid_travel());
        let before = rig.injector.settings();
        for bad in [
            settings(0.0, 5.0),
            settings(-1.0, 5.0),
            settings(f64::NAN, 5.0),
            settings(101.0, 5.0),
            settings(2.0, 0.0),
            settings(2.0, 51.0),
            settings(2.0, f64::INFINITY),
        ] {
            let e = rig.injector.set_settings(bad).unwrap_err();
            assert!(matches!(e, DeviceError::InvalidArgument { .. }), "{e}");
        }
        assert_eq!(rig.injector.settings(), before);
    }

    #[test]
    fn stopped_injection_is_cancelled_and_not_logged() {
        let stop = StopSignal::new();
        let clock = Arc::new(StopAt::new(&stop, Duration::from_millis(100)));
        let mut rig = SimRig::new(clock, SimRigConfig::mid_travel());
        let e = rig.injector.inject(&stop.token()).unwrap_err();
        assert!(matches!(e, DeviceError::Cancelled { .. }), "{e}");
        assert_eq!(rig.world.clock().now(), Duration::from_millis(100));
        assert!(rig.world.injections().is_empty());
    }
}
