//! The simulated stereoscope camera looking down the optical axis at the sample holder (seed 000
//! II-A, II-C, III-B, III-C): a 3.2 cm disk of white BioMed resin with a faint print texture, the
//! 7 mm cavity of red medium (phenol red) holding a ~5 mm agarose gel, the 24 thinned and
//! perforated hybrid markers, the dark stage around it; Gaussian defocus blur that grows strictly
//! with the distance of the holder's top face from the focal plane, and sensor noise.
//!
//! Image axes: image x = table +x, image y = table −y (looking down), the image centre on the
//! optical axis (table x = y = 0). Textures are fixed to the holder, so they move with the stage.
//! No vignetting: the frame is evenly lit.

//! Split by concern: `model` the camera and its defocus, `holder` the sample holder and the
//! ground truth of its rim, `texture` the per-thread holder-fixed textures and noise, `draw` the
//! sharp frame, `defocus` the blur.

mod defocus;
mod draw;
mod holder;
mod model;
mod texture;

#[cfg(test)]
mod tests;

pub use holder::{HolderEdgeTruth, MarkerPlacement, SampleHolder, holder_edge_truth};
pub use model::StereoscopeModel;

use crate::sim::imd::pipette::gel::draw_dimple;
use crate::sim::imd::pipette::stereo::{PipetteInView, draw_pipette};
use crate::vision::error::{CvContext, VisionError};
use defocus::defocused;
use draw::compose;
use opencv::core::Mat;
use texture::with_cache;

/// Render the stereoscope frame (8-bit BGR) with the holder's top-face centre at
/// `holder_centre_table_mm`: defocus in µm is `(z − focal_plane_z_mm)·1000` (seed 000 III-B),
/// blurred by [`StereoscopeModel::blur_sigma_px`]; the noise pattern is fixed by `noise_seed`, so
/// the same arguments give the same frame. About 10–14 ms for 1280 × 1024 px on two cores;
/// the textures (about 50 MB at that size) are built once per thread, model and holder.
pub fn render_stereoscope(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_table_mm: [f64; 3],
    focal_plane_z_mm: f64,
    noise_seed: u64,
) -> Result<Mat, VisionError> {
    let extras = StereoExtras::default();
    render_stereoscope_with(
        model,
        holder,
        holder_centre_table_mm,
        focal_plane_z_mm,
        &extras,
        noise_seed,
    )
}

/// [`render_stereoscope`] with the pipette and the lamp's brightness of `extras`: the dimple
/// is shaded into the sharp holder, the pipette drawn over the defocused frame with its own
/// depth-dependent blur, then the lamp's gain and the noise.
pub fn render_stereoscope_with(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_table_mm: [f64; 3],
    focal_plane_z_mm: f64,
    extras: &StereoExtras,
    noise_seed: u64,
) -> Result<Mat, VisionError> {
    model.check()?;
    if holder_centre_table_mm.iter().any(|v| !v.is_finite()) || !focal_plane_z_mm.is_finite() {
        return Err(VisionError::InvalidParams {
            op: OP,
            reason: format!(
                "holder centre {holder_centre_table_mm:?} mm or focal plane {focal_plane_z_mm} mm is not finite"
            ),
        });
    }
    let defocus_um = (holder_centre_table_mm[2] - focal_plane_z_mm) * 1e3;
    with_cache(model, holder, |cache| {
        let mut sharp = compose(cache, holder_centre_table_mm)?;
        if let Some(view) = &extras.pipette {
            let centre = holder_centre_table_mm.into();
            draw_dimple(&mut sharp, model, holder, &centre, &view.tip_mm)?;
        }
        let mut soft = defocused(&sharp, model.blur_sigma_px(defocus_um))?;
        if let Some(view) = &extras.pipette {
            draw_pipette(&mut soft, defocus::FIXED, model, view, focal_plane_z_mm)?;
        }
        if extras.lamp_gain != 1.0 {
            use opencv::prelude::MatTraitConst;
            let bright = std::mem::take(&mut soft);
            bright.convert_to(&mut soft, -1, extras.lamp_gain, 0.0)?;
        }
        cache.with_noise(&soft, noise_seed)
    })
    .op(OP)
}

/// What the stereoscope sees besides the holder: the pipette (and the dimple its tip presses
/// into the gel, seed 000 III-D), and the lamp's brightness this frame (1: nominal; a lamp's
/// ripple or flicker moves it by a percent or so).
pub struct StereoExtras<'a> {
    /// The pipette, if it is over the stage.
    pub pipette: Option<PipetteInView<'a>>,
    /// Brightness factor of the lamp.
    pub lamp_gain: f64,
}

impl Default for StereoExtras<'_> {
    fn default() -> Self {
        Self {
            pipette: None,
            lamp_gain: 1.0,
        }
    }
}

const OP: &str = "stereoscope render";
