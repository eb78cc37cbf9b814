//! The glass pipette in the simulated stereoscope's frame (seed 000 III-D: "the pipette
//! initially appears defocused" and is "advanced along the Z-axis toward the stage to improve
//! focus"): a tapered glass tube seen from above, dark along its silhouette where the wall
//! bends light away and paler along its bore, and blurred by the defocus of each part of it:
//! the glass rises away from the tip, so the blur grows along it. The blur is applied in bands
//! of σ (a √2 ladder, each pixel split between its two nearest rungs), each band blurred once.

use super::PipetteMount;
use crate::sim::imd::stereoscope::StereoscopeModel;
use nalgebra::Vector3;
use opencv::core::{self, Mat, Rect, Size, Vec3s};
use opencv::imgproc;
use opencv::prelude::*;

/// The colour glass darkens the view towards, BGR.
const GLASS_BGR: [f64; 3] = [34.0, 37.0, 40.0];
/// Darkness across the bore, and at the silhouette's dark band.
const BORE_DARKNESS: f64 = 0.22;
const EDGE_DARKNESS: f64 = 0.62;
/// The first rung of the σ ladder, px, and the ratio between rungs.
const SIGMA_0: f64 = 0.7;
const RUNG: f64 = std::f64::consts::SQRT_2;

/// The pipette seen from above with its tip at `tip_mm` (table frame) and the stereoscope
/// focused at `focal_plane_z_mm`.
pub struct PipetteInView<'a> {
    /// The pipette as mounted.
    pub mount: &'a PipetteMount,
    /// Its tip, table frame, mm.
    pub tip_mm: Vector3<f64>,
}

/// Sharp darkness (0..1) of the glass at a pixel, from its distance along the projected axis
/// `t` (px, 0 at the tip) and from it `rho` (px), the outer radius there `r` (px), and the bore
/// ratio: anti-aliased over a pixel at the end and the silhouette.
fn darkness(t: f64, rho: f64, r: f64, bore: f64) -> f64 {
    let inside = r - rho;
    let cover = (t + 0.5).clamp(0.0, 1.0) * (inside + 0.5).clamp(0.0, 1.0);
    if cover <= 0.0 {
        return 0.0;
    }
    let wall = (r * (1.0 - bore) * 0.5).max(0.8);
    let edge = (-(inside.max(0.0) / wall).powi(2)).exp();
    let inner = r * (1.0 - bore);
    let bore_line = (-((inside - inner) / (wall * 0.5).max(0.6)).powi(2)).exp();
    cover * (BORE_DARKNESS + EDGE_DARKNESS * edge + 0.2 * bore_line).min(1.0)
}

/// Draw the pipette onto `soft`, the defocused frame in fixed point (`CV_16SC3`, gray levels ×
/// `fixed`), before the sensor noise.
pub fn draw_pipette(
    soft: &mut Mat,
    fixed: f64,
    model: &StereoscopeModel,
    view: &PipetteInView,
    focal_plane_z_mm: f64,
) -> opencv::Result<()> {
    let mount = view.mount;
    let axis = mount.axis();
    let flat = axis.xy().norm();
    if flat < 1e-6 {
        return Ok(());
    }
    let ump = model.um_per_px;
    let dir = [axis.x / flat, -axis.y / flat];
    let tip = model.px_from_table_mm([view.tip_mm.x, view.tip_mm.y]);
    let (w, h) = (f64::from(model.width), f64::from(model.height));
    // Length along the projected axis to the farthest frame corner, px, and the widest glass.
    let t_max = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
        .iter()
        .map(|c| (c[0] - tip[0]) * dir[0] + (c[1] - tip[1]) * dir[1])
        .fold(0.0, f64::max);
    if t_max <= 0.0 {
        return Ok(());
    }
    let s_um = |t: f64| t * ump / flat;
    let r_max = mount.radius_um(s_um(t_max)) / ump + 1.0;
    let z_at = |t: f64| view.tip_mm.z + s_um(t) * 1e-3 * axis.z;
    let sigma_at = |t: f64| model.blur_sigma_px((z_at(t) - focal_plane_z_mm) * 1e3);
    let reach = r_max + 3.0 * sigma_at(t_max) + 2.0;
    let end = [tip[0] + t_max * dir[0], tip[1] + t_max * dir[1]];
    let x0 = (tip[0].min(end[0]) - reach).floor().max(0.0) as i32;
    let y0 = (tip[1].min(end[1]) - reach).floor().max(0.0) as i32;
    let x1 = (tip[0].max(end[0]) + reach).ceil().min(w) as i32;
    let y1 = (tip[1].max(end[1]) + reach).ceil().min(h) as i32;
    if x1 <= x0 || y1 <= y0 {
        return Ok(());
    }
    let bbox = Rect::new(x0, y0, x1 - x0, y1 - y0);
    let rungs = (1..)
        .find(|&k| SIGMA_0 * RUNG.powi(k) >= model.max_sigma_px)
        .unwrap_or(1) as usize
        + 1;
    let mut bands = Bands::new(rungs, bbox.size())?;
    for y in 0..bbox.height {
        let py = f64::from(y0 + y) - tip[1];
        for x in 0..bbox.width {
            let px = f64::from(x0 + x) - tip[0];
            let t = px * dir[0] + py * dir[1];
            let rho = (px * dir[1] - py * dir[0]).abs();
            if t < -1.0 || rho > r_max {
                continue;
            }
            let r = mount.radius_um(s_um(t)) / ump;
            let d = darkness(t, rho, r, mount.bore_ratio);
            if d > 0.0 {
                bands.add(x, y, d, sigma_at(t.max(0.0)))?;
            }
        }
    }
    let dark = bands.blurred()?;
    composite(soft, bbox, &dark, fixed)
}

