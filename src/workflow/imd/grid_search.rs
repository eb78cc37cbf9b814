//! The grid search of seed 000 III-C: once the holder's rim is in the stereoscope's view, a
//! 5 × 5 scan over 1.1 cm around the current position, stitched, and the holder centre found
//! from its markers (`vision::holder`, eq. 5–10). Stage moves come from the mapping coarse
//! positioning measured; the registration corrects what that mapping gets wrong. Our choice
//! beyond the seed: the scan's middle is moved `inward_mm` from the rim towards the holder
//! centre (which way, the rim detector says), so the mosaic holds more markers than the rim.

use crate::devices::{AxisLimits, Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::holder::{HolderCentre, HolderParams, HolderScan, Tile, locate_holder};
use crate::vision::holder_edge::{HolderEdgeParams, detect_holder_edge};
use nalgebra::{Matrix2, Vector2};
use opencv::core::Mat;

/// How the grid search is laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct GridSearchSettings {
    /// Tiles per row and per column (5).
    pub grid: usize,
    /// Span of the tile centres along each axis, mm (1.1 cm).
    pub span_mm: f64,
    /// How far the scan's middle is moved from the rim towards the holder centre, mm.
    pub inward_mm: f64,
    /// The rim detector (its `um_per_px` is the stereoscope's pixel size).
    pub edge: HolderEdgeParams,
    /// The marker and centre pipeline.
    pub holder: HolderParams,
}

impl Default for GridSearchSettings {
    /// Seed 000 III-C: 5 × 5 over 1.1 cm; the middle 5 mm inside the rim.
    fn default() -> Self {
        Self {
            grid: 5,
            span_mm: 11.0,
            inward_mm: 5.0,
            edge: HolderEdgeParams::default(),
            holder: HolderParams::default(),
        }
    }
}

/// What the grid search found. Positions are in the scan's stage frame: image axes, origin
/// where the stereoscope's axis met the holder when the search began.
#[derive(Debug)]
pub struct GridSearchOutcome {
    /// Stitching, markers and the centre (or why there is none).
    pub scan: HolderScan,
    /// The stage position when the search began, µm.
    pub start_um: [f64; 3],
    /// Where the stage stood for each tile (row, col), µm, in scan order.
    pub tile_stage_um: Vec<([usize; 2], [f64; 3])>,
    /// Rig time of the first frame (the one the rim was found in), ms.
    pub started_ms: f64,
    /// Rig time from the first to the last frame, s.
    pub rig_time_s: f64,
}

/// The grid search failed; the stage is at rest.
#[derive(Debug, thiserror::Error)]
pub enum GridSearchError {
    /// A device failed, or Stop was pressed.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// A vision step failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The rim is not in the stereoscope's view.
    #[error("grid search: the holder's rim is not in the stereoscope's view")]
    RimNotInView,
    /// The stage mapping from coarse positioning cannot be inverted.
    #[error("grid search: the stage mapping {0:?} is singular")]
    SingularMapping([[f64; 2]; 2]),
}

/// Stage µm that bring the scan-frame point `view_mm` onto the stereoscope axis, from
/// `start_um` and the measured `table_mm_per_stage_um` (image x = table x, image y = −table y;
/// the view point moves opposite to the holder).
pub fn stage_um_for_view(
    start_um: [f64; 3],
    table_mm_per_stage_um: [[f64; 2]; 2],
    view_mm: [f64; 2],
) -> Result<[f64; 3], GridSearchError> {
    let [[a, b], [c, d]] = table_mm_per_stage_um;
    let j_inv = Matrix2::new(a, b, c, d)
        .try_inverse()
        .ok_or(GridSearchError::SingularMapping(table_mm_per_stage_um))?;
    let delta = j_inv * Vector2::new(-view_mm[0], view_mm[1]);
    Ok([start_um[0] + delta.x, start_um[1] + delta.y, start_um[2]])
}

/// Where the stereoscope looks, holder mm from the scan's start, with the stage at `stage_um`:
/// the inverse of [`stage_um_for_view`].
pub fn view_for_stage_um(
    start_um: [f64; 3],
    table_mm_per_stage_um: [[f64; 2]; 2],
    stage_um: [f64; 3],
) -> [f64; 2] {
    let [[a, b], [c, d]] = table_mm_per_stage_um;
    let moved = Matrix2::new(a, b, c, d)
        * Vector2::new(stage_um[0] - start_um[0], stage_um[1] - start_um[1]);
    [-moved.x, moved.y]
}

