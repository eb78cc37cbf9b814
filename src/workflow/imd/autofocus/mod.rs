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
        Err(DeviceError::cancelled(stage.name(), "autofocus"))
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
mod tests;
