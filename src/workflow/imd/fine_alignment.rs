//! Fine alignment after coarse positioning (seed 000 III-A: "a fine alignment routine centers
//! the ROI within the stereoscope's FoV"): the holder's rim, found in the stereoscope image, is
//! brought through the image centre, so the holder edge that the centering step (III-C) starts
//! from sits in the middle of the view. Image-to-stage directions come from the stage mapping
//! that coarse positioning measured; the loop is closed on the image, so a small error in that
//! mapping or in the stereoscope's µm/px only costs another move.

use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::holder_edge::{HolderEdge, HolderEdgeParams, detect_holder_edge};
use nalgebra::{Matrix2, Vector2};
use opencv::core::Mat;

/// Goal and limits of the fine alignment.
#[derive(Clone, Debug, PartialEq)]
pub struct FineAlignmentSettings {
    /// Largest distance left between the image centre and the rim, µm.
    pub goal_um: f64,
    /// Most moves.
    pub max_moves: usize,
    /// The rim detector's parameters (pixel size, holder radius).
    pub edge: HolderEdgeParams,
}

impl Default for FineAlignmentSettings {
    fn default() -> Self {
        Self {
            goal_um: 20.0,
            max_moves: 4,
            edge: HolderEdgeParams::default(),
        }
    }
}

/// How fine alignment ended.
#[derive(Clone, Debug, PartialEq)]
pub struct FineAlignmentOutcome {
    /// Moves made.
    pub moves: usize,
    /// The rim's last measured distance from the image centre, µm.
    pub rim_distance_um: f64,
    /// Rig time from the first to the last stereoscope frame, s.
    pub rig_time_s: f64,
}

/// Fine alignment failed; the stage is at rest.
#[derive(Debug, thiserror::Error)]
pub enum FineAlignmentError {
    /// A device failed, or Stop was pressed.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The rim detector failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The rim is not in the stereoscope's view.
    #[error("fine alignment: the holder's rim is not in the stereoscope's view")]
    RimNotInView,
    /// The goal was not reached.
    #[error("fine alignment: rim still {0:.0} µm from the image centre")]
    NotConverged(f64),
    /// The stage mapping from coarse positioning cannot be inverted.
    #[error("fine alignment: the stage mapping {0:?} is singular")]
    SingularMapping([[f64; 2]; 2]),
}

/// Bring the holder rim through the stereoscope image centre. `table_mm_per_stage_um` is the
/// mapping coarse positioning measured ([`super::stage_alignment::AlignmentOutcome`]);
/// `on_frame` sees every stereoscope frame and what was found in it.
pub fn centre_holder_edge(
    stage: &mut dyn Manipulator,
    stereoscope: &mut dyn Camera,
    table_mm_per_stage_um: [[f64; 2]; 2],
    settings: &FineAlignmentSettings,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(&Mat, Option<&HolderEdge>),
) -> Result<FineAlignmentOutcome, FineAlignmentError> {
    let [[a, b], [c, d]] = table_mm_per_stage_um;
    let j = Matrix2::new(a, b, c, d);
    let j_inv = j
        .try_inverse()
        .ok_or(FineAlignmentError::SingularMapping(table_mm_per_stage_um))?;
    let mut first_ms = None;
    let mut moves = 0;
    loop {
        if cancel.is_cancelled() {
            return Err(DeviceError::cancelled(stereoscope.name(), "fine alignment").into());
        }
        let frame = stereoscope.grab()?;
        let start = *first_ms.get_or_insert(frame.timestamp_ms);
        let edge = detect_holder_edge(&frame.image, &settings.edge)?;
        on_frame(&frame.image, edge.as_ref());
        let Some(edge) = edge else {
            return Err(FineAlignmentError::RimNotInView);
        };
        if edge.rim_distance_um.abs() <= settings.goal_um {
            return Ok(FineAlignmentOutcome {
                moves,
                rim_distance_um: edge.rim_distance_um,
                rig_time_s: (frame.timestamp_ms - start) / 1e3,
            });
        }
        if moves == settings.max_moves {
            return Err(FineAlignmentError::NotConverged(edge.rim_distance_um));
        }
        let shift_mm = Vector2::from(edge.towards_centre) * edge.rim_distance_um * 1e-3;
        let delta_um = j_inv * shift_mm;
        let mut target = stage.position_um()?;
        target[0] += delta_um.x;
        target[1] += delta_um.y;
        stage.move_to_um(target, MoveSpeed::Fast, cancel)?;
        moves += 1;
    }
}

/// Stage alignment as one step (seed 000 Table I "Stage Alignment"): coarse positioning from
/// the context cameras, then the holder rim centred in the stereoscope view.
#[derive(Debug, thiserror::Error)]
pub enum StageAlignmentError {
    /// Coarse positioning failed.
    #[error(transparent)]
    Coarse(#[from] super::stage_alignment::AlignmentError),
    /// Fine alignment failed.
    #[error(transparent)]
    Fine(#[from] FineAlignmentError),
}

/// Settings of both parts of stage alignment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageAlignmentSettings {
    /// Coarse positioning.
    pub coarse: super::stage_alignment::AlignmentSettings,
    /// Fine alignment.
    pub fine: FineAlignmentSettings,
}

/// Both outcomes of [`align_and_centre`].
#[derive(Clone, Debug, PartialEq)]
pub struct StageAlignmentOutcome {
    /// Coarse positioning.
    pub coarse: super::stage_alignment::AlignmentOutcome,
    /// Fine alignment.
    pub fine: FineAlignmentOutcome,
}

/// Coarse positioning then fine alignment, the stage left with the holder rim in the middle of
/// the stereoscope view.
pub fn align_and_centre(
    stage: &mut dyn Manipulator,
    context: &mut dyn crate::devices::context_cameras::ContextCameras,
    stereoscope: &mut dyn Camera,
    settings: &StageAlignmentSettings,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(
        &crate::devices::context_cameras::ContextFrame,
        &crate::vision::pose::pipeline::FrameReport,
    ),
    on_stereo: &mut dyn FnMut(&Mat, Option<&HolderEdge>),
) -> Result<StageAlignmentOutcome, StageAlignmentError> {
    let coarse =
        super::stage_alignment::align_stage(stage, context, &settings.coarse, cancel, on_frame)?;
    let mapping = coarse.table_mm_per_stage_um;
    let fine = centre_holder_edge(
        stage,
        stereoscope,
        mapping,
        &settings.fine,
        cancel,
        on_stereo,
    )?;
    Ok(StageAlignmentOutcome { coarse, fine })
}