/// `target` with each axis brought inside the stage's soft limits: a tile of a holder near the
/// end of the stage's travel is taken where the stage can go, at the view that place gives.
fn within_limits(target: [f64; 3], limits: &[AxisLimits; 3]) -> [f64; 3] {
    std::array::from_fn(|i| target[i].clamp(limits[i].min_um, limits[i].max_um))
}

/// The grid search of seed 000 III-C, in serpentine order from the corner nearest the stage's
/// start. `on_tile` sees every tile as it is taken (row, col).
pub fn grid_search(
    stage: &mut dyn Manipulator,
    stereoscope: &mut dyn Camera,
    table_mm_per_stage_um: [[f64; 2]; 2],
    settings: &GridSearchSettings,
    cancel: &Cancel,
    on_tile: &mut dyn FnMut(&Mat, usize, usize),
) -> Result<GridSearchOutcome, GridSearchError> {
    let first = stereoscope.grab()?;
    let edge =
        detect_holder_edge(&first.image, &settings.edge)?.ok_or(GridSearchError::RimNotInView)?;
    let start_um = stage.position_um()?;
    let inward = [edge.towards_centre[0], -edge.towards_centre[1]];
    let middle = [
        settings.inward_mm * inward[0],
        settings.inward_mm * inward[1],
    ];
    let n = settings.grid.max(1);
    let step = if n > 1 {
        settings.span_mm / (n - 1) as f64
    } else {
        0.0
    };
    let half = (n as f64 - 1.0) / 2.0;
    let view_of = |row: usize, col: usize| {
        [
            middle[0] + (col as f64 - half) * step,
            middle[1] + (row as f64 - half) * step,
        ]
    };
    // The serpentine starts at the corner the stage reaches first (each axis moves on its own,
    // so the longer axis decides); it then ends at the opposite corner, the one nearest the
    // holder centre, from where centering's last move is shortest.
    let reach = |[x, y]: [f64; 2]| x.abs().max(y.abs());
    let corners = [(0, 0), (0, n - 1), (n - 1, 0), (n - 1, n - 1)];
    let (first_row, first_col) = corners
        .into_iter()
        .min_by(|a, b| reach(view_of(a.0, a.1)).total_cmp(&reach(view_of(b.0, b.1))))
        .unwrap_or((0, 0));
    let from = |first: usize, i: usize| if first == 0 { i } else { n - 1 - i };
    let mut tiles = Vec::with_capacity(n * n);
    let mut tile_stage_um = Vec::with_capacity(n * n);
    let mut last_ms = first.timestamp_ms;
    for i in 0..n {
        let row = from(first_row, i);
        for k in 0..n {
            let col = from(first_col, if i % 2 == 0 { k } else { n - 1 - k });
            if cancel.is_cancelled() {
                return Err(DeviceError::cancelled(stereoscope.name(), "grid search").into());
            }
            let view = view_of(row, col);
            let wanted = stage_um_for_view(start_um, table_mm_per_stage_um, view)?;
            let target = within_limits(wanted, &stage.limits_um());
            let view = if target == wanted {
                view
            } else {
                view_for_stage_um(start_um, table_mm_per_stage_um, target)
            };
            stage.move_to_um(target, MoveSpeed::Fast, cancel)?;
            tile_stage_um.push(([row, col], stage.position_um()?));
            let frame = stereoscope.grab()?;
            last_ms = frame.timestamp_ms;
            on_tile(&frame.image, row, col);
            tiles.push(Tile {
                image: frame.image,
                row,
                col,
                center_mm: view,
            });
        }
    }
    let scan = locate_holder(&tiles, settings.edge.um_per_px, &settings.holder)?;
    Ok(GridSearchOutcome {
        scan,
        start_um,
        tile_stage_um,
        started_ms: first.timestamp_ms,
        rig_time_s: (last_ms - first.timestamp_ms) / 1e3,
    })
}

impl GridSearchOutcome {
    /// The holder centre in the scan frame, if found.
    pub fn centre(&self) -> Option<&HolderCentre> {
        self.scan.centre.as_ref().ok()
    }
}
