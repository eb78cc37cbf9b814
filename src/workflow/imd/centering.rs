//! Marker-aided centering of seed 000 III-C (issue 12 item 5): the grid search finds the holder
//! centre in the stitched scan ([`super::grid_search`]), and the stage moves it onto the
//! stereoscope's axis. The move does not trust the stage mapping coarse positioning measured
//! (a 1.5 mm probe seen by the context cameras, a few per cent off): the registration placed
//! every tile where the stage really put it, so an affine fit of the registered tile centres
//! against the stage positions they were taken at (eq. 6's cumulative transforms read as a
//! calibration) maps the found centre back to stage µm.

use super::grid_search::{GridSearchError, GridSearchOutcome, GridSearchSettings, grid_search};
use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::holder::HolderScan;
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use opencv::core::Mat;

/// How the holder is centred.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CenteringSettings {
    /// The grid search (5 × 5 over 1.1 cm).
    pub search: GridSearchSettings,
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
    /// The stereoscope's view after the final move (the holder's centre, its cavity and gel).
    pub centred_view: Mat,
    /// Rig time from the first stereoscope frame to the view after the final move, s.
    pub rig_time_s: f64,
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
    let stage_um = [xy[0], xy[1], search.start_um[2]];
    stage.move_to_um(stage_um, MoveSpeed::Fast, cancel)?;
    let view = stereoscope.grab()?;
    Ok(CenteringOutcome {
        rig_time_s: (view.timestamp_ms - search.started_ms) / 1e3,
        centred_view: view.image,
        search,
        centre_mm,
        fit,
        stage_um,
    })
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
