//! Marker-aided centering of seed 000 III-C (issue 12 item 5): the grid search finds the holder
//! centre in the stitched scan ([`super::grid_search`]), and the stage moves it onto the
//! stereoscope's axis. The move does not trust the stage mapping coarse positioning measured
//! (a 1.5 mm probe seen by the context cameras, a few per cent off): the registration placed
//! every tile where the stage really put it, so an affine fit of the registered tile centres
//! against the stage positions they were taken at (eq. 6's cumulative transforms read as a
//! calibration) maps the found centre back to stage µm. Our step beyond the seed: the holder's
//! 7 mm cavity is at its centre, and once the markers' centre is on the axis the cavity's rim is
//! in view; its fitted circle gives a last, small correction (the markers' lines leave the
//! centre about 20 µm off, the rim's circle a few µm).

use super::grid_search::{GridSearchError, GridSearchOutcome, GridSearchSettings, grid_search};
use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::gel::{GelParams, GelSighting, locate_cavity};
use crate::vision::holder::HolderScan;
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use opencv::core::Mat;
use opencv::prelude::*;

/// How the holder is centred.
#[derive(Clone, Debug, PartialEq)]
pub struct CenteringSettings {
    /// The grid search (5 × 5 over 1.1 cm).
    pub search: GridSearchSettings,
    /// The holder's central cavity, diameter µm (seed 000 III-C: 7 mm): after the move onto the
    /// markers' centre, the cavity's rim is fitted in the view and a last move puts the
    /// cavity's centre on the axis; `None` = the markers' centre only.
    pub cavity_diameter_um: Option<f64>,
    /// Largest last move the cavity may ask for, µm: beyond it the cavity and the markers
    /// disagree, and the markers' centre is kept.
    pub max_cavity_correction_um: f64,
}

impl Default for CenteringSettings {
    /// Seed 000's 5 × 5 grid search, then the 7 mm cavity's rim, corrections up to 300 µm.
    fn default() -> Self {
        Self {
            search: GridSearchSettings::default(),
            cavity_diameter_um: Some(7_000.0),
            max_cavity_correction_um: 300.0,
        }
    }
}

/// The scan's own stage mapping: registered tile centre (scan frame, mm) = `matrix` · stage
/// (x, y, µm) + `offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanFit {
    /// Scan-frame mm per stage µm.
    pub matrix: [[f64; 2]; 2],
    /// Scan-frame mm at stage (0, 0).
    pub offset_mm: [f64; 2],
    /// RMS distance of the registered tile centres from the fit, µm.
    pub rms_um: f64,
}

impl ScanFit {
    /// The scan-frame point at the image centre with the stage at `stage_um` (x, y), mm.
    pub fn scan_mm_at(&self, stage_um: [f64; 2]) -> [f64; 2] {
        let [[a, b], [c, d]] = self.matrix;
        [
            a * stage_um[0] + b * stage_um[1] + self.offset_mm[0],
            c * stage_um[0] + d * stage_um[1] + self.offset_mm[1],
        ]
    }

    /// Stage µm (x, y) that put the scan-frame point `p_mm` at the image centre.
    pub fn stage_um_for(&self, p_mm: [f64; 2]) -> Option<[f64; 2]> {
        let [[a, b], [c, d]] = self.matrix;
        let inv = Matrix2::new(a, b, c, d).try_inverse()?;
        let s = inv * (Vector2::from(p_mm) - Vector2::from(self.offset_mm));
        Some([s.x, s.y])
    }
}

/// How centering ended: the stage holds the found holder centre on the stereoscope's axis.
#[derive(Debug)]
pub struct CenteringOutcome {
    /// The grid search (mosaic, markers, centre, tile positions).
    pub search: GridSearchOutcome,
    /// The holder centre in the scan frame, mm.
    pub centre_mm: [f64; 2],
    /// The scan's stage mapping the final move was computed with.
    pub fit: ScanFit,
    /// Where the stage was sent, µm.
    pub stage_um: [f64; 3],
    /// The last move the cavity's rim asked for (scan frame, µm), when the cavity was found;
    /// `applied` false when it was beyond `max_cavity_correction_um`.
    pub cavity_correction: Option<CavityCorrection>,
    /// The stereoscope's view after the final move (the holder's centre, its cavity and gel).
    pub centred_view: Mat,
    /// Rig time from the first stereoscope frame to the view after the final move, s.
    pub rig_time_s: f64,
}

/// The cavity's rim against the markers' centre (seed 000 III-C's holder: the cavity is at the
/// holder's centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CavityCorrection {
    /// The cavity's centre minus the markers' centre, scan frame, µm.
    pub offset_um: [f64; 2],
    /// The cavity circle in the view after the markers' move.
    pub cavity: GelSighting,
    /// Whether the last move was made.
    pub applied: bool,
}

