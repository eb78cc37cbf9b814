//! Tip localisation as an IMD workflow step (seed 000 III-D): watch the stereoscope for about
//! a second with the pipette at rest, locate the tip in each frame, and keep the stabilised
//! estimate (outliers rejected, the rest averaged).

use crate::devices::{Camera, DeviceError};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::pipette_tip::{StableTip, TipLocator, TipStabiliser};
use thiserror::Error;

/// How long and how many frames tip localisation may take.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipSettings {
    /// Sightings are kept over this window, s (seed 000 III-D: about 1 s).
    pub window_s: f64,
    /// Sightings needed in the window.
    pub min_sightings: usize,
    /// Frames grabbed at most before giving up.
    pub max_frames: usize,
}

impl Default for TipSettings {
    /// 1 s, 8 sightings, 45 frames (3 s at 15 frames/s).
    fn default() -> Self {
        Self {
            window_s: 1.0,
            min_sightings: 8,
            max_frames: 45,
        }
    }
}

/// Why no tip was localised.
#[derive(Debug, Error)]
pub enum TipError {
    /// A device failed; the error names it and the operation.
    #[error("tip localisation: {0}")]
    Device(#[from] DeviceError),
    /// A frame could not be processed.
    #[error("tip localisation on a frame of {camera}: {source}")]
    Vision {
        /// The camera.
        camera: String,
        /// The vision error.
        source: VisionError,
    },
    /// Too few frames showed a tip.
    #[error("tip localisation: {seen} of {frames} frames of {camera} showed a pipette tip")]
    NotSeen {
        /// The camera.
        camera: String,
        /// Frames grabbed.
        frames: usize,
        /// Frames with a tip.
        seen: usize,
    },
}

/// Localise the tip (seed 000 III-D): grab frames until a full window of sightings gives a
/// stabilised tip, or `max_frames` have been grabbed. Stop returns the camera's `Cancelled`.
pub fn locate_tip(
    camera: &mut dyn Camera,
    locator: &mut dyn TipLocator,
    settings: &TipSettings,
    cancel: &Cancel,
) -> Result<StableTip, TipError> {
    let mut stabiliser = TipStabiliser::new(settings.window_s, settings.min_sightings);
    let (mut seen, mut first_t) = (0, None);
    for frames in 1..=settings.max_frames {
        if cancel.is_cancelled() {
            return Err(DeviceError::cancelled(camera.name(), "grab").into());
        }
        let frame = camera.grab()?;
        let t_s = frame.timestamp_ms * 1e-3;
        let sighting = locator
            .locate(&frame.image)
            .map_err(|source| TipError::Vision {
                camera: camera.name().to_string(),
                source,
            })?;
        seen += usize::from(sighting.is_some());
        stabiliser.push(t_s, sighting.as_ref());
        let watched = t_s - *first_t.get_or_insert(t_s);
        if watched >= settings.window_s * 0.9
            && let Some(tip) = stabiliser.tip()
        {
            return Ok(tip);
        }
        if frames == settings.max_frames {
            return Err(TipError::NotSeen {
                camera: camera.name().to_string(),
                frames,
                seen,
            });
        }
    }
    Err(TipError::NotSeen {
        camera: camera.name().to_string(),
        frames: 0,
        seen,
    })
}
