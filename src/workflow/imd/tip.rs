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
    #[error(
        "tip localisation: {seen} of {frames} frames of {camera} showed a pipette tip, \
         {needed} needed"
    )]
    NotSeen {
        /// The camera.
        camera: String,
        /// Frames grabbed.
        frames: usize,
        /// Frames with a tip.
        seen: usize,
        /// Sightings needed (`TipSettings::min_sightings`).
        needed: usize,
    },
}

/// Localise the tip (seed 000 III-D): grab frames until a full window of sightings gives a
/// stabilised tip, or `max_frames` have been grabbed (then the sightings so far, when there are
/// enough: a fast camera fills `max_frames` before the window). Stop returns the camera's
/// `Cancelled`.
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
        let last = frames == settings.max_frames;
        if (watched >= settings.window_s * 0.9 || last)
            && let Some(tip) = stabiliser.tip()
        {
            return Ok(tip);
        }
    }
    Err(TipError::NotSeen {
        camera: camera.name().to_string(),
        frames: settings.max_frames,
        seen,
        needed: settings.min_sightings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Frame;
    use crate::vision::pipette_tip::TipSighting;
    use opencv::core::Mat;

    /// A camera giving a frame every `period_ms` of rig time.
    struct Paced {
        period_ms: f64,
        frames: u32,
    }

    impl Paced {
        fn every(period_ms: f64) -> Self {
            Self {
                period_ms,
                frames: 0,
            }
        }
    }

    impl Camera for Paced {
        fn name(&self) -> &str {
            "paced camera"
        }
        fn resolution(&self) -> (u32, u32) {
            (8, 8)
        }
        fn grab(&mut self) -> Result<Frame, DeviceError> {
            self.frames += 1;
            Ok(Frame {
                image: Mat::default(),
                timestamp_ms: f64::from(self.frames) * self.period_ms,
            })
        }
    }

    /// Sees the tip at (10, 20) in every frame, or never.
    struct Always(bool);

    impl TipLocator for Always {
        fn name(&self) -> &str {
            "always"
        }
        fn locate(&mut self, _: &Mat) -> Result<Option<TipSighting>, VisionError> {
            Ok(self.0.then_some(TipSighting {
                tip_px: [10.0, 20.0],
                axis: [1.0, 0.0],
                blur_px: 1.0,
                coarse_px: [10.0, 20.0],
            }))
        }
    }

    #[test]
    fn a_fast_camera_that_fills_max_frames_before_the_window_still_gives_a_tip() {
        let mut camera = Paced::every(10.0);
        let settings = TipSettings::default();
        let tip = locate_tip(&mut camera, &mut Always(true), &settings, &Cancel::never()).unwrap();
        assert_eq!(tip.tip_px, [10.0, 20.0]);
        assert_eq!(camera.frames as usize, settings.max_frames);
    }

    #[test]
    fn too_few_sightings_say_how_many_were_needed() {
        let mut camera = Paced::every(66.7);
        let settings = TipSettings::default();
        let error = locate_tip(&mut camera, &mut Always(false), &settings, &Cancel::never());
        let text = error.unwrap_err().to_string();
        assert_eq!(
            text,
            "tip localisation: 0 of 45 frames of paced camera showed a pipette tip, 8 needed"
        );
    }
}