/// Centering failed; the stage is at rest.
#[derive(Debug, thiserror::Error)]
pub enum CenteringError {
    /// The grid search failed (a device, Stop, the rim not in view, a vision step).
    #[error(transparent)]
    Search(#[from] GridSearchError),
    /// The scan held too few usable markers for a centre.
    #[error("centering: no holder centre in the scan: {0}")]
    NoCentre(String),
    /// The registered tiles do not determine a stage mapping.
    #[error("centering: the registered tile positions do not determine the stage mapping")]
    NoFit,
    /// The final move failed, or Stop was pressed during it.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The cavity's rim could not be looked for in the centred view.
    #[error("centering: {0}")]
    Vision(#[from] VisionError),
}

/// Centre the holder under the stereoscope (seed 000 III-C): grid search, holder centre, and the
/// move that puts it on the axis. `on_tile` sees every tile as it is taken (row, col);
/// `on_scan` sees the stitched scan (mosaic, pair residuals, markers, centre or why none) before
/// the centre is used, so a failed centering can be looked at too.
pub fn centre_holder(
    stage: &mut dyn Manipulator,
    stereoscope: &mut dyn Camera,
    table_mm_per_stage_um: [[f64; 2]; 2],
    settings: &CenteringSettings,
    cancel: &Cancel,
    on_tile: &mut dyn FnMut(&Mat, usize, usize),
    on_scan: &mut dyn FnMut(&HolderScan),
) -> Result<CenteringOutcome, CenteringError> {
    let search = grid_search(
        stage,
        stereoscope,
        table_mm_per_stage_um,
        &settings.search,
        cancel,
        on_tile,
    )?;
    on_scan(&search.scan);
    let centre_mm = search.centre().map(|c| c.centre_mm).ok_or_else(|| {
        CenteringError::NoCentre(search.scan.centre.as_ref().unwrap_err().clone())
    })?;
    let fit = fit_scan(&search).ok_or(CenteringError::NoFit)?;
    let xy = fit.stage_um_for(centre_mm).ok_or(CenteringError::NoFit)?;
    let mut stage_um = [xy[0], xy[1], search.start_um[2]];
    stage.move_to_um(stage_um, MoveSpeed::Fast, cancel)?;
    let mut view = stereoscope.grab()?;
    let cavity_correction = look_at_cavity(&view.image, settings)?;
    if let Some(c) = cavity_correction.filter(|c| c.applied) {
        let here = fit.scan_mm_at([stage_um[0], stage_um[1]]);
        let to = [
            here[0] + c.offset_um[0] * 1e-3,
            here[1] + c.offset_um[1] * 1e-3,
        ];
        let xy = fit.stage_um_for(to).ok_or(CenteringError::NoFit)?;
        stage_um = [xy[0], xy[1], stage_um[2]];
        stage.move_to_um(stage_um, MoveSpeed::Fast, cancel)?;
        view = stereoscope.grab()?;
    }
    Ok(CenteringOutcome {
        rig_time_s: (view.timestamp_ms - search.started_ms) / 1e3,
        centred_view: view.image,
        search,
        centre_mm,
        fit,
        stage_um,
        cavity_correction,
    })
}

/// Largest relative difference of the fitted cavity diameter from the expected one.
const CAVITY_TOLERANCE: f64 = 0.15;

/// The cavity's rim in the `view` taken with the markers' centre on the axis: how far its
/// centre lies from the image centre, and whether that is within the settings' last move;
/// `None` when the settings look for no cavity or none is seen.
fn look_at_cavity(
    view: &Mat,
    settings: &CenteringSettings,
) -> Result<Option<CavityCorrection>, VisionError> {
    let Some(diameter_um) = settings.cavity_diameter_um else {
        return Ok(None);
    };
    let params = GelParams {
        um_per_px: settings.search.edge.um_per_px,
        diameter_um,
        diameter_tolerance: CAVITY_TOLERANCE,
        ..GelParams::default()
    };
    let Some(cavity) = locate_cavity(view, &params)? else {
        return Ok(None);
    };
    let (w, h) = (view.cols(), view.rows());
    let s = params.um_per_px;
    let offset_um = [
        (cavity.centre_px[0] - 0.5 * f64::from(w - 1)) * s,
        (cavity.centre_px[1] - 0.5 * f64::from(h - 1)) * s,
    ];
    Ok(Some(CavityCorrection {
        offset_um,
        cavity,
        applied: offset_um[0].hypot(offset_um[1]) <= settings.max_cavity_correction_um,
    }))
}

/// The least-squares affine map from the stage positions of the tiles to their registered
/// centres (six unknowns, two equations a tile); `None` with fewer than three tiles or when
/// the positions are degenerate.
pub fn fit_scan(search: &GridSearchOutcome) -> Option<ScanFit> {
    let pairs: Vec<([f64; 2], [f64; 2])> = search
        .scan
        .mosaic
        .placements
        .iter()
        .filter_map(|p| {
            let (_, s) = search.tile_stage_um.iter().find(|(at, _)| *at == p.at)?;
            Some(([s[0], s[1]], p.registered_mm))
        })
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len();
    let mean = |i: usize| pairs.iter().map(|(s, _)| s[i]).sum::<f64>() / n as f64;
    let m = [mean(0), mean(1)];
    let a = DMatrix::from_fn(n, 3, |r, c| match c {
        0 => pairs[r].0[0] - m[0],
        1 => pairs[r].0[1] - m[1],
        _ => 1.0,
    });
    let svd = a.clone().svd(true, true);
    if svd.singular_values.min() < 1e-6 * svd.singular_values.max() {
        return None;
    }
    let solve = |i: usize| {
        let b = DVector::from_fn(n, |r, _| pairs[r].1[i]);
        svd.solve(&b, 1e-12).ok()
    };
    let (x, y) = (solve(0)?, solve(1)?);
    let matrix = [[x[0], x[1]], [y[0], y[1]]];
    let offset_mm = [
        x[2] - x[0] * m[0] - x[1] * m[1],
        y[2] - y[0] * m[0] - y[1] * m[1],
    ];
    let ss: f64 = pairs
        .iter()
        .map(|(s, p)| {
            let q = [
                matrix[0][0] * s[0] + matrix[0][1] * s[1] + offset_mm[0],
                matrix[1][0] * s[0] + matrix[1][1] * s[1] + offset_mm[1],
            ];
            (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
        })
        .sum();
    Some(ScanFit {
        matrix,
        offset_mm,
        rms_um: (ss / n as f64).sqrt() * 1e3,
    })
}
