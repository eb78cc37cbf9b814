//! Approach until contact as an IMD workflow step (seed 000 III-D, Fig. 5): the pipette is
//! lowered along its manipulator's Z in small steps, a stereoscope frame after each, and the
//! frame difference in the 200 × 200 px region at the target stops it at the first frame that
//! shows the gel giving way.

use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::contact::{ContactParams, Difference, FrameDifference};
use thiserror::Error;

/// How the pipette approaches the gel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactSettings {
    /// Z step between frames, µm (the tip ends at most about two steps past first contact).
    pub step_um: f64,
    /// Longest approach, µm; no contact by then is an error.
    pub max_travel_um: f64,
    /// The frame difference method's parameters.
    pub params: ContactParams,
}

impl Default for ContactSettings {
    /// 5 µm steps, at most 1 mm.
    fn default() -> Self {
        Self {
            step_um: 5.0,
            max_travel_um: 1000.0,
            params: ContactParams::default(),
        }
    }
}

/// Where the approach stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactOutcome {
    /// The manipulator's position when contact was seen, µm.
    pub stopped_um: [f64; 3],
    /// How far it was lowered, µm.
    pub travel_um: f64,
    /// The frame differences, in order; the last one is the contact.
    pub differences: Vec<Difference>,
}

/// Why the approach ended without contact.
#[derive(Debug, Error)]
pub enum ContactError {
    /// A device failed (or Stop was pressed); the error names it and the operation.
    #[error("approach to contact: {0}")]
    Device(#[from] DeviceError),
    /// A frame could not be differenced.
    #[error("approach to contact: frame difference on {camera}: {source}")]
    Vision {
        /// The camera.
        camera: String,
        /// The vision error.
        source: VisionError,
    },
    /// The whole travel passed without contact.
    #[error(
        "approach to contact: no contact seen by {camera} over {travel_um:.0} µm of {manipulator}'s Z"
    )]
    NoContact {
        /// The camera.
        camera: String,
        /// The manipulator.
        manipulator: String,
        /// The travel, µm.
        travel_um: f64,
    },
    /// The settings are unusable.
    #[error("approach to contact: step {step_um} µm and travel {max_travel_um} µm must be > 0")]
    InvalidSettings {
        /// The step asked for.
        step_um: f64,
        /// The travel asked for.
        max_travel_um: f64,
    },
}

/// Lower `manipulator`'s Z by `settings.step_um` at a time until the frame difference of
/// `camera`'s frames in the region around `target_px` shows contact (seed 000 III-D), and stop
/// there. Soft limits are checked by the manipulator before each step; Stop halts it.
pub fn approach_until_contact(
    manipulator: &mut dyn Manipulator,
    camera: &mut dyn Camera,
    target_px: [f64; 2],
    settings: &ContactSettings,
    cancel: &Cancel,
) -> Result<ContactOutcome, ContactError> {
    let (step, travel) = (settings.step_um, settings.max_travel_um);
    if !(step > 0.0 && travel > 0.0 && step.is_finite() && travel.is_finite()) {
        return Err(ContactError::InvalidSettings {
            step_um: step,
            max_travel_um: travel,
        });
    }
    let vision = |source| ContactError::Vision {
        camera: camera.name().to_string(),
        source,
    };
    let mut fd =
        FrameDifference::new(target_px, camera.resolution(), settings.params).map_err(vision)?;
    let start = manipulator.position_um()?;
    let first = camera.grab()?;
    fd.push(&first.image)
        .map_err(|source| ContactError::Vision {
            camera: camera.name().to_string(),
            source,
        })?;
    let mut differences = Vec::new();
    let steps = (travel / step).floor() as usize;
    for k in 1..=steps {
        let target = [start[0], start[1], start[2] - step * k as f64];
        manipulator.move_to_um(target, MoveSpeed::Fast, cancel)?;
        let frame = camera.grab()?;
        let d = fd
            .push(&frame.image)
            .map_err(|source| ContactError::Vision {
                camera: camera.name().to_string(),
                source,
            })?;
        let Some(d) = d else { continue };
        differences.push(d);
        if d.contact {
            return Ok(ContactOutcome {
                stopped_um: manipulator.position_um()?,
                travel_um: step * k as f64,
                differences,
            });
        }
    }
    Err(ContactError::NoContact {
        camera: camera.name().to_string(),
        manipulator: manipulator.name().to_string(),
        travel_um: step * steps as f64,
    })
}
