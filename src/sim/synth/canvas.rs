//! Drawing surface of the synthetic frames: materials painted through soft masks, multiplying
//! transmittance (bright-field) or replacing radiance (dark-field).

use opencv::core::{self, CV_8U, CV_32F, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use super::{H, W};

/// Bright-field transmittance and dark-field radiance of one material (B, G, R).
#[derive(Clone, Copy)]
pub struct Paint {
    pub trans: [f64; 3],
    pub glow: [f64; 3],
}

impl Paint {
    /// The same material `strength` times as opaque / bright.
    pub fn scaled(self, strength: f64) -> Self {
        Self {
            trans: self
                .trans
                .map(|t| (1.0 - strength * (1.0 - t)).clamp(0.02, 1.0)),
            glow: self.glow.map(|g| g * strength),
        }
    }
}

pub const BODY: Paint = Paint {
    trans: [0.93, 0.94, 0.94],
    glow: [34.0, 36.0, 36.0],
};
pub const EDGE: Paint = Paint {
    trans: [0.62, 0.64, 0.66],
    glow: [95.0, 100.0, 100.0],
};
pub const YOLK: Paint = Paint {
    trans: [0.30, 0.50, 0.66],
    glow: [120.0, 175.0, 205.0],
};
pub const EYE: Paint = Paint {
    trans: [0.14, 0.14, 0.16],
    glow: [26.0, 26.0, 28.0],
};
pub const PIGMENT: Paint = Paint {
    trans: [0.25, 0.25, 0.28],
    glow: [70.0, 70.0, 72.0],
};
pub const CHORION: Paint = Paint {
    trans: [0.96, 0.97, 0.97],
    glow: [24.0, 25.0, 25.0],
};
pub const CELLS: Paint = Paint {
    trans: [0.82, 0.86, 0.88],
    glow: [70.0, 80.0, 85.0],
};
pub const DIRT: Paint = Paint {
    trans: [0.35, 0.36, 0.38],
    glow: [170.0, 170.0, 170.0],
};
pub const WALL: Paint = Paint {
    trans: [0.55, 0.56, 0.58],
    glow: [80.0, 82.0, 82.0],
};

pub struct Canvas {
    pub light: Mat,
    pub dark_field: bool,
    pub specimen: Mat,
}

pub fn blank(typ: i32, value: f64) -> Mat {
    Mat::new_rows_cols_with_default(H, W, typ, Scalar::all(value)).unwrap()
}

pub fn pt(p: [f64; 2]) -> Point {
    Point::new(p[0].round() as i32, p[1].round() as i32)
}

pub fn ellipse_mask(c: [f64; 2], axes: [f64; 2], angle_deg: f64) -> Mat {
    let mut m = blank(CV_8U, 0.0);
    let size = Size::new(axes[0].round() as i32, axes[1].round() as i32);
    let white = Scalar::all(255.0);
    imgproc::ellipse(
        &mut m,
        pt(c),
        size,
        angle_deg,
        0.0,
        360.0,
        white,
        -1,
        imgproc::LINE_AA,
        0,
    )
    .unwrap();
    m
}

pub fn lines_mask(segments: &[([f64; 2], [f64; 2])], thickness: i32) -> Mat {
    let mut m = blank(CV_8U, 0.0);
    for (a, b) in segments {
        let white = Scalar::all(255.0);
        imgproc::line(
            &mut m,
            pt(*a),
            pt(*b),
            white,
            thickness,
            imgproc::LINE_AA,
            0,
        )
        .unwrap();
    }
    m
}

impl Canvas {
    pub fn new(dark_field: bool) -> Self {
        let base = if dark_field { 0.0 } else { 1.0 };
        Self {
            light: blank(core::CV_32FC3, base),
            dark_field,
            specimen: blank(CV_8U, 0.0),
        }
    }

    pub fn mark_specimen(&mut self, mask: &Mat) {
        let mut out = Mat::default();
        core::bitwise_or(&self.specimen, mask, &mut out, &core::no_array()).unwrap();
        self.specimen = out;
    }

    pub fn paint(&mut self, mask: &Mat, soft_px: f64, paint: Paint) {
        let mut a = Mat::default();
        mask.convert_to(&mut a, CV_32F, 1.0 / 255.0, 0.0).unwrap();
        if soft_px > 0.0 {
            let mut s = Mat::default();
            let k = Size::new(0, 0);
            imgproc::gaussian_blur(&a, &mut s, k, soft_px, soft_px, core::BORDER_REPLICATE)
                .unwrap();
            a = s;
        }
        let per_channel = |f: &dyn Fn(usize) -> (f64, f64)| {
            let mut planes: Vector<Mat> = Vector::new();
            for c in 0..3 {
                let (scale, shift) = f(c);
                let mut p = Mat::default();
                a.convert_to(&mut p, CV_32F, scale, shift).unwrap();
                planes.push(p);
            }
            let mut out = Mat::default();
            core::merge(&planes, &mut out).unwrap();
            out
        };
        let mut out = Mat::default();
        if self.dark_field {
            let keep = per_channel(&|_| (-1.0, 1.0));
            let add = per_channel(&|c| (paint.glow[c], 0.0));
            let mut kept = Mat::default();
            core::multiply(&self.light, &keep, &mut kept, 1.0, -1).unwrap();
            core::add(&kept, &add, &mut out, &core::no_array(), -1).unwrap();
        } else {
            let factor = per_channel(&|c| (paint.trans[c] - 1.0, 1.0));
            core::multiply(&self.light, &factor, &mut out, 1.0, -1).unwrap();
        }
        self.light = out;
    }
}
