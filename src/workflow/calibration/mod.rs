//! Visual calibration (seed 001 "Preparation for the experimental study", Fig. 7a-iii; issue 5
//! item 2): the pixel → stage µm mapping that turns target C's offset from the image centre into
//! the stage move that brings C onto injection point B, found by moving the stage by known
//! offsets and measuring the image shift by phase correlation, stored per objective/zoom in the
//! journal; and teaching injection point B.
//!
//! | module | what it is for |
//! |---|---|
//! | `error` | why a calibration failed, naming the step |
//! | `shift` | flattened, shrunk, windowed phase correlation of two frames |
//! | `fit` | least-squares 2 × 2 matrix over the moves, its residual and inverse |
//! | `needle` | injection point B found in the image: the tip onto the crosshair and the agarose |

mod error;
mod fit;
mod needle;
mod shift;

pub use self::error::CalibrationError;
pub use self::needle::find_injection_point;

use self::shift::ShiftMeter;
use crate::devices::DeviceError;
use crate::store::{Journal, JournalError};
use crate::tasks::Cancel;
use crate::workflow::frames::FrameSource;
use crate::workflow::rig::WorkflowError;
use crate::workflow::{InjectionPoints, RigDevices};
use opencv::core::Mat;

/// Stage µm per pixel of target offset, row-major 2 × 2: moving the stage by
/// `stage_from_pixel · (C − centre)` brings target C to the image centre (seed 001 Fig. 7a-iii).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageFromPixel(pub [[f64; 2]; 2]);

impl StageFromPixel {
    /// An axis-aligned camera with `um_per_px` dish µm per pixel (the simulated microscope).
    pub fn isotropic(um_per_px: f64) -> Self {
        Self([[um_per_px, 0.0], [0.0, um_per_px]])
    }

    /// The stage move in µm that brings a target `offset_px` from the image centre onto it.
    pub fn stage_offset_um(&self, offset_px: [f64; 2]) -> [f64; 2] {
        let [[a, b], [c, d]] = self.0;
        [
            a * offset_px[0] + b * offset_px[1],
            c * offset_px[0] + d * offset_px[1],
        ]
    }

    /// The newest calibration stored in `journal` for `objective` (objective and zoom, e.g.
    /// "SZ61 x2"), if any (issue 5 item 2).
    pub fn stored(journal: &Journal, objective: &str) -> Result<Option<Self>, JournalError> {
        Ok(journal.latest_calibration(objective)?.map(Self))
    }
}

/// How [`calibrate`] moves and what it accepts (issue 5 item 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationOptions {
    /// Stage move in µm along each axis, made in +x, −x, +y and −y from the start; it must
    /// shift the image by 20 px to a third of the frame (300 µm: 100 px on the SZ61 at 3 µm/px).
    pub step_um: f64,
    /// Smallest phase-correlation peak response accepted (about 1 for a textured view, below
    /// 0.3 for an empty one).
    pub min_response: f64,
    /// Largest root-mean-square misfit in px of the shifts to the fitted matrix.
    pub max_residual_px: f64,
}

impl Default for CalibrationOptions {
    /// 300 µm moves, response ≥ 0.5, residual ≤ 1 px.
    fn default() -> Self {
        Self {
            step_um: 300.0,
            min_response: 0.5,
            max_residual_px: 1.0,
        }
    }
}

/// One calibration move and the image shift it caused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredMove {
    /// The stage move from the start position, µm.
    pub stage_move_um: [f64; 2],
    /// The measured shift of the image content, px (u right, v down).
    pub shift_px: [f64; 2],
    /// The phase-correlation peak response.
    pub response: f64,
}

/// A visual calibration: the fitted mapping and the evidence for it (issue 5 item 2).
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The mapping the batch uses to centre target C on injection point B.
    pub stage_from_pixel: StageFromPixel,
    /// Root-mean-square misfit in px of the measured shifts to the fitted matrix.
    pub residual_px: f64,
    /// The moves it was fitted to.
    pub moves: Vec<MeasuredMove>,
}

impl Calibration {
    /// Store the mapping in `journal` for `objective` (objective and zoom), made by `operator`.
    pub fn store(
        &self,
        journal: &mut Journal,
        objective: &str,
        operator: &str,
    ) -> Result<(), JournalError> {
        journal.save_calibration(objective, operator, self.stage_from_pixel.0)
    }
}

