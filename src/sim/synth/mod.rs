//! Synthetic microscope frames for the tests, drawn with OpenCV primitives: an embryo (chorion
//! with a darker, coloured yolk) or a 2-dpf larva (body, yolk ball and extension, eye,
//! pigment), groove walls, dust, a fibre, uneven and tinted light, defocus and noise, in
//! bright-field (dark specimen) or dark-field (bright specimen). Each frame's true scale
//! differs from [`UM_PER_PX`] by up to ±15 %, as an uncalibrated rig would.

mod canvas;
mod specimens;

use opencv::core::{self, CV_8U, CV_32F, CV_32FC3, Mat, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use canvas::{Canvas, blank};
use specimens::{Look, dirt, embryo, larva};

/// Frame size and nominal scale of the synthetic camera.
pub const W: i32 = 800;
pub const H: i32 = 600;
pub const UM_PER_PX: f64 = 6.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    Embryo,
    LarvaHeadUp,
    LarvaHeadDown,
}

pub struct Scene {
    pub frame: Mat,
    /// 255 on the specimen (larva body or chorion).
    pub specimen: Mat,
    pub yolk_center: [f64; 2],
    pub yolk_radius: f64,
}

/// Uneven light: a random linear gradient (±20 %) times vignetting (up to 30 % at the corners).
fn illumination(rng: &mut ChaCha8Rng) -> Mat {
    let mut light = blank(CV_32F, 0.0);
    let (gx, gy) = (rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
    let vignette = rng.random_range(0.0..0.3);
    let (cx, cy) = (f64::from(W) / 2.0, f64::from(H) / 2.0);
    let r_max = cx.hypot(cy);
    for y in 0..H {
        for x in 0..W {
            let (dx, dy) = (f64::from(x) - cx, f64::from(y) - cy);
            let ramp = 1.0 + gx * dx / cx + gy * dy / cy;
            let v = ramp * (1.0 - vignette * (dx.hypot(dy) / r_max).powi(2));
            *light.at_2d_mut::<f32>(y, x).unwrap() = v as f32;
        }
    }
    light
}

/// One synthetic frame of `kind`; `transparent` forces the faint larval body of seed 001
/// Fig. 2b (`None`: either, at random).
pub fn render(kind: Kind, dark_field: bool, seed: u64, transparent: Option<bool>) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut canvas = Canvas::new(dark_field);
    let look = Look {
        um_per_px: UM_PER_PX * rng.random_range(0.85..1.15),
        transparent: transparent.unwrap_or_else(|| rng.random_bool(0.5)),
        yolk_strength: rng.random_range(0.6..1.1),
    };
    let c = [
        f64::from(W) * rng.random_range(0.4..0.6),
        f64::from(H) * rng.random_range(0.42..0.58),
    ];
    let tilt = rng.random_range(-0.35f64..0.35);
    let (yolk_center, yolk_radius) = match kind {
        Kind::Embryo => embryo(&mut canvas, &mut rng, c, &look),
        Kind::LarvaHeadUp => larva(&mut canvas, &mut rng, c, [tilt.sin(), -tilt.cos()], &look),
        Kind::LarvaHeadDown => larva(&mut canvas, &mut rng, c, [tilt.sin(), tilt.cos()], &look),
    };
    dirt(&mut canvas, &mut rng);
    let light = illumination(&mut rng);
    let tint: Vec<f64> = (0..3).map(|_| rng.random_range(0.9..1.1)).collect();
    let mut planes: Vector<Mat> = Vector::new();
    for t in &tint {
        let mut p = Mat::default();
        light.convert_to(&mut p, CV_32F, *t, 0.0).unwrap();
        planes.push(p);
    }
    let mut lit3 = Mat::default();
    core::merge(&planes, &mut lit3).unwrap();
    let mut lit = Mat::default();
    core::multiply(&canvas.light, &lit3, &mut lit, 1.0, -1).unwrap();
    let (gain, offset) = if dark_field {
        (rng.random_range(0.7..1.2), rng.random_range(8.0..25.0))
    } else {
        (rng.random_range(170.0..240.0), 0.0)
    };
    let mut blurred = Mat::default();
    let sigma = rng.random_range(0.8..1.8);
    let k = Size::new(0, 0);
    imgproc::gaussian_blur(&lit, &mut blurred, k, sigma, sigma, core::BORDER_REPLICATE).unwrap();
    let mut noise = blank(CV_32FC3, 0.0);
    core::set_rng_seed(rng.random_range(1..i32::MAX)).unwrap();
    let sd = rng.random_range(2.5..6.0);
    core::randn(&mut noise, &Scalar::all(0.0), &Scalar::all(sd)).unwrap();
    let mut scaled = Mat::default();
    blurred
        .convert_to(&mut scaled, CV_32F, gain, offset)
        .unwrap();
    let mut noisy = Mat::default();
    core::add(&scaled, &noise, &mut noisy, &core::no_array(), -1).unwrap();
    let mut frame = Mat::default();
    noisy.convert_to(&mut frame, CV_8U, 1.0, 0.0).unwrap();
    Scene {
        frame,
        specimen: canvas.specimen,
        yolk_center,
        yolk_radius,
    }
}
