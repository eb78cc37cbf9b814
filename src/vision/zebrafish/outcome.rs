//! What a frame gave (seed 001 Fig. 1a-viii): the target, or why there is none.

use std::fmt;

use serde::Serialize;

/// Why a frame gave no target; the workflow moves on to the next sample (seed 001 Fig. 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum NotFoundReason {
    /// No particle holds enough foreground (before dilation).
    NoRegion {
        /// The smallest foreground area a region needs, px².
        min_area_px: f64,
    },
    /// Every large enough particle covers too much of the frame (a failed threshold).
    RegionTooLarge {
        /// The largest allowed fraction of the frame.
        max_fraction: f64,
    },
    /// HoughCircles (and the blob search) found nothing in the region of interest.
    NoCircle,
    /// Circles were found but none looks like a yolk.
    NoYolk {
        /// The best yolk contrast found, gray levels.
        best_contrast: f64,
        /// The contrast required, gray levels.
        min_contrast: f64,
    },
    /// The chosen circle is black inside (rim fit step): an opaque, dead or coagulated
    /// specimen, or a yolk too dark to aim at.
    Opaque {
        /// Fraction of the inner disc at the sensor's black level.
        black_fraction: f64,
    },
    /// The best circle follows no round yolk edge (rim fit step): an irregular mass, such as
    /// a dead embryo, or tissue hiding most of the yolk.
    NoRoundEdge {
        /// Fraction of the circle along which the yolk edge is seen.
        coverage: f64,
        /// The fraction required.
        min_coverage: f64,
    },
}

impl fmt::Display for NotFoundReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoRegion { min_area_px } => {
                write!(f, "no foreground region larger than {min_area_px:.0} px²")
            }
            Self::RegionTooLarge { max_fraction } => write!(
                f,
                "every foreground region covers more than {:.0} % of the frame",
                max_fraction * 100.0
            ),
            Self::NoCircle => write!(f, "no circle in the region of interest"),
            Self::NoYolk {
                best_contrast,
                min_contrast,
            } => write!(
                f,
                "no yolk-like circle: best contrast {best_contrast:.1} < {min_contrast:.1} gray levels"
            ),
            Self::Opaque { black_fraction } => write!(
                f,
                "opaque specimen: {:.0} % of the yolk disc is black (dead, coagulated or too dark to aim at)",
                black_fraction * 100.0
            ),
            Self::NoRoundEdge {
                coverage,
                min_coverage,
            } => write!(
                f,
                "no round yolk edge: seen along {:.0} % of the circle, {:.0} % needed (irregular or dead specimen)",
                coverage * 100.0,
                min_coverage * 100.0
            ),
        }
    }
}

/// What the frame gave: the target (seed 001 Fig. 1a-viii, green) or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Outcome {
    /// The yolk centre of a larva or the centre of an embryo.
    Found {
        /// Centre `[x, y]`, px in the frame.
        center_px: [f64; 2],
        /// Radius of the chosen circle, px.
        radius_px: f64,
        /// Region of interest `[x, y, width, height]`, px (the yellow box).
        roi: [i32; 4],
    },
    /// No target; never a made-up centre.
    NotFound {
        /// Why.
        reason: NotFoundReason,
    },
}
