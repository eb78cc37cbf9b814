//! The sample holder's rim in the stereoscope image (seed 000 III-C: "once any edge of the
//! sample holder enters the stereoscope's FoV, a 5 × 5 grid search is performed"): whether the
//! rim is in view, how far the image centre lies inside it and which way the holder centre is.

use crate::vision::error::{CvContext, VisionError};
use nalgebra::{Matrix2, Vector2};
use opencv::core::{self, Mat, Point, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

const OP: &str = "holder edge (seed 000 III-C)";

/// What the detector knows of the holder and the camera.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HolderEdgeParams {
    /// Object-side pixel size, µm.
    pub um_per_px: f64,
    /// The holder's radius, µm (seed 000 III-C: a 3.2 cm disk).
    pub holder_radius_um: f64,
    /// The stage around the holder is darker than this in the red channel (the red medium and
    /// the markers are not).
    pub max_stage_red: f64,
    /// Least difference of the mean red level of holder and stage.
    pub min_contrast: f64,
    /// Fewest rim pixels for a fit.
    pub min_rim_px: usize,
}

impl Default for HolderEdgeParams {
    /// The simulated stereoscope: 6 µm/px, a 16 mm radius, the stage below 100 in red, at
    /// least 60 gray levels of contrast and 100 rim pixels.
    fn default() -> Self {
        Self {
            um_per_px: 6.0,
            holder_radius_um: 16_000.0,
            max_stage_red: 100.0,
            min_contrast: 60.0,
            min_rim_px: 100,
        }
    }
}

/// The rim found in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct HolderEdge {
    /// Signed distance from the image centre to the rim along the line through the holder
    /// centre, µm: positive when the image centre lies on the holder.
    pub rim_distance_um: f64,
    /// Unit vector in table x/y (image x, −image y) from the image centre towards the holder
    /// centre.
    pub towards_centre: [f64; 2],
    /// The fitted holder centre in image px (usually far outside the frame).
    pub centre_px: [f64; 2],
    /// Rim pixels used in the fit.
    pub rim_px: usize,
    /// RMS distance of those pixels from the fitted circle, px.
    pub rms_px: f64,
}

/// Find the holder's rim in a BGR frame (seed 000 III-C): in the red channel, smoothed, the
/// stage is what is darker than `max_stage_red` (the red medium, the markers and the resin are
/// not; blobs smaller than [`MIN_STAGE_AREA_PX`], the markers' perforations, are dropped); a rim
/// needs both stage and holder in view, `min_contrast` between them and `min_rim_px` boundary
/// pixels away from the frame's border. Those pixels are fitted by Gauss-Newton with a circle
/// of the known radius, moved to the half-way level of their edge profiles and fitted again.
/// `Ok(None)` when no rim is in view.
pub fn detect_holder_edge(
    image: &Mat,
    params: &HolderEdgeParams,
) -> Result<Option<HolderEdge>, VisionError> {
    if image.typ() != core::CV_8UC3 || image.empty() {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!("expected 8-bit 3-channel BGR, got type {}", image.typ()),
        });
    }
    if !(params.um_per_px > 0.0 && params.holder_radius_um > 0.0) {
        return Err(VisionError::InvalidParams {
            op: OP,
            reason: format!("{params:?}: pixel size and radius must be > 0"),
        });
    }
    let mut red = Mat::default();
    core::extract_channel(image, &mut red, 2).op(OP)?;
    let mut smooth = Mat::default();
    let size = Size::new(0, 0);
    imgproc::gaussian_blur(&red, &mut smooth, size, 2.0, 2.0, core::BORDER_REFLECT).op(OP)?;
    let mut stage = Mat::default();
    let kind = imgproc::THRESH_BINARY_INV;
    imgproc::threshold(&smooth, &mut stage, params.max_stage_red, 255.0, kind).op(OP)?;
    let mut holder = Mat::default();
    core::bitwise_not(&stage, &mut holder, &core::no_array()).op(OP)?;
    let dark_px = core::count_non_zero(&stage).op(OP)?;
    if dark_px == 0 || dark_px == image.rows() * image.cols() {
        return Ok(None);
    }
    let dark = core::mean(&smooth, &stage).op(OP)?[0];
    let bright = core::mean(&smooth, &holder).op(OP)?[0];
    let rim = rim_pixels(&stage)?;
    if bright - dark < params.min_contrast || rim.len() < params.min_rim_px.max(3) {
        return Ok(None);
    }
    let radius_px = params.holder_radius_um / params.um_per_px;
    let towards = centroid_step(&holder, &stage)?;
    // The boundary pixels of the stage lie about a pixel outside the rim: a first fit with
    // that radius, then each point moved to the half-way level of its own edge profile.
    let Some((first, _)) = fit_circle(&rim, radius_px + 1.0, towards) else {
        return Ok(None);
    };
    let refined = refine_points(&smooth, &rim, first)?;
    if refined.len() < params.min_rim_px.max(3) {
        return Ok(None);
    }
    let towards = (first - refined[0]).try_normalize(1e-9).unwrap_or(towards);
    Ok(fit_circle(&refined, radius_px, towards).map(|(c, rms)| {
        let (w, h) = (f64::from(image.cols()), f64::from(image.rows()));
        let table = Vector2::new(c.x - (w - 1.0) / 2.0, (h - 1.0) / 2.0 - c.y) * params.um_per_px;
        let d = table.norm();
        let u = if d > 0.0 { table / d } else { Vector2::zeros() };
        HolderEdge {
            rim_distance_um: params.holder_radius_um - d,
            towards_centre: [u.x, u.y],
            centre_px: [c.x, c.y],
            rim_px: refined.len(),
            rms_px: rms,
        }
    }))
}

