//! The agarose giving way under the needle tip (seed 000 III-D: contact seen as a change in the
//! image at the tip; seed 001's injection point B is the tip touching the agarose): once the tip
//! is below the surface, the gel around it is pressed into a shallow dimple that refracts light,
//! a soft Gaussian shadow (bright field) or glow (dark background) centred on the tip, deeper
//! and wider the further the tip has gone in.

use super::Ctx;
use crate::sim::CameraModel;
use opencv::core::{self, Mat, Rect, Scalar};
use opencv::prelude::*;

/// Gray levels the dimple shifts its centre by at `depth_um` below the surface.
fn amplitude(depth_um: f64) -> f64 {
    (9.0 * depth_um).min(45.0)
}

/// Gaussian σ of the dimple in µm at `depth_um` below the surface.
fn sigma_um(depth_um: f64) -> f64 {
    12.0 + 0.5 * depth_um.min(300.0)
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
    let sigma = sigma_um(depth) / ump;
    let reach = (3.0 * sigma).ceil() as i32 + 1;
    let (cx, cy) = (centre[0].round() as i32, centre[1].round() as i32);
    let x0 = (cx - reach).max(0);
    let y0 = (cy - reach).max(0);
    let x1 = (cx + reach).min(ctx.width);
    let y1 = (cy + reach).min(ctx.height);
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    let rect = Rect::new(x0, y0, x1 - x0, y1 - y0);
    let mut shade =
        Mat::new_rows_cols_with_default(rect.height, rect.width, core::CV_8UC3, Scalar::all(0.0))?;
    let a = amplitude(depth);
    for y in 0..rect.height {
        for x in 0..rect.width {
            let dx = f64::from(x0 + x) - centre[0];
            let dy = f64::from(y0 + y) - centre[1];
            let v = a * (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
            let px = shade.at_2d_mut::<core::Vec3b>(y, x)?;
            let g = v.round().clamp(0.0, 255.0) as u8;
            *px = core::Vec3b::from([g, g, g]);
        }
    }
    let mut roi = img.roi_mut(rect)?;
    let base = roi.try_clone()?;
    if ctx.palette.contrast_sign < 0.0 {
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
        assert!(amplitude(1.0) < amplitude(4.0));
        assert_eq!(amplitude(100.0), 45.0);
        assert!(sigma_um(10.0) < sigma_um(100.0));
    }
}
