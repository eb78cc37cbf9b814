//! The pipette's descent to focus (seed 000 III-D: "advance the pipette along the Z-axis until
//! the tip is detected in focus"), as a search on the located tip's blur over the
//! manipulator's Z, a frame after each move.
//!
//! 1. Descend: steps follow the blur's fall per µm measured on the way (a fixed first step),
//!    until the blur is at most the focus blur, or it has risen again past its lowest value
//!    (the tip went through the focal plane: the lowest sample is bracketed by its neighbours).
//! 2. Refine: golden-section search for the lowest blur inside that bracket, until the blur is
//!    at most the focus blur or the bracket is narrower than the smallest step; the pipette
//!    ends at the sharpest Z found. The tip's blur is measured in steps (the located tip's
//!    profile), so the sharpest Z may stay a little above the focus blur; it counts as in focus
//!    when the bracket has closed around it.

use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::pipette_tip::TipLocator;
use opencv::core::Mat;

/// The blur rise above the lowest sample that counts as having passed the focus, px (the blur
/// estimate moves in steps of about one px).
const PASSED_FOCUS_PX: f64 = 0.5;
/// Golden-section ratio, (3 − √5) / 2.
const GOLDEN: f64 = 0.381_966_011_250_105;

/// The search's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FocusSearch {
    /// The tip counts as in focus at this blur σ, px.
    pub focus_blur_px: f64,
    /// Most moves, descent and refinement together.
    pub max_moves: usize,
    /// Largest descent step, µm.
    pub max_step_um: f64,
    /// Smallest step, µm: the refinement stops when its bracket is narrower.
    pub min_step_um: f64,
    /// Largest descent in all, µm below where the search starts.
    pub max_descent_um: f64,
}

/// Where the search ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InFocus {
    /// The tip's blur there, px.
    pub blur_px: f64,
    /// The manipulator's Z there, µm.
    pub z_um: f64,
    /// Moves made.
    pub moves: usize,
}