/// Half-length of the edge profile sampled across the rim, px.
const PROFILE_PX: f64 = 6.0;

/// Each rim point moved along the normal of the circle around `centre` to where the smoothed
/// red level crosses half-way between the holder's plateau (4–6 px inside) and the stage's
/// (4–6 px outside); points whose profile leaves the frame or shows no clean step are dropped.
fn refine_points(
    smooth: &Mat,
    pts: &[Vector2<f64>],
    centre: Vector2<f64>,
) -> Result<Vec<Vector2<f64>>, VisionError> {
    let (w, h) = (f64::from(smooth.cols()), f64::from(smooth.rows()));
    let steps = (4.0 * PROFILE_PX) as i32;
    let mut out = Vec::with_capacity(pts.len());
    for p in pts {
        let Some(n) = (p - centre).try_normalize(1e-9) else {
            continue;
        };
        let at = |t: f64| p + n * t;
        let (a, b) = (at(-PROFILE_PX), at(PROFILE_PX));
        let inside = |q: Vector2<f64>| q.x >= 0.0 && q.y >= 0.0 && q.x <= w - 1.0 && q.y <= h - 1.0;
        if !inside(a) || !inside(b) {
            continue;
        }
        let mut profile = Vec::with_capacity(steps as usize + 1);
        for i in 0..=steps {
            let t = -PROFILE_PX + f64::from(i) * 0.5;
            profile.push((t, bilinear(smooth, at(t))?));
        }
        let level = |lo: f64, hi: f64| {
            let v: Vec<f64> = profile
                .iter()
                .filter(|(t, _)| (lo..=hi).contains(t))
                .map(|p| p.1)
                .collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        };
        let (bright, dark) = (level(-PROFILE_PX, -4.0), level(4.0, PROFILE_PX));
        let half = 0.5 * (bright + dark);
        if bright - dark < 20.0 {
            continue;
        }
        let crossing = profile.windows(2).find_map(|s| {
            let ((t0, v0), (t1, v1)) = (s[0], s[1]);
            (v0 >= half && v1 < half).then(|| t0 + (v0 - half) / (v0 - v1) * (t1 - t0))
        });
        if let Some(t) = crossing {
            out.push(at(t));
        }
    }
    Ok(out)
}

