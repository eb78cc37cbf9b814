//! Why a visual calibration failed (seed 001 "Preparation for the experimental study", issue 5
//! item 2): each error names the step and, where it helps, what to change.

use crate::workflow::rig::WorkflowError;

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// A device or interlock refused.
    #[error(transparent)]
    Workflow(#[from] WorkflowError),
    /// OpenCV failed on a calibration frame.
    #[error("calibration: {operation}: {source}")]
    Vision {
        /// The step.
        operation: &'static str,
        /// OpenCV's words.
        #[source]
        source: opencv::Error,
    },
    /// Teaching B by vision found no usable needle tip.
    #[error("find needle tip: {reason}")]
    NeedleNotFound {
        /// What went wrong.
        reason: String,
    },
    /// The step is not a positive finite distance.
    #[error("calibration: the stage step {step_um} µm must be positive and finite")]
    InvalidStep {
        /// The step asked for.
        step_um: f64,
    },
    /// The frames are too small to correlate.
    #[error("calibration: a {width} × {height} px frame is too small to correlate")]
    FrameTooSmall {
        /// Frame width, px.
        width: i32,
        /// Frame height, px.
        height: i32,
    },
    /// The camera changed its frame size during the calibration.
    #[error("calibration: the frame size changed from {expected:?} to {got:?} px")]
    FrameSizeChanged {
        /// The size of the first frame.
        expected: [i32; 2],
        /// The size of a later frame.
        got: [i32; 2],
    },
    /// The correlation peak is too weak to trust: nothing in view moves with the stage.
    #[error(
        "calibration: phase correlation of the {stage_move_um:?} µm move: peak response {response:.2} < {min_response:.2}; put a groove with a specimen in view"
    )]
    WeakPeak {
        /// The move.
        stage_move_um: [f64; 2],
        /// Its peak response.
        response: f64,
        /// The least accepted.
        min_response: f64,
    },
    /// A move shifted the image too little to measure well or too far to correlate.
    #[error(
        "calibration: measure the shift of the {stage_move_um:?} µm move: {shift_px:?} px is outside {min_px}–{max_px} px; change the step"
    )]
    ShiftOutOfRange {
        /// The move.
        stage_move_um: [f64; 2],
        /// Its measured shift.
        shift_px: [f64; 2],
        /// Least shift length accepted, px.
        min_px: f64,
        /// Largest shift length accepted, px.
        max_px: f64,
    },
    /// The measured shifts do not determine an invertible mapping.
    #[error(
        "calibration: fit the mapping: the image shifts {shifts_px:?} px do not determine one; put a textured area of the dish in view"
    )]
    Degenerate {
        /// Measured shifts of the moves.
        shifts_px: Vec<[f64; 2]>,
    },
    /// The shifts disagree with any single linear mapping.
    #[error(
        "calibration: fit the mapping: residual {residual_px:.2} px > {max_residual_px:.2} px (shifts {shifts_px:?} px)"
    )]
    Residual {
        /// The misfit.
        residual_px: f64,
        /// The largest accepted.
        max_residual_px: f64,
        /// Measured shifts of the moves.
        shifts_px: Vec<[f64; 2]>,
    },
}

impl crate::tasks::StopAware for CalibrationError {
    fn is_stop(&self) -> bool {
        matches!(self, CalibrationError::Workflow(e) if e.is_stop())
    }
}

pub(super) fn vision(operation: &'static str) -> impl FnOnce(opencv::Error) -> CalibrationError {
    move |source| CalibrationError::Vision { operation, source }
}
