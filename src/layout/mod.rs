//! Sample-carrier layouts: the microstructural agarose medium (MAM) of seed 001 Fig. 4–5, read
//! from TOML files in `layouts/` rather than built from constants.
//!
//! Wells are addressed as in seed 001 Fig. 5: row `m` in 1..=M from the top, column `n` in
//! 1..=N from the left. Dish coordinates are µm with well (1, 1) at the origin, x growing with
//! `n` and y growing downward with `m`.

mod parse;
#[cfg(test)]
mod tests;

pub use parse::LayoutError;

/// Most rows, and most columns, a layout may have. A MAM holds tens of wells (seed 001 Fig. 5:
/// 8 × 11) and a 1536-well plate 32 × 48; a larger grid is taken as a typo (a choice, not a
/// documented limit), so the app never walks billions of wells.
pub const MAX_GRID_LINES: u32 = 1000;

/// Widest span of a layout along x or y (pitch × count), in µm: 1 m, far beyond any stage's
/// travel (MLS203: 110 × 75 mm), so every well centre stays finite (a choice, not a documented
/// limit).
pub const MAX_GRID_EXTENT_UM: f64 = 1_000_000.0;

use serde::Deserialize;
use std::path::Path;

/// What a MAM zone holds (seed 001 Fig. 4a: embryo array, head-up and head-down larva arrays).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SampleKind {
    /// A chorionated embryo in a round pit (seed 001 Fig. 1c).
    Embryo,
    /// A 2 dpf larva lying along y with its head toward −y, the top of the image (Fig. 4a yellow).
    LarvaHeadUp,
    /// A 2 dpf larva lying along y with its head toward +y, the bottom of the image (Fig. 4a orange).
    LarvaHeadDown,
}

impl std::fmt::Display for SampleKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Embryo => "embryo",
            Self::LarvaHeadUp => "larva (head up)",
            Self::LarvaHeadDown => "larva (head down)",
        })
    }
}

impl SampleKind {
    /// True for both larva orientations.
    pub fn is_larva(self) -> bool {
        matches!(self, Self::LarvaHeadUp | Self::LarvaHeadDown)
    }
}

/// The footprint of one groove cast by the 3D-printed mold (seed 001 Fig. 4a): `width_um` along
/// x, `length_um` along y. The groove is a rounded slot whose end radius is half the smaller side,
/// so a square footprint is a round pit.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Groove {
    /// Extent along x in µm.
    pub width_um: f64,
    /// Extent along y in µm.
    pub length_um: f64,
}

/// A rectangular block of wells holding one kind of sample (seed 001 Fig. 4a wireframes).
/// `rows` and `columns` are inclusive 1-based ranges `[first, last]` in the Fig. 5 numbering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zone {
    /// What every well of the zone holds.
    pub kind: SampleKind,
    /// First and last row (1-based, inclusive).
    pub rows: [u32; 2],
    /// First and last column (1-based, inclusive).
    pub columns: [u32; 2],
    /// The groove footprint of every well of the zone.
    pub groove: Groove,
}

impl Zone {
    /// True when well (m, n) lies in the zone.
    pub fn contains(&self, m: u32, n: u32) -> bool {
        (self.rows[0]..=self.rows[1]).contains(&m)
            && (self.columns[0]..=self.columns[1]).contains(&n)
    }
}

/// One well of a zone: its Fig. 5 address, what it holds, where it is and its groove.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Well {
    /// Row, 1-based (seed 001 Fig. 5 M).
    pub m: u32,
    /// Column, 1-based (seed 001 Fig. 5 N).
    pub n: u32,
    /// What the well holds.
    pub kind: SampleKind,
    /// Groove centre in dish µm.
    pub center_um: [f64; 2],
    /// The groove footprint.
    pub groove: Groove,
}

/// A validated MAM layout: an M × N grid of grooves on a regular pitch, divided into zones
/// (seed 001 Fig. 4a, Fig. 5: M = 8, N = 11, 48 embryos and 40 larvae).
#[derive(Clone, Debug, PartialEq)]
pub struct MamLayout {
    /// Human-readable name shown in the UI.
    pub name: String,
    /// Number of rows M.
    pub rows: u32,
    /// Number of columns N.
    pub columns: u32,
    /// Centre-to-centre distance of columns (the Fig. 5 Δx) in µm.
    pub pitch_x_um: f64,
    /// Centre-to-centre distance of rows (the Fig. 5 Δy) in µm.
    pub pitch_y_um: f64,
    /// Non-overlapping zones inside the grid; wells in no zone are empty.
    pub zones: Vec<Zone>,
}

impl MamLayout {
    /// Read and validate a layout file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LayoutError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| LayoutError::Read {
            file: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parse and validate layout text; `source_name` names it in errors (usually the path).
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, LayoutError> {
        parse::parse(text, source_name)
    }

    /// Centre of well (m, n) in dish µm: well (1, 1) at (0, 0), x grows with n, y grows downward
    /// with m (seed 001 Fig. 5 Δx, Δy). Addresses outside the grid extrapolate the pitch.
    pub fn well_center_um(&self, m: u32, n: u32) -> [f64; 2] {
        [
            (f64::from(n) - 1.0) * self.pitch_x_um,
            (f64::from(m) - 1.0) * self.pitch_y_um,
        ]
    }

    /// The grid cell (m, n) whose pitch box contains the dish point `dish_um` (the well a
    /// stage position brings under the optical axis, seed 001 Fig. 5), or `None` outside the grid.
    pub fn well_under_axis(&self, dish_um: [f64; 2]) -> Option<(u32, u32)> {
        let n = (dish_um[0] / self.pitch_x_um + 1.5).floor();
        let m = (dish_um[1] / self.pitch_y_um + 1.5).floor();
        let inside = |i: f64, count: u32| i >= 1.0 && i <= f64::from(count);
        (inside(m, self.rows) && inside(n, self.columns)).then_some((m as u32, n as u32))
    }

    /// The zone holding well (m, n), if any.
    pub fn zone_at(&self, m: u32, n: u32) -> Option<&Zone> {
        self.zones.iter().find(|z| z.contains(m, n))
    }

    /// What well (m, n) holds, or `None` for a well in no zone or outside the grid.
    pub fn kind_at(&self, m: u32, n: u32) -> Option<SampleKind> {
        self.zone_at(m, n).map(|z| z.kind)
    }

    /// Every well that lies in a zone, row by row from (1, 1) (seed 001 Fig. 5 numbering).
    pub fn wells(&self) -> impl Iterator<Item = Well> + '_ {
        (1..=self.rows).flat_map(move |m| {
            (1..=self.columns).filter_map(move |n| {
                self.zone_at(m, n).map(|z| Well {
                    m,
                    n,
                    kind: z.kind,
                    center_um: self.well_center_um(m, n),
                    groove: z.groove,
                })
            })
        })
    }
}