/// Least image shift in px a move must cause (a shorter one is measured too coarsely).
const MIN_SHIFT_PX: f64 = 20.0;

/// Find [`StageFromPixel`] on the rig (issue 5 item 2): with a groove holding a specimen in
/// view, grab a frame, move the stage by `options.step_um` in +x, −x, +y and −y from the start,
/// grabbing a frame once it settled, measure each image shift by phase correlation, fit the
/// pixel ← stage matrix A by least squares and invert it (a stage move d shifts the image by
/// A·d, so stage_from_pixel = −A⁻¹). The needle must be above its safe height (the stage
/// interlock); the stage ends where it began, also when a measurement is refused.
pub fn calibrate(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    options: &CalibrationOptions,
    cancel: &Cancel,
) -> Result<Calibration, CalibrationError> {
    let step = options.step_um;
    if !(step.is_finite() && step > 0.0) {
        return Err(CalibrationError::InvalidStep { step_um: step });
    }
    let start = rig.stage_um().map_err(WorkflowError::from)?;
    let measured = measure_moves(rig, frames, options, start, cancel);
    let returned = rig.move_stage_to(start, cancel);
    let moves = measured?;
    returned?;
    let pairs: Vec<_> = moves
        .iter()
        .map(|m| (m.stage_move_um, m.shift_px))
        .collect();
    let shifts_px = || moves.iter().map(|m| m.shift_px).collect();
    let fit = fit::fit_pixel_from_stage(&pairs).ok_or_else(|| CalibrationError::Degenerate {
        shifts_px: shifts_px(),
    })?;
    let matrix = fit::stage_from_pixel(fit.pixel_from_stage).ok_or_else(|| {
        CalibrationError::Degenerate {
            shifts_px: shifts_px(),
        }
    })?;
    if fit.residual_px.is_nan() || fit.residual_px > options.max_residual_px {
        return Err(CalibrationError::Residual {
            residual_px: fit.residual_px,
            max_residual_px: options.max_residual_px,
            shifts_px: shifts_px(),
        });
    }
    Ok(Calibration {
        stage_from_pixel: StageFromPixel(matrix),
        residual_px: fit.residual_px,
        moves,
    })
}

/// The four moves from `start` and their checked shifts.
fn measure_moves(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    options: &CalibrationOptions,
    start: [f64; 2],
    cancel: &Cancel,
) -> Result<Vec<MeasuredMove>, CalibrationError> {
    let mut grab = |rig: &mut RigDevices| -> Result<Mat, CalibrationError> {
        let t = rig.clock().now();
        let frame = frames.frame_after(t, cancel).map_err(WorkflowError::from)?;
        Ok(frame.image)
    };
    let first = grab(rig)?;
    let meter = ShiftMeter::new(&first)?;
    let base = meter.prepare(&first)?;
    let [w, h] = meter.frame_size();
    let max_px = f64::from(w.min(h)) / 3.0;
    let s = options.step_um;
    let mut moves = Vec::with_capacity(4);
    for stage_move_um in [[s, 0.0], [-s, 0.0], [0.0, s], [0.0, -s]] {
        let target = [start[0] + stage_move_um[0], start[1] + stage_move_um[1]];
        rig.move_stage_to(target, cancel)?;
        let moved = meter.prepare(&grab(rig)?)?;
        let shift = meter.shift(&base, &moved)?;
        if shift.response.is_nan() || shift.response < options.min_response {
            return Err(CalibrationError::WeakPeak {
                stage_move_um,
                response: shift.response,
                min_response: options.min_response,
            });
        }
        let length = shift.shift_px[0].hypot(shift.shift_px[1]);
        if !(MIN_SHIFT_PX..=max_px).contains(&length) {
            return Err(CalibrationError::ShiftOutOfRange {
                stage_move_um,
                shift_px: shift.shift_px,
                min_px: MIN_SHIFT_PX,
                max_px,
            });
        }
        moves.push(MeasuredMove {
            stage_move_um,
            shift_px: shift.shift_px,
            response: shift.response,
        });
    }
    Ok(moves)
}

/// Teach injection point B (seed 001: the needle tip brought to the agarose surface at the
/// image centre with the joystick): record the needle's current position as B and derive
/// standby point A 2000 µm back in x and z. A stays editable in the returned points.
pub fn teach_injection_point(rig: &mut RigDevices) -> Result<InjectionPoints, DeviceError> {
    Ok(InjectionPoints::from_injection_point(rig.needle_um()?))
}
