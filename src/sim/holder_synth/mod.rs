//! A second, independent generator of grid-search scans of the sample holder (seed 000 III-C),
//! for the centering tests: its own marker arrangement (two rings of 12 at 9.5 and 13.5 mm,
//! the whole holder turned by a random angle), resin and marker levels, perforations or none,
//! a random tile size and pixel size, uneven light with vignetting, Gaussian blur, sensor
//! noise, and tiles taken up to ~10 µm (σ) away from where the manifest says. It draws straight
//! in the stage frame of the scan manifest (image +x = stage +x, image +y = stage +y) with
//! OpenCV primitives and shares no code with the stereoscope renderer, so the pipeline is not
//! only tested on the simulator it runs beside.

mod draw;

use crate::vision::holder::Tile;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One drawn scan and its truth.
#[derive(Debug)]
pub struct SynthScan {
    /// The 5 × 5 tiles with their commanded (manifest) centres.
    pub tiles: Vec<Tile>,
    /// Pixel size, µm.
    pub um_per_px: f64,
    /// Where the holder centre truly is, stage mm.
    pub holder_center_mm: [f64; 2],
    /// Where each tile's image centre truly was, stage mm (the manifest's are commanded).
    pub true_centers_mm: Vec<[f64; 2]>,
}

/// The look and placement of one scan, drawn from a seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthLook {
    /// Tile size, px.
    pub size: [i32; 2],
    /// Pixel size, µm.
    pub um_per_px: f64,
    /// Holder centre, stage mm.
    pub holder_center_mm: [f64; 2],
    /// The holder's turn, radians.
    pub turn_rad: f64,
    /// The grid's middle tile, stage mm.
    pub scan_centre_mm: [f64; 2],
    /// Resin gray level.
    pub resin: f64,
    /// Marker level as a fraction of the resin.
    pub marker_fraction: f64,
    /// Perforation hole radius, µm (0: none).
    pub hole_um: f64,
    /// Blur sigma, px.
    pub blur_px: f64,
    /// Noise sigma, gray levels.
    pub noise: f64,
    /// Vignetting: light falls by this fraction at the corners.
    pub vignette: f64,
    /// Standard deviation of the tiles' true positions about the manifest's, µm.
    pub position_error_um: f64,
}

impl SynthLook {
    /// A random look: pixel size 7–10 µm, tiles 700–1000 px wide (4:3 to 5:4), the grid's
    /// middle 5–10 mm from the holder centre in any direction, resin 150–235, markers at 45–72 %
    /// of it, holes of 0–70 µm, blur 0.6–2.5 px, noise 1–6 levels, vignetting up to 35 %,
    /// positions off by 10 µm (σ).
    pub fn random(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_401d);
        let w = rng.random_range(700..1000);
        let h = (f64::from(w) * rng.random_range(0.75..0.8)) as i32;
        let r = rng.random_range(5.0..10.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let centre = [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)];
        Self {
            size: [w, h],
            um_per_px: rng.random_range(7.0..10.0),
            holder_center_mm: centre,
            turn_rad: rng.random_range(0.0..std::f64::consts::TAU),
            scan_centre_mm: [centre[0] + r * phi.cos(), centre[1] + r * phi.sin()],
            resin: rng.random_range(150.0..235.0),
            marker_fraction: rng.random_range(0.45..0.72),
            hole_um: if rng.random_bool(0.25) {
                0.0
            } else {
                rng.random_range(25.0..70.0)
            },
            blur_px: rng.random_range(0.6..2.5),
            noise: rng.random_range(1.0..6.0),
            vignette: rng.random_range(0.0..0.35),
            position_error_um: 10.0,
        }
    }
}

/// Draw the 5 × 5 scan over 1.1 cm of `look` (seed 000 III-C); `seed` fixes the noise and
/// the position errors.
pub fn synth_scan(look: &SynthLook, seed: u64) -> opencv::Result<SynthScan> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = rand_distr::Normal::new(0.0, look.position_error_um * 1e-3)
        .map_err(|e| opencv::Error::new(opencv::core::StsBadArg, e.to_string()))?;
    let step = 11.0 / 4.0;
    let mut tiles = Vec::with_capacity(25);
    let mut true_centers_mm = Vec::with_capacity(25);
    for row in 0..5 {
        for col in 0..5 {
            let commanded = [
                look.scan_centre_mm[0] + (col as f64 - 2.0) * step,
                look.scan_centre_mm[1] + (row as f64 - 2.0) * step,
            ];
            let truth = [
                commanded[0] + rng.sample(normal),
                commanded[1] + rng.sample(normal),
            ];
            let image = draw::tile(look, truth, &mut rng)?;
            true_centers_mm.push(truth);
            tiles.push(Tile {
                image,
                row,
                col,
                center_mm: commanded,
            });
        }
    }
    Ok(SynthScan {
        tiles,
        um_per_px: look.um_per_px,
        holder_center_mm: look.holder_center_mm,
        true_centers_mm,
    })
}
