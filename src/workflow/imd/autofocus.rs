//! Autofocus of the stereoscope on the sample holder (seed 000 III-B) over device roles: the
//! stage that carries the holder moves along the optical axis (its z), the stereoscope camera
//! grabs a frame once each move has ended, the focus score of eq. 4 rates it, and a search picks
//! the sharpest z; the stage ends there.

use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::focus::{
    ScanParabola, SearchError, focus_score, scan_parabola_search, ternary_search,
};
use thiserror::Error;

/// Which search maximizes S(z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FocusMethod {
    /// The ternary search of seed 000 III-B, as written.
    Ternary,
    /// A coarse scan then safeguarded parabolic refinement
    /// ([`crate::vision::focus::scan_parabola_search`]): fewer images, robust to flat tails.
    ScanParabola,
}

/// Autofocus settings (seed 000 III-B).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AutofocusSettings {
    /// The search.
    pub method: FocusMethod,
    /// The search covers the current z ± this, µm, clipped to the stage's z soft limits.
    pub half_range_um: f64,
    /// Accuracy asked for, µm: the ternary search's ε (stop when `|h − l| ≤ ε`); the
    /// scan-and-parabola search uses `0.6·ε` as its sample spacing and stop width.
    pub eps_um: f64,
}

impl Default for AutofocusSettings {
    /// Scan and parabola over ±1 mm (a 2 mm range), ε = 10 µm.
    fn default() -> Self {
        Self {
            method: FocusMethod::ScanParabola,
            half_range_um: 1000.0,
            eps_um: 10.0,
        }
    }
}

/// What an autofocus run found.
#[derive(Clone, Debug, PartialEq)]
pub struct AutofocusOutcome {
    /// The stage z the stage was left at, µm.
    pub best_z_um: f64,
    /// Frames grabbed and scored.
    pub images: usize,
    /// `(z_um, S)` in the order measured.
    pub samples: Vec<(f64, f64)>,
    /// The searched z range after clipping to the soft limits, µm.
    pub range_um: [f64; 2],
}

/// Why autofocus stopped without focusing.
#[derive(Debug, Error)]
pub enum AutofocusError {
    /// A device failed; the error names the device and the operation.
    #[error("autofocus: {0}")]
    Device(#[from] DeviceError),
    /// A grabbed frame could not be scored.
    #[error("autofocus: scoring a frame of {camera}: {source}")]
    Score {
        /// The camera that grabbed it.
        camera: String,
        /// The vision error.
        source: VisionError,
    },
    /// A frame's focus score is not a finite number.
    #[error("autofocus: the focus score of a frame of {camera} at z = {z_um:.1} µm is {score}")]
    NotFinite {
        /// The camera that grabbed it.
        camera: String,
        /// The stage z, µm.
        z_um: f64,
        /// The score.
        score: f64,
    },
    /// Stop was pressed; the stage was halted.
    #[error("autofocus stopped by the operator; {stage} halted")]
    Cancelled {
        /// The stage's name.
        stage: String,
    },
    /// The settings are unusable.
    #[error("autofocus: invalid settings {settings:?}: {reason}")]
    InvalidSettings {
        /// The settings given.
        settings: AutofocusSettings,
        /// What is wrong.
        reason: &'static str,
    },
    /// Nothing of the range lies within the stage's z soft limits.
    #[error(
        "autofocus: z {start_um:.1} µm ± {half_range_um:.1} µm lies outside the z soft limits of {stage}"
    )]
    EmptyRange {
        /// The stage's name.
        stage: String,
        /// The z autofocus started from, µm.
        start_um: f64,
        /// The half range asked for, µm.
        half_range_um: f64,
    },
}

