//! Searches along the optical axis for the z that maximizes the focus score S(z) (seed 000
//! III-B). Each search is generic over a measurement `FnMut(z_um) -> Result<S, E>` that moves,
//! grabs one image and scores it, so the same code runs on the rig, on the simulated stereoscope
//! and on analytic curves in tests.
//!
//! This module holds what the searches share (the outcome, the errors, the measurement that
//! records every sample); `ternary` the search of seed 000 III-B as written, `scan_parabola` the
//! coarse scan with safeguarded parabolic refinement.

mod scan_parabola;
mod ternary;

#[cfg(test)]
mod tests;

pub use scan_parabola::{ScanParabola, scan_parabola_search};
pub use ternary::ternary_search;

use thiserror::Error;

/// The outcome of a focus search.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusSearch {
    /// The z the search picked, µm.
    pub best_z_um: f64,
    /// Images taken (one per measurement).
    pub images: usize,
    /// Every measurement `(z_um, S)` in the order taken, for a live S(z) plot.
    pub samples: Vec<(f64, f64)>,
    /// The final bracket `[low, high]` in µm in which the search located the peak.
    pub bracket_um: [f64; 2],
}

/// Why a focus search stopped without a result.
#[derive(Debug, Error)]
pub enum SearchError<E> {
    /// The range, tolerance or budget is unusable.
    #[error("focus search: invalid parameters: {0}")]
    InvalidParams(String),
    /// The measurement returned a score that is not a finite number.
    #[error("focus search: the focus score at z = {z_um:.1} µm is {score}, not a finite number")]
    NotFinite {
        /// Where it was measured, µm.
        z_um: f64,
        /// What the measurement returned.
        score: f64,
    },
    /// The measurement itself failed (a move, a grab, the score).
    #[error("focus search: measuring at z = {z_um:.1} µm failed: {source}")]
    Measure {
        /// Where the measurement was asked for, µm.
        z_um: f64,
        /// The measurement's own error.
        source: E,
    },
}

/// Runs the measurement and keeps every sample in order.
struct Probe<F> {
    measure: F,
    samples: Vec<(f64, f64)>,
}

impl<F> Probe<F> {
    fn at<E>(&mut self, z_um: f64) -> Result<f64, SearchError<E>>
    where
        F: FnMut(f64) -> Result<f64, E>,
    {
        let score = (self.measure)(z_um).map_err(|source| SearchError::Measure { z_um, source })?;
        if !score.is_finite() {
            return Err(SearchError::NotFinite { z_um, score });
        }
        self.samples.push((z_um, score));
        Ok(score)
    }

    /// S at exactly `z_um` if measured already, else a new measurement.
    fn at_or_known<E>(&mut self, z_um: f64) -> Result<f64, SearchError<E>>
    where
        F: FnMut(f64) -> Result<f64, E>,
    {
        match self
            .samples
            .iter()
            .find(|(z, _)| z.to_bits() == z_um.to_bits())
        {
            Some(&(_, s)) => Ok(s),
            None => self.at(z_um),
        }
    }

    fn finish(self, best_z_um: f64, bracket_um: [f64; 2]) -> FocusSearch {
        FocusSearch {
            best_z_um,
            images: self.samples.len(),
            samples: self.samples,
            bracket_um,
        }
    }
}

fn check_range<E>(l_um: f64, h_um: f64, tol_um: f64) -> Result<(), SearchError<E>> {
    if l_um.is_finite() && h_um.is_finite() && l_um <= h_um && tol_um > 0.0 {
        return Ok(());
    }
    Err(SearchError::InvalidParams(format!(
        "range [{l_um}, {h_um}] µm with tolerance {tol_um} µm: need finite l ≤ h and tolerance > 0"
    )))
}
