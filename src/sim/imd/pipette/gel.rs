//! The agarose gel under the pipette (seed 000 III-D, Fig. 5): where its surface is, how far the
//! tip presses into it (the truth a contact test is judged by), and the dimple that pressing
//! makes in the stereoscope image, shaded by the zebrafish rig's dimple with the IMD gel's law.

use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel};
use crate::sim::render::dimple::{DimpleLaw, shade};
use nalgebra::Vector3;
use opencv::core::Mat;

/// The IMD gel under a 40 µm glass tip seen at 6 µm/px: the surface around the tip tilts over
/// about a hundred µm (the agarose is soft and the tip blunt), a few gray levels per µm.
const PIPETTE_IN_GEL: DimpleLaw = DimpleLaw {
    gray_per_um: 5.0,
    max_gray: 40.0,
    sigma0_um: 50.0,
    sigma_per_um: 1.5,
    max_depth_um: 200.0,
};

/// How far, µm, the tip at `tip_mm` (table frame) is below the surface of `holder`'s gel whose
/// holder's top-face centre is at `holder_centre_mm`: 0 above the surface or beside the gel.
/// The gel's surface is flush with the holder's top face (seed 000 II-C).
pub fn indentation_um(
    holder: &SampleHolder,
    holder_centre_mm: &Vector3<f64>,
    tip_mm: &Vector3<f64>,
) -> f64 {
    if !over_gel(holder, holder_centre_mm, tip_mm) {
        return 0.0;
    }
    ((holder_centre_mm.z - tip_mm.z) * 1e3).max(0.0)
}

/// True when the tip at `tip_mm` is above or in the gel's disk (seen from above).
pub fn over_gel(
    holder: &SampleHolder,
    holder_centre_mm: &Vector3<f64>,
    tip_mm: &Vector3<f64>,
) -> bool {
    let g = holder.gel_offset_mm;
    let dx = tip_mm.x - (holder_centre_mm.x + g[0]);
    let dy = tip_mm.y - (holder_centre_mm.y + g[1]);
    dx.hypot(dy) < holder.gel_diameter_mm / 2.0
}

/// Shade the dimple of a tip at `tip_mm` into the sharp stereoscope frame `img` (8-bit BGR),
/// when it presses into the gel (seed 000 III-D: "slight contact with the gel produces
/// pronounced surface deformation").
pub fn draw_dimple(
    img: &mut Mat,
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_mm: &Vector3<f64>,
    tip_mm: &Vector3<f64>,
) -> opencv::Result<()> {
    let depth = indentation_um(holder, holder_centre_mm, tip_mm);
    if depth <= 0.0 {
        return Ok(());
    }
    let centre = model.px_from_table_mm([tip_mm.x, tip_mm.y]);
    let law = PIPETTE_IN_GEL;
    let sigma = law.sigma_um(depth) / model.um_per_px;
    shade(img, centre, sigma, law.amplitude(depth), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_tip_below_the_surface_and_over_the_gel_presses_into_it() {
        let holder = SampleHolder::default();
        let c = Vector3::new(1.0, 2.0, 80.0);
        let g = holder.gel_offset_mm;
        let over = Vector3::new(1.0 + g[0], 2.0 + g[1], 79.99);
        assert!((indentation_um(&holder, &c, &over) - 10.0).abs() < 1e-6);
        let above = Vector3::new(over.x, over.y, 80.01);
        assert_eq!(indentation_um(&holder, &c, &above), 0.0);
        let beside = Vector3::new(over.x + 3.0, over.y, 79.99);
        assert_eq!(indentation_um(&holder, &c, &beside), 0.0);
    }
}