/// Focus the stereoscope (seed 000 III-B): search the stage's current z ± `half_range_um`
/// (within its z soft limits) with `settings.method`; for each sample move z at
/// [`MoveSpeed::Fast`] with x and y unchanged, grab a frame after the move has ended, score it
/// with [`focus_score`] and report `on_sample(z, S)`; end by moving to the best z. On Stop the
/// stage is halted and the result is [`AutofocusError::Cancelled`].
pub fn autofocus(
    stage: &mut dyn Manipulator,
    camera: &mut dyn Camera,
    settings: &AutofocusSettings,
    cancel: &Cancel,
    on_sample: &mut dyn FnMut(f64, f64),
) -> Result<AutofocusOutcome, AutofocusError> {
    let ok = settings.half_range_um > 0.0
        && settings.half_range_um.is_finite()
        && settings.eps_um > 0.0
        && settings.eps_um.is_finite();
    if !ok {
        return Err(AutofocusError::InvalidSettings {
            settings: *settings,
            reason: "half range and ε must be finite and > 0",
        });
    }
    let start = stage.position_um()?;
    let limits = stage.limits_um()[2];
    let l = (start[2] - settings.half_range_um).max(limits.min_um);
    let h = (start[2] + settings.half_range_um).min(limits.max_um);
    if l.partial_cmp(&h) != Some(std::cmp::Ordering::Less) {
        return Err(AutofocusError::EmptyRange {
            stage: stage.name().to_string(),
            start_um: start[2],
            half_range_um: settings.half_range_um,
        });
    }
    let found = {
        let mut measure = |z_um: f64| -> Result<f64, AutofocusError> {
            move_z(stage, [start[0], start[1], z_um], cancel)?;
            let frame = camera.grab()?;
            let s = focus_score(&frame.image).map_err(|source| AutofocusError::Score {
                camera: camera.name().to_string(),
                source,
            })?;
            on_sample(z_um, s);
            Ok(s)
        };
        let result = match settings.method {
            FocusMethod::Ternary => ternary_search(l, h, settings.eps_um, &mut measure),
            FocusMethod::ScanParabola => {
                let scan = ScanParabola {
                    tol_um: 0.6 * settings.eps_um,
                    ..ScanParabola::default()
                };
                scan_parabola_search(l, h, &scan, &mut measure)
            }
        };
        result.map_err(|e| match e {
            SearchError::Measure { source, .. } => source,
            SearchError::NotFinite { z_um, score } => AutofocusError::NotFinite {
                camera: camera.name().to_string(),
                z_um,
                score,
            },
            SearchError::InvalidParams(_) => AutofocusError::InvalidSettings {
                settings: *settings,
                reason: "the search rejected the range",
            },
        })?
    };
    move_z(stage, [start[0], start[1], found.best_z_um], cancel)?;
    Ok(AutofocusOutcome {
        best_z_um: found.best_z_um,
        images: found.images,
        samples: found.samples,
        range_um: [l, h],
    })
}