/// The sharp darkness split by blur σ: one layer per rung of the ladder, with the part of the
/// box each layer reaches.
struct Bands {
    layers: Vec<(Mat, Option<Rect>)>,
    size: Size,
}

impl Bands {
    fn new(rungs: usize, size: Size) -> opencv::Result<Self> {
        let layers = (0..rungs)
            .map(|_| Ok((Mat::zeros_size(size, core::CV_32F)?.to_mat()?, None)))
            .collect::<opencv::Result<_>>()?;
        Ok(Self { layers, size })
    }

    fn add(&mut self, x: i32, y: i32, d: f64, sigma: f64) -> opencv::Result<()> {
        let last = self.layers.len() - 1;
        let k = ((sigma / SIGMA_0).ln() / RUNG.ln()).max(0.0);
        let k0 = (k.floor() as usize).min(last);
        let frac = if k0 == last { 0.0 } else { k - k0 as f64 };
        for (i, share) in [(k0, 1.0 - frac), ((k0 + 1).min(last), frac)] {
            if share <= 0.0 {
                continue;
            }
            let (layer, reach) = &mut self.layers[i];
            *layer.at_2d_mut::<f32>(y, x)? += (d * share) as f32;
            let p = Rect::new(x, y, 1, 1);
            *reach = Some(reach.map_or(p, |r| r | p));
        }
        Ok(())
    }

    /// The darkness, each layer blurred by its rung's σ, summed.
    fn blurred(self) -> opencv::Result<Mat> {
        let mut total = Mat::zeros_size(self.size, core::CV_32F)?.to_mat()?;
        let full = Rect::new(0, 0, self.size.width, self.size.height);
        for (k, (layer, reach)) in self.layers.into_iter().enumerate() {
            let Some(r) = reach else { continue };
            let sigma = SIGMA_0 * RUNG.powi(k as i32);
            let m = (3.0 * sigma).ceil() as i32 + 1;
            let grown = Rect::new(r.x - m, r.y - m, r.width + 2 * m, r.height + 2 * m) & full;
            let part = layer.roi(grown)?.try_clone()?;
            let soft = gaussian(&part, sigma)?;
            let mut dst = total.roi_mut(grown)?;
            let sum = dst.try_clone()?;
            core::add(&sum, &soft, &mut dst, &core::no_array(), -1)?;
        }
        Ok(total)
    }
}

/// A Gaussian blur of σ px; above 3 px on a copy shrunk by an integer factor (the shrink's
/// own spread subtracted), then enlarged back.
fn gaussian(img: &Mat, sigma: f64) -> opencv::Result<Mat> {
    let mut out = Mat::default();
    let zero = Size::new(0, 0);
    let border = core::BORDER_CONSTANT;
    let f = (sigma / 2.0).floor().max(1.0);
    if f < 2.0 || img.cols() < 4 * f as i32 || img.rows() < 4 * f as i32 {
        imgproc::gaussian_blur(img, &mut out, zero, sigma, sigma, border)?;
        return Ok(out);
    }
    let mut small = Mat::default();
    let size = img.size()?;
    let small_size = Size::new(
        (f64::from(size.width) / f).ceil() as i32,
        (f64::from(size.height) / f).ceil() as i32,
    );
    imgproc::resize(img, &mut small, small_size, 0.0, 0.0, imgproc::INTER_AREA)?;
    let s = ((sigma / f).powi(2) - 1.0 / 6.0).max(0.25).sqrt();
    let mut soft = Mat::default();
    imgproc::gaussian_blur(&small, &mut soft, zero, s, s, border)?;
    imgproc::resize(&soft, &mut out, size, 0.0, 0.0, imgproc::INTER_LINEAR)?;
    Ok(out)
}

/// `soft` inside `bbox` darkened towards the glass colour by `dark` (0..1).
fn composite(soft: &mut Mat, bbox: Rect, dark: &Mat, fixed: f64) -> opencv::Result<()> {
    let glass = GLASS_BGR.map(|c| c * fixed);
    let mut roi = soft.roi_mut(bbox)?;
    for y in 0..bbox.height {
        let d_row = dark.at_row::<f32>(y)?;
        let row = roi.at_row_mut::<Vec3s>(y)?;
        for (px, &d) in row.iter_mut().zip(d_row) {
            let d = f64::from(d).clamp(0.0, 1.0);
            if d <= 1e-4 {
                continue;
            }
            for c in 0..3 {
                let v = f64::from(px[c]) * (1.0 - d) + glass[c] * d;
                px[c] = v.round().clamp(-32768.0, 32767.0) as i16;
            }
        }
    }
    Ok(())
}