/// The 8-bit image at a sub-pixel point, bilinear.
fn bilinear(img: &Mat, q: Vector2<f64>) -> Result<f64, VisionError> {
    let (x0, y0) = (q.x.floor(), q.y.floor());
    let (fx, fy) = (q.x - x0, q.y - y0);
    let (x0, y0) = (x0 as i32, y0 as i32);
    let x1 = (x0 + 1).min(img.cols() - 1);
    let y1 = (y0 + 1).min(img.rows() - 1);
    let v = |x: i32, y: i32| img.at_2d::<u8>(y, x).map(|v| f64::from(*v)).op(OP);
    let top = v(x0, y0)? * (1.0 - fx) + v(x1, y0)? * fx;
    let bottom = v(x0, y1)? * (1.0 - fx) + v(x1, y1)? * fx;
    Ok(top * (1.0 - fy) + bottom * fy)
}

/// Dark blobs smaller than this (px²) are not stage: the perforations of the markers.
const MIN_STAGE_AREA_PX: f64 = 1500.0;

/// The stage's boundary pixels, without those within 2 px of the frame's border and those of
/// blobs smaller than [`MIN_STAGE_AREA_PX`].
fn rim_pixels(stage: &Mat) -> Result<Vec<Vector2<f64>>, VisionError> {
    let mut contours = Vector::<Vector<Point>>::new();
    imgproc::find_contours(
        stage,
        &mut contours,
        imgproc::RETR_LIST,
        imgproc::CHAIN_APPROX_NONE,
        Point::new(0, 0),
    )
    .op(OP)?;
    let (w, h) = (stage.cols(), stage.rows());
    let inner = |p: &Point| p.x >= 2 && p.y >= 2 && p.x < w - 2 && p.y < h - 2;
    let mut pts = Vec::new();
    for c in contours.iter() {
        if imgproc::contour_area(&c, false).op(OP)? >= MIN_STAGE_AREA_PX {
            pts.extend(c.to_vec());
        }
    }
    Ok(pts
        .iter()
        .filter(|p| inner(p))
        .map(|p| Vector2::new(f64::from(p.x), f64::from(p.y)))
        .collect())
}

/// Unit vector in image px from the stage's centroid towards the holder's.
fn centroid_step(holder: &Mat, stage: &Mat) -> Result<Vector2<f64>, VisionError> {
    let centroid = |m: &Mat| -> Result<Vector2<f64>, VisionError> {
        let mo = imgproc::moments(m, true).op(OP)?;
        Ok(Vector2::new(mo.m10 / mo.m00, mo.m01 / mo.m00))
    };
    let d = centroid(holder)? - centroid(stage)?;
    Ok(d.try_normalize(1e-9).unwrap_or_else(Vector2::zeros))
}

/// Gauss-Newton fit of a circle of known `radius` to `pts`, starting a radius from their mean
/// along `towards`; the centre and the RMS residual, or `None` if it does not converge.
fn fit_circle(
    pts: &[Vector2<f64>],
    radius: f64,
    towards: Vector2<f64>,
) -> Option<(Vector2<f64>, f64)> {
    let mean = pts.iter().sum::<Vector2<f64>>() / pts.len() as f64;
    let mut c = mean + towards * radius;
    for _ in 0..50 {
        let (mut jtj, mut jtr) = (Matrix2::zeros(), Vector2::zeros());
        for p in pts {
            let d = p - c;
            let n = d.norm();
            if n <= 0.0 {
                continue;
            }
            let j = -d / n;
            jtj += j * j.transpose();
            jtr += j * (n - radius);
        }
        let step = jtj.try_inverse()? * jtr;
        c -= step;
        if step.norm() < 1e-6 {
            break;
        }
    }
    let ss: f64 = pts.iter().map(|p| ((p - c).norm() - radius).powi(2)).sum();
    let rms = (ss / pts.len() as f64).sqrt();
    c.iter().all(|v| v.is_finite()).then_some((c, rms))
}

#[cfg(test)]
mod tests;
