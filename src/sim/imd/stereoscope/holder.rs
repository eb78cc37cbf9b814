//! The sample holder of seed 000 II-C and III-C in its own frame (disk, cavity, gel, the hybrid
//! markers) and the ground truth of where its rim lies in the stereoscope's view (III-C).

use super::{StereoscopeModel, render_stereoscope};
use crate::vision::VisionError;
use crate::vision::holder::Tile;

/// One hybrid marker of seed 000 III-C: a cross with a circle at the end of its radial arm that
/// points towards the holder centre.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerPlacement {
    /// Distance of the cross centre from the holder centre, mm.
    pub radius_mm: f64,
    /// Direction of the cross centre from the holder centre, degrees from holder +x towards +y.
    pub angle_deg: f64,
}

/// The sample holder of seed 000 II-C and III-C, in its own frame (mm, origin at the centre of
/// its top face, axes parallel to the table's).
#[derive(Clone, Debug, PartialEq)]
pub struct SampleHolder {
    /// Disk diameter, mm.
    pub diameter_mm: f64,
    /// Diameter of the central cavity filled with red medium, mm.
    pub cavity_diameter_mm: f64,
    /// Diameter of the agarose gel disk in the cavity, mm.
    pub gel_diameter_mm: f64,
    /// Where the gel's centre lies, mm from the holder centre.
    pub gel_offset_mm: [f64; 2],
    /// Length of each bar of a marker's cross, mm.
    pub cross_arm_mm: f64,
    /// Width of each bar of a marker's cross, mm.
    pub cross_width_mm: f64,
    /// Radius of a marker's circle, centred at the inner end of the radial bar, mm.
    pub circle_radius_mm: f64,
    /// The markers.
    pub markers: Vec<MarkerPlacement>,
}

impl Default for SampleHolder {
    /// Seed 000 III-C: 32 mm disk, 7 mm cavity, 5 mm gel (II-C) slightly off centre, and 24
    /// markers (4 mm × 1 mm cross bars, 1 mm-radius circle): 8 on an inner ring at 8 mm and 16 on
    /// an outer ring at 13 mm, staggered so that no two touch.
    fn default() -> Self {
        let inner = (0..8).map(|i| MarkerPlacement {
            radius_mm: 8.0,
            angle_deg: 22.5 + 45.0 * f64::from(i),
        });
        let outer = (0..16).map(|i| MarkerPlacement {
            radius_mm: 13.0,
            angle_deg: 11.25 + 22.5 * f64::from(i),
        });
        Self {
            diameter_mm: 32.0,
            cavity_diameter_mm: 7.0,
            gel_diameter_mm: 5.0,
            gel_offset_mm: [0.25, -0.15],
            cross_arm_mm: 4.0,
            cross_width_mm: 1.0,
            circle_radius_mm: 1.0,
            markers: inner.chain(outer).collect(),
        }
    }
}

impl SampleHolder {
    /// The 5 × 5 grid search of seed 000 III-C over 1.1 cm as the simulated stereoscope sees it,
    /// in focus, for scan files and tests. The stage frame of the tiles is the holder's with y
    /// flipped (image +y = stage +y) and its origin at `-holder_center_mm`, so the holder centre
    /// lies at `holder_center_mm` in it; the middle tile's centre is `scan_centre_mm` there.
    pub fn grid_scan(
        &self,
        model: &StereoscopeModel,
        scan_centre_mm: [f64; 2],
        holder_center_mm: [f64; 2],
        noise_seed: u64,
    ) -> Result<Vec<Tile>, VisionError> {
        let step = 11.0 / 4.0;
        let mut tiles = Vec::with_capacity(25);
        for row in 0..5 {
            for col in 0..5 {
                let center_mm = [
                    scan_centre_mm[0] + (col as f64 - 2.0) * step,
                    scan_centre_mm[1] + (row as f64 - 2.0) * step,
                ];
                let view = [
                    center_mm[0] - holder_center_mm[0],
                    center_mm[1] - holder_center_mm[1],
                ];
                let seed = noise_seed
                    .wrapping_mul(31)
                    .wrapping_add((row * 5 + col) as u64);
                let image = render_stereoscope(model, self, [-view[0], view[1], 0.0], 0.0, seed)?;
                tiles.push(Tile {
                    image,
                    row,
                    col,
                    center_mm,
                });
            }
        }
        Ok(tiles)
    }
}

/// Where the holder's rim lies relative to the optical axis, the ground truth of the holder edge
/// detector (seed 000 III-C: "once any edge of the sample holder enters the stereoscope's FoV").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HolderEdgeTruth {
    /// Signed distance from the image centre to the rim along the line through the holder
    /// centre, µm: positive when the image centre lies on the holder.
    pub rim_distance_um: f64,
    /// Unit vector in the table's x/y from the image centre towards the holder centre (zero
    /// when they coincide).
    pub towards_centre: [f64; 2],
    /// True when the rim crosses the frame.
    pub rim_in_view: bool,
}

/// The true rim position for the holder centred at `holder_centre_table_mm` (seed 000 III-C).
pub fn holder_edge_truth(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_table_mm: [f64; 3],
) -> HolderEdgeTruth {
    let [cx, cy, _] = holder_centre_table_mm;
    let d = cx.hypot(cy);
    let r = holder.diameter_mm / 2.0;
    let towards_centre = if d > 0.0 {
        [cx / d, cy / d]
    } else {
        [0.0, 0.0]
    };
    let [fw, fh] = model.field_of_view_mm();
    let (hw, hh) = (fw / 2.0, fh / 2.0);
    let near = (cx.abs() - hw).max(0.0).hypot((cy.abs() - hh).max(0.0));
    let far = (cx.abs() + hw).hypot(cy.abs() + hh);
    HolderEdgeTruth {
        rim_distance_um: (r - d) * 1e3,
        towards_centre,
        rim_in_view: near <= r && r <= far,
    }
}
