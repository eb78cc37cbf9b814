//! The agarose giving way under the needle tip (seed 000 III-D: contact seen as a change in the
//! image at the tip; seed 001's injection point B is the tip touching the agarose): once the tip
//! is below the surface, the gel around it is pressed into a shallow dimple that refracts light,
//! a soft Gaussian shadow (bright field) or glow (dark background) centred on the tip, deeper
//! and wider the further the tip has gone in. The zebrafish rig's needle and the IMD rig's
//! pipette (`crate::sim::imd::pipette::gel`) share the shading, each with its own law.

use super::Ctx;
use crate::sim::CameraModel;
use opencv::core::{self, Mat, Rect, Scalar};
use opencv::prelude::*;

/// How a gel gives way under a tip: the dimple's depth in gray levels and its Gaussian width,
/// both growing with the tip's depth below the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DimpleLaw {
    /// Gray levels of shift at the dimple's centre per µm of depth.
    pub gray_per_um: f64,
    /// Largest shift, gray levels.
    pub max_gray: f64,
    /// Gaussian σ at the surface, µm.
    pub sigma0_um: f64,
    /// Growth of σ per µm of depth.
    pub sigma_per_um: f64,
    /// Depth beyond which σ grows no more, µm.
    pub max_depth_um: f64,
}

/// The MAM's agarose under a zebrafish injection needle.
const NEEDLE_IN_AGAROSE: DimpleLaw = DimpleLaw {
    gray_per_um: 9.0,
    max_gray: 45.0,
    sigma0_um: 12.0,
    sigma_per_um: 0.5,
    max_depth_um: 300.0,
};

impl DimpleLaw {
    /// Gray levels the dimple shifts its centre by at `depth_um` below the surface.
    pub(crate) fn amplitude(&self, depth_um: f64) -> f64 {
        (self.gray_per_um * depth_um).min(self.max_gray)
    }

    /// Gaussian σ of the dimple in µm at `depth_um` below the surface.
    pub(crate) fn sigma_um(&self, depth_um: f64) -> f64 {
        self.sigma0_um + self.sigma_per_um * depth_um.min(self.max_depth_um)
    }
}

/// Draw the dimple of a tip at `tip_rel_axis_um` (z < 0: below the agarose surface) on `img`.
pub(super) fn draw(
    img: &mut Mat,
    ctx: &Ctx,
    camera: &CameraModel,
    tip_rel_axis_um: [f64; 3],
) -> opencv::Result<()> {
    let depth = -tip_rel_axis_um[2];
    if depth <= 0.0 {
        return Ok(());
    }
    let ump = camera.um_per_px;
    let centre = [
        f64::from(ctx.width) / 2.0 + tip_rel_axis_um[0] / ump,
        f64::from(ctx.height) / 2.0 + tip_rel_axis_um[1] / ump,
    ];
    let law = NEEDLE_IN_AGAROSE;
    let sigma = law.sigma_um(depth) / ump;
    let darker = ctx.palette.contrast_sign < 0.0;
    shade(img, centre, sigma, law.amplitude(depth), darker)
}

/// Shade a Gaussian of `sigma_px` and `amplitude` gray levels centred on `centre` (px) into the
/// 8-bit 3-channel `img`: darker (bright field) or brighter, within 3σ.
pub(crate) fn shade(
    img: &mut Mat,
    centre: [f64; 2],
    sigma_px: f64,
    amplitude: f64,
    darker: bool,
) -> opencv::Result<()> {
    let reach = (3.0 * sigma_px).ceil() as i32 + 1;
    let (cx, cy) = (centre[0].round() as i32, centre[1].round() as i32);
    let x0 = (cx - reach).max(0);
    let y0 = (cy - reach).max(0);
    let x1 = (cx + reach).min(img.cols());
    let y1 = (cy + reach).min(img.rows());
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    let rect = Rect::new(x0, y0, x1 - x0, y1 - y0);
    let mut shade =
        Mat::new_rows_cols_with_default(rect.height, rect.width, core::CV_8UC3, Scalar::all(0.0))?;
    for y in 0..rect.height {
        for x in 0..rect.width {
            let dx = f64::from(x0 + x) - centre[0];
            let dy = f64::from(y0 + y) - centre[1];
            let v = amplitude * (-(dx * dx + dy * dy) / (2.0 * sigma_px * sigma_px)).exp();
            let px = shade.at_2d_mut::<core::Vec3b>(y, x)?;
            let g = v.round().clamp(0.0, 255.0) as u8;
            *px = core::Vec3b::from([g, g, g]);
        }
    }
    let mut roi = img.roi_mut(rect)?;
    let base = roi.try_clone()?;
    if darker {
        core::subtract(&base, &shade, &mut roi, &core::no_array(), -1)
    } else {
        core::add(&base, &shade, &mut roi, &core::no_array(), -1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dimple_deepens_and_widens_with_the_tip_s_depth() {
        let law = NEEDLE_IN_AGAROSE;
        assert!(law.amplitude(1.0) < law.amplitude(4.0));
        assert_eq!(law.amplitude(100.0), 45.0);
        assert!(law.sigma_um(10.0) < law.sigma_um(100.0));
    }
}