/// One fast move; Stop (before or during it) halts the stage and becomes `Cancelled`.
fn move_z(
    stage: &mut dyn Manipulator,
    target_um: [f64; 3],
    cancel: &Cancel,
) -> Result<(), AutofocusError> {
    let result = if cancel.is_cancelled() {
        Err(DeviceError::Cancelled {
            device: stage.name().to_string(),
            operation: "autofocus",
        })
    } else {
        stage.move_to_um(target_um, MoveSpeed::Fast, cancel)
    };
    match result {
        Err(DeviceError::Cancelled { .. }) => {
            stage.halt()?;
            Err(AutofocusError::Cancelled {
                stage: stage.name().to_string(),
            })
        }
        other => Ok(other?),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{AxisLimits, Frame};
    use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};
    use crate::tasks::StopSignal;
    use std::sync::{Arc, Mutex};

    /// Shared truth of the fake rig: the stage position and what happened.
    #[derive(Default)]
    struct Rig {
        at_um: [f64; 3],
        moves: Vec<[f64; 3]>,
        halts: usize,
    }

    struct FakeStage {
        rig: Arc<Mutex<Rig>>,
        limits: [AxisLimits; 3],
        stop_after: Option<(usize, StopSignal)>,
    }

    impl Manipulator for FakeStage {
        fn name(&self) -> &str {
            "fake stage"
        }
        fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
            Ok(self.rig.lock().unwrap().at_um)
        }
        fn limits_um(&self) -> [AxisLimits; 3] {
            self.limits
        }
        fn move_to_um(
            &mut self,
            target_um: [f64; 3],
            _speed: MoveSpeed,
            cancel: &Cancel,
        ) -> Result<(), DeviceError> {
            crate::devices::limits::check_soft_limits(
                "fake stage",
                "move_to_um",
                target_um,
                self.limits,
            )?;
            let mut rig = self.rig.lock().unwrap();
            if let Some((n, stop)) = &self.stop_after
                && rig.moves.len() >= *n
            {
                stop.raise();
            }
            if cancel.is_cancelled() {
                return Err(DeviceError::Cancelled {
                    device: "fake stage".into(),
                    operation: "move_to_um",
                });
            }
            rig.at_um = target_um;
            rig.moves.push(target_um);
            Ok(())
        }
        fn halt(&mut self) -> Result<(), DeviceError> {
            self.rig.lock().unwrap().halts += 1;
            Ok(())
        }
    }

    /// Renders the holder with the simulated stereoscope at the fake stage's position: stage z
    /// `focus_um` puts the holder's top face in the focal plane.
    struct FakeCamera {
        rig: Arc<Mutex<Rig>>,
        model: StereoscopeModel,
        focus_um: f64,
        grabs: u64,
        fail: bool,
    }

    impl Camera for FakeCamera {
        fn name(&self) -> &str {
            "fake stereoscope"
        }
        fn resolution(&self) -> (u32, u32) {
            (self.model.width, self.model.height)
        }
        fn grab(&mut self) -> Result<Frame, DeviceError> {
            if self.fail {
                return Err(DeviceError::Failed {
                    device: "fake stereoscope".into(),
                    operation: "grab",
                    reason: "cable".into(),
                });
            }
            let p = self.rig.lock().unwrap().at_um;
            self.grabs += 1;
            let centre = [
                6.0 + p[0] * 1e-3,
                2.0 + p[1] * 1e-3,
                80.0 + (p[2] - self.focus_um) * 1e-3,
            ];
            let holder = SampleHolder::default();
            let image = render_stereoscope(&self.model, &holder, centre, 80.0, self.grabs)
                .map_err(|e| DeviceError::Failed {
                    device: "fake stereoscope".into(),
                    operation: "grab",
                    reason: e.to_string(),
                })?;
            Ok(Frame {
                image,
                timestamp_ms: self.grabs as f64,
            })
        }
    }

    fn rig(focus_um: f64, z_limits: AxisLimits) -> (FakeStage, FakeCamera, Arc<Mutex<Rig>>) {
        let shared = Arc::new(Mutex::new(Rig {
            at_um: [250.0, -40.0, 0.0],
            ..Rig::default()
        }));
        let wide = AxisLimits::new(-25_000.0, 25_000.0);
        let stage = FakeStage {
            rig: Arc::clone(&shared),
            limits: [wide, wide, z_limits],
            stop_after: None,
        };
        let model = StereoscopeModel {
            width: 320,
            height: 256,
            ..StereoscopeModel::default()
        };
        let camera = FakeCamera {
            rig: Arc::clone(&shared),
            model,
            focus_um,
            grabs: 0,
            fail: false,
        };
        (stage, camera, shared)
    }

    #[test]
    fn both_methods_focus_and_leave_the_stage_at_the_best_z() {
        for method in [FocusMethod::ScanParabola, FocusMethod::Ternary] {
            let (mut stage, mut camera, shared) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
            let settings = AutofocusSettings {
                method,
                ..AutofocusSettings::default()
            };
            let mut seen = Vec::new();
            let out = autofocus(
                &mut stage,
                &mut camera,
                &settings,
                &Cancel::never(),
                &mut |z, s| seen.push((z, s)),
            )
            .unwrap();
            assert!((out.best_z_um - 420.0).abs() <= 10.0, "{method:?}: {out:?}");
            assert_eq!(seen, out.samples);
            assert_eq!(out.images as u64, camera.grabs);
            let rig = shared.lock().unwrap();
            assert_eq!(rig.at_um, [250.0, -40.0, out.best_z_um]);
            assert!(rig.moves.iter().all(|m| m[0] == 250.0 && m[1] == -40.0));
            assert_eq!(rig.moves.len(), out.images + 1);
            if method == FocusMethod::ScanParabola {
                assert!(out.images <= 12, "{out:?}");
            }
        }
    }

    #[test]
    fn the_range_is_clipped_to_the_z_soft_limits() {
        let (mut stage, mut camera, _) = rig(-150.0, AxisLimits::new(-200.0, 5000.0));
        let settings = AutofocusSettings::default();
        let out = autofocus(
            &mut stage,
            &mut camera,
            &settings,
            &Cancel::never(),
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(out.range_um, [-200.0, 1000.0]);
        assert!(out.samples.iter().all(|s| (-200.0..=1000.0).contains(&s.0)));
        assert!((out.best_z_um + 150.0).abs() <= 10.0, "{out:?}");
        let (mut stage, mut camera, _) = rig(0.0, AxisLimits::new(2000.0, 5000.0));
        let e = autofocus(
            &mut stage,
            &mut camera,
            &settings,
            &Cancel::never(),
            &mut |_, _| {},
        );
        assert!(matches!(e, Err(AutofocusError::EmptyRange { .. })), "{e:?}");
    }

    #[test]
    fn stop_halts_the_stage() {
        let (mut stage, mut camera, shared) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
        let stop = StopSignal::new();
        let cancel = stop.token();
        stage.stop_after = Some((3, stop));
        let settings = AutofocusSettings::default();
        let e = autofocus(&mut stage, &mut camera, &settings, &cancel, &mut |_, _| {}).unwrap_err();
        assert!(matches!(e, AutofocusError::Cancelled { .. }), "{e}");
        let rig = shared.lock().unwrap();
        assert_eq!((rig.moves.len(), rig.halts), (3, 1));
    }

    #[test]
    fn device_failures_name_the_device() {
        let (mut stage, mut camera, _) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
        camera.fail = true;
        let settings = AutofocusSettings::default();
        let e = autofocus(
            &mut stage,
            &mut camera,
            &settings,
            &Cancel::never(),
            &mut |_, _| {},
        )
        .unwrap_err();
        assert!(matches!(
            e,
            AutofocusError::Device(DeviceError::Failed { .. })
        ));
        assert!(
            e.to_string()
                .contains("fake stereoscope: grab failed: cable"),
            "{e}"
        );
        let bad = AutofocusSettings {
            eps_um: 0.0,
            ..settings
        };
        let e = autofocus(
            &mut stage,
            &mut camera,
            &bad,
            &Cancel::never(),
            &mut |_, _| {},
        );
        assert!(matches!(e, Err(AutofocusError::InvalidSettings { .. })));
    }
}
