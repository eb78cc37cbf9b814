//! The nano injector and its pipette in the context cameras' frames (seed 000 Fig. 2 and 7):
//! the injector's body and the glass capillary as cylinders along the pipette's axis, drawn as
//! their silhouettes (a quad per cylinder, offset across the view direction by the radius).

use super::draw::{View, fill_convex};
use crate::sim::imd::pipette::PipetteMount;
use crate::vision::error::VisionError;
use nalgebra::{Point2, Point3, Vector3};
use opencv::core::Mat;

/// Gray levels of the glass and of the injector's body.
const GLASS: f64 = 205.0;
const BODY: f64 = 70.0;
/// Where the injector's body begins and ends along the axis from the tip, and its radius, mm
/// (an R-480-like body behind the pipette holder).
const BODY_MM: [f64; 2] = [60.0, 170.0];
const BODY_RADIUS_MM: f64 = 9.0;
/// The glass the context cameras can resolve: from the end of the taper to the body, mm.
const GLASS_FROM_MM: f64 = 3.0;

/// Draws the injector and the pipette whose tip is at `tip_mm` (table frame).
pub(super) fn draw_injector(
    canvas: &mut Mat,
    view: &View,
    mount: &PipetteMount,
    tip_mm: &Vector3<f64>,
) -> Result<(), VisionError> {
    let axis = mount.axis();
    let eye = view.pose.inverse().translation.vector;
    let glass_r = mount.capillary_diameter_um * 0.5e-3;
    for (from, to, radius, gray) in [
        (GLASS_FROM_MM, BODY_MM[0], glass_r, GLASS),
        (BODY_MM[0], BODY_MM[1], BODY_RADIUS_MM, BODY),
    ] {
        let (a, b) = (tip_mm + axis * from, tip_mm + axis * to);
        let across = axis.cross(&(a - eye));
        if across.norm() < 1e-9 {
            continue;
        }
        let n = across.normalize() * radius;
        let corners = [a + n, b + n, b - n, a - n];
        let px: Option<Vec<Point2<f64>>> = corners
            .iter()
            .map(|c| view.project(&Point3::from(*c)))
            .collect();
        if let Some(px) = px {
            fill_convex(canvas, &px, gray)?;
        }
    }
    Ok(())
}
