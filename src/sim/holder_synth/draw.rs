//! One tile of the second holder generator: the holder drawn in 8 bits with anti-aliased
//! OpenCV primitives, then light, blur, noise and a tint in float.

use super::SynthLook;
use opencv::core::{self, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

const SHIFT: i32 = 4;

/// The markers of this generator: (ring radius mm, angle rad) of each cross centre.
fn markers(look: &SynthLook) -> Vec<(f64, f64)> {
    let step = std::f64::consts::TAU / 12.0;
    (0..12)
        .flat_map(|i| {
            let a = look.turn_rad + step * f64::from(i);
            [(9.5, a + step / 2.0), (13.5, a)]
        })
        .collect()
}

/// Whether the marker-frame point (radial `r`, tangential `t`, mm) is on the marker.
fn on_marker(r: f64, t: f64) -> bool {
    let bar = |u: f64, v: f64| u.abs() <= 2.0 && v.abs() <= 0.5;
    bar(r, t) || bar(t, r) || (r + 2.0).hypot(t) <= 1.0
}

/// The tile whose image centre is truly at `centre_mm` (stage frame).
pub(super) fn tile(
    look: &SynthLook,
    centre_mm: [f64; 2],
    rng: &mut ChaCha8Rng,
) -> opencv::Result<Mat> {
    let [w, h] = look.size;
    let k = 1e3 / look.um_per_px;
    let mid = [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0];
    let px = |q: [f64; 2]| {
        [
            (q[0] - centre_mm[0]) * k + mid[0],
            (q[1] - centre_mm[1]) * k + mid[1],
        ]
    };
    let fx = |q: [f64; 2]| {
        let p = px(q);
        Point::new((p[0] * 16.0).round() as i32, (p[1] * 16.0).round() as i32)
    };
    let level = |f: f64| Scalar::all((look.resin * f).clamp(0.0, 255.0));
    let mut img = Mat::new_rows_cols_with_default(h, w, core::CV_8UC1, level(0.22))?;
    let disk = |img: &mut Mat, c: [f64; 2], r_mm: f64, f: f64| {
        imgproc::circle(
            img,
            fx(c),
            (r_mm * k * 16.0).round() as i32,
            level(f),
            -1,
            imgproc::LINE_AA,
            SHIFT,
        )
    };
    let hc = look.holder_center_mm;
    disk(&mut img, hc, 16.0, 1.0)?;
    let half_diag_mm = f64::from(w).hypot(f64::from(h)) / 2.0 / k;
    for (rho, a) in markers(look) {
        let (s, c) = a.sin_cos();
        let m = [hc[0] + rho * c, hc[1] + rho * s];
        if (m[0] - centre_mm[0]).hypot(m[1] - centre_mm[1]) > half_diag_mm + 3.5 {
            continue;
        }
        let at = |r: f64, t: f64| [m[0] + r * c - t * s, m[1] + r * s + t * c];
        for (lr, lt) in [(2.0, 0.5), (0.5, 2.0)] {
            let poly = Vector::<Point>::from_iter(
                [(-lr, -lt), (lr, -lt), (lr, lt), (-lr, lt)].map(|(r, t)| fx(at(r, t))),
            );
            imgproc::fill_convex_poly(
                &mut img,
                &poly,
                level(look.marker_fraction),
                imgproc::LINE_AA,
                SHIFT,
            )?;
        }
        disk(&mut img, at(-2.0, 0.0), 1.0, look.marker_fraction)?;
        if look.hole_um > 0.0 {
            let pitch = 4.0 * look.hole_um * 1e-3;
            let n = (3.0 / pitch).ceil() as i32;
            for i in -n..=n {
                for j in -n..=n {
                    let (r, t) = (f64::from(i) * pitch, f64::from(j) * pitch);
                    if on_marker(r, t) {
                        disk(&mut img, at(r, t), look.hole_um * 1e-3, 0.35)?;
                    }
                }
            }
        }
    }
    disk(&mut img, hc, 3.5, 0.42)?;
    disk(&mut img, [hc[0] + 0.3, hc[1] + 0.2], 2.5, 0.72)?;
    finish(&img, look, rng)
}

/// Light (a gradient and vignetting), blur, noise, a faint tint, back to 8-bit BGR.
fn finish(img: &Mat, look: &SynthLook, rng: &mut ChaCha8Rng) -> opencv::Result<Mat> {
    let (w, h) = (img.cols(), img.rows());
    let mut f = Mat::default();
    img.convert_to(&mut f, core::CV_32F, 1.0, 0.0)?;
    let mut soft = Mat::default();
    imgproc::gaussian_blur(
        &f,
        &mut soft,
        Size::new(0, 0),
        look.blur_px,
        look.blur_px,
        core::BORDER_REFLECT,
    )?;
    let (cx, cy) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
    let r_max = cx.hypot(cy);
    let normal = rand_distr::Normal::new(0.0, look.noise)
        .map_err(|e| opencv::Error::new(core::StsBadArg, e.to_string()))?;
    let mut out = vec![0f32; (w * h) as usize];
    for y in 0..h {
        let row = soft.at_row::<f32>(y)?;
        for (x, v) in row.iter().enumerate() {
            let (dx, dy) = (x as f64 - cx, f64::from(y) - cy);
            let light =
                (1.0 + 0.08 * dx / cx) * (1.0 - look.vignette * (dx.hypot(dy) / r_max).powi(2));
            out[(y * w) as usize + x] = (f64::from(*v) * light + rng.sample(normal)) as f32;
        }
    }
    let gray = Mat::new_rows_cols_with_data(h, w, &out)?.try_clone()?;
    let mut channels = Vector::<Mat>::new();
    for gain in [0.96, 1.0, 1.03] {
        let mut c = Mat::default();
        gray.convert_to(&mut c, core::CV_8U, gain, 0.0)?;
        channels.push(c);
    }
    let mut bgr = Mat::default();
    core::merge(&channels, &mut bgr)?;
    Ok(bgr)
}