/// Why the tip did not come into focus.
#[derive(Debug, thiserror::Error)]
pub enum FocusError {
    /// A device failed, or Stop was pressed.
    #[error("{0}")]
    Device(#[from] DeviceError),
    /// A frame could not be processed.
    #[error("{0}")]
    Vision(#[from] VisionError),
    /// The limits were reached with the blur still falling, or without a sighting.
    #[error("the tip's blur is still {blur_px:.1} px after {moves} moves")]
    NotInFocus {
        /// The lowest blur seen, px (infinite when the tip was never seen).
        blur_px: f64,
        /// Moves made.
        moves: usize,
    },
}

/// The devices and the locator the search uses, and the moves made so far.
struct Probe<'a, 'b> {
    camera: &'a mut dyn Camera,
    pipette: &'a mut dyn Manipulator,
    locator: &'a mut dyn TipLocator,
    cancel: &'a Cancel,
    on_frame: &'a mut (dyn FnMut(&Mat) + 'b),
    moves: usize,
}

impl Probe<'_, '_> {
    /// Move the pipette to `z` (when it is not there), grab a frame and return the tip's blur
    /// (infinite when no tip is seen).
    fn blur_at(&mut self, z: f64) -> Result<f64, FocusError> {
        let mut p = self.pipette.position_um()?;
        if (p[2] - z).abs() > 1e-6 {
            p[2] = z;
            self.pipette.move_to_um(p, MoveSpeed::Fast, self.cancel)?;
            self.moves += 1;
        }
        let frame = self.camera.grab()?;
        (self.on_frame)(&frame.image);
        Ok(self
            .locator
            .locate(&frame.image)?
            .map_or(f64::INFINITY, |s| s.blur_px))
    }
}

/// Lower the pipette from where it is until its tip is in focus (module documentation).
pub fn descend_to_focus(
    camera: &mut dyn Camera,
    pipette: &mut dyn Manipulator,
    locator: &mut dyn TipLocator,
    limits: &FocusSearch,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(&Mat),
) -> Result<InFocus, FocusError> {
    let top = pipette.position_um()?[2];
    let floor = top - limits.max_descent_um;
    let mut probe = Probe {
        camera,
        pipette,
        locator,
        cancel,
        on_frame,
        moves: 0,
    };
    // Samples in order of descent: Z falls along the vector.
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut z = top;
    let bracket = loop {
        let blur = probe.blur_at(z)?;
        if blur <= limits.focus_blur_px {
            return Ok(InFocus {
                blur_px: blur,
                z_um: z,
                moves: probe.moves,
            });
        }
        samples.push((z, blur));
        let best = lowest(&samples);
        if blur > samples[best].1 + PASSED_FOCUS_PX && best + 1 < samples.len() {
            let above = if best == 0 { top } else { samples[best - 1].0 };
            break [z, samples[best].0, above];
        }
        if probe.moves >= limits.max_moves || z <= floor {
            return Err(FocusError::NotInFocus {
                blur_px: samples[best].1,
                moves: probe.moves,
            });
        }
        z = (z - next_step(&samples, limits)).max(floor);
    };
    refine(&mut probe, bracket, &samples, limits)
}

/// Index of the sample with the lowest blur (the first of equals).
fn lowest(samples: &[(f64, f64)]) -> usize {
    (0..samples.len())
        .min_by(|&a, &b| samples[a].1.total_cmp(&samples[b].1))
        .unwrap_or(0)
}

/// The next descent step: the blur still to lose over its fall per µm between the last two
/// samples, or 60 % of the largest step before the blur has fallen; within the step limits.
fn next_step(samples: &[(f64, f64)], limits: &FocusSearch) -> f64 {
    let wanted = match samples {
        [.., (z0, b0), (z1, b1)] if b0.is_finite() && b1 < b0 && z1 < z0 => {
            let per_um = (b0 - b1) / (z0 - z1);
            0.8 * (b1 - limits.focus_blur_px) / per_um
        }
        _ => 0.6 * limits.max_step_um,
    };
    wanted.clamp(limits.min_step_um, limits.max_step_um)
}

/// Golden-section search for the lowest blur in `[low, best, high]` (Z, µm); the pipette ends
/// at the sharpest Z found.
fn refine(
    probe: &mut Probe<'_, '_>,
    [mut low, mut best, mut high]: [f64; 3],
    samples: &[(f64, f64)],
    limits: &FocusSearch,
) -> Result<InFocus, FocusError> {
    let mut best_blur = samples[lowest(samples)].1;
    while high - low > limits.min_step_um && probe.moves < limits.max_moves {
        let (wide_below, gap) = if best - low > high - best {
            (true, best - low)
        } else {
            (false, high - best)
        };
        let x = if wide_below {
            best - GOLDEN * gap
        } else {
            best + GOLDEN * gap
        };
        let blur = probe.blur_at(x)?;
        if blur <= limits.focus_blur_px {
            return Ok(InFocus {
                blur_px: blur,
                z_um: x,
                moves: probe.moves,
            });
        }
        if blur < best_blur {
            if wide_below {
                high = best;
            } else {
                low = best;
            }
            (best, best_blur) = (x, blur);
        } else if wide_below {
            low = x;
        } else {
            high = x;
        }
    }
    if !best_blur.is_finite() || high - low > limits.min_step_um {
        return Err(FocusError::NotInFocus {
            blur_px: best_blur,
            moves: probe.moves,
        });
    }
    let blur = probe.blur_at(best)?;
    Ok(InFocus {
        blur_px: blur.min(best_blur),
        z_um: best,
        moves: probe.moves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> FocusSearch {
        FocusSearch {
            focus_blur_px: 2.0,
            max_moves: 24,
            max_step_um: 250.0,
            min_step_um: 10.0,
            max_descent_um: 1200.0,
        }
    }

    #[test]
    fn the_first_step_is_a_fixed_fraction_then_the_blur_slope_sets_it() {
        let l = limits();
        assert_eq!(next_step(&[(0.0, 12.0)], &l), 150.0);
        // 2 px lost over 100 µm, 4 px still to lose: 0.8 × 200 µm.
        assert_eq!(next_step(&[(0.0, 8.0), (-100.0, 6.0)], &l), 160.0);
        // Nearly in focus: the smallest step.
        assert_eq!(next_step(&[(0.0, 8.0), (-100.0, 2.01)], &l), 10.0);
        // Blur rising: back to the fixed fraction.
        assert_eq!(next_step(&[(0.0, 6.0), (-100.0, 8.0)], &l), 150.0);
    }

    #[test]
    fn the_sharpest_sample_is_the_first_of_equals() {
        assert_eq!(
            lowest(&[(0.0, 5.0), (-1.0, 3.0), (-2.0, 3.0), (-3.0, 9.0)]),
            1
        );
    }
}
