//! Colours of the simulated dish under each illumination (BGR, 8-bit), chosen to look like
//! seed 001 Fig. 1a-i and Fig. 7: bright agarose, yellow-brown yolk, dark eyes in bright field.

use crate::sim::Illumination;
use opencv::core::Scalar;

/// The colours the renderer paints with, before vignetting and noise.
#[derive(Clone, Copy, Debug)]
pub(super) struct Palette {
    pub agarose: Scalar,
    pub groove_floor: Scalar,
    pub groove_shadow: Scalar,
    pub groove_wall: Scalar,
    pub groove_glint: Scalar,
    pub chorion_fill: Scalar,
    pub yolk: Scalar,
    pub yolk_rim: Scalar,
    pub cell_mass: Scalar,
    pub body: Scalar,
    pub body_edge: Scalar,
    pub notochord: Scalar,
    pub eye: Scalar,
    pub lens: Scalar,
    pub pigment: Scalar,
    pub dust: Scalar,
    pub fibre: Scalar,
    pub bubble_rim: Scalar,
    pub bubble_core: Scalar,
    /// What thick tissue tends to: almost no light through it in bright field, the light it
    /// scatters on a dark background (chorion edge, blastoderm, body, dead mass).
    pub shadow: Scalar,
    /// Sign of the texture and needle contrast: −1 darkens (bright field), +1 brightens.
    pub contrast_sign: f64,
}

fn bgr(b: f64, g: f64, r: f64) -> Scalar {
    Scalar::new(b, g, r, 0.0)
}

impl Palette {
    /// The palette for `illumination`.
    pub fn for_illumination(illumination: Illumination) -> Self {
        match illumination {
            Illumination::BrightField => Self {
                agarose: bgr(206.0, 214.0, 220.0),
                groove_floor: bgr(214.0, 221.0, 226.0),
                groove_shadow: bgr(184.0, 192.0, 199.0),
                groove_wall: bgr(150.0, 158.0, 166.0),
                groove_glint: bgr(232.0, 237.0, 240.0),
                chorion_fill: bgr(196.0, 205.0, 212.0),
                yolk: bgr(72.0, 122.0, 158.0),
                yolk_rim: bgr(48.0, 86.0, 116.0),
                cell_mass: bgr(162.0, 176.0, 186.0),
                body: bgr(168.0, 176.0, 182.0),
                body_edge: bgr(112.0, 120.0, 128.0),
                notochord: bgr(190.0, 196.0, 200.0),
                eye: bgr(30.0, 32.0, 38.0),
                lens: bgr(62.0, 66.0, 72.0),
                pigment: bgr(38.0, 40.0, 46.0),
                dust: bgr(58.0, 60.0, 66.0),
                fibre: bgr(84.0, 90.0, 98.0),
                bubble_rim: bgr(66.0, 72.0, 80.0),
                bubble_core: bgr(244.0, 247.0, 250.0),
                shadow: bgr(14.0, 16.0, 20.0),
                contrast_sign: -1.0,
            },
            Illumination::DarkBackground => Self {
                agarose: bgr(24.0, 24.0, 28.0),
                groove_floor: bgr(20.0, 20.0, 24.0),
                groove_shadow: bgr(40.0, 42.0, 46.0),
                groove_wall: bgr(78.0, 82.0, 88.0),
                groove_glint: bgr(120.0, 124.0, 130.0),
                chorion_fill: bgr(36.0, 38.0, 42.0),
                yolk: bgr(118.0, 182.0, 214.0),
                yolk_rim: bgr(86.0, 140.0, 172.0),
                cell_mass: bgr(92.0, 100.0, 106.0),
                body: bgr(92.0, 98.0, 104.0),
                body_edge: bgr(150.0, 156.0, 162.0),
                notochord: bgr(128.0, 134.0, 140.0),
                eye: bgr(52.0, 64.0, 78.0),
                lens: bgr(110.0, 130.0, 150.0),
                pigment: bgr(34.0, 36.0, 40.0),
                dust: bgr(150.0, 152.0, 156.0),
                fibre: bgr(126.0, 128.0, 134.0),
                bubble_rim: bgr(176.0, 180.0, 186.0),
                bubble_core: bgr(30.0, 30.0, 34.0),
                shadow: bgr(150.0, 156.0, 162.0),
                contrast_sign: 1.0,
            },
        }
    }
}

/// `a` mixed with `b`: `t = 0` gives `a`, `t = 1` gives `b`.
pub(super) fn mix(a: Scalar, b: Scalar, t: f64) -> Scalar {
    Scalar::new(
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
        0.0,
    )
}
