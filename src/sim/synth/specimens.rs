//! Synthetic specimens and debris: a 2-dpf larva, a chorionated embryo, dust and a fibre.

use std::f64::consts::TAU;

use opencv::core::{CV_8U, Point, Scalar, Size, Vector};
use opencv::imgproc;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::canvas::{
    BODY, CELLS, CHORION, Canvas, DIRT, EDGE, EYE, PIGMENT, WALL, YOLK, blank, ellipse_mask,
    lines_mask, pt,
};
use super::{H, W};

/// Per-frame look of the specimen.
pub struct Look {
    /// True scale of this frame, µm per px.
    pub um_per_px: f64,
    /// Faint body: only the yolk, eye, pigment and outline stand out (seed 001 Fig. 2b).
    pub transparent: bool,
    /// Yolk opacity / brightness factor.
    pub yolk_strength: f64,
}

/// Larva along unit axis `u` (head towards +u) around `c`; returns yolk centre and radius.
pub fn larva(
    canvas: &mut Canvas,
    rng: &mut ChaCha8Rng,
    c: [f64; 2],
    u: [f64; 2],
    look: &Look,
) -> ([f64; 2], f64) {
    let um = |v: f64| v / look.um_per_px;
    let n = [-u[1], u[0]];
    let at = |s: f64, t: f64| [c[0] + u[0] * s + n[0] * t, c[1] + u[1] * s + n[1] * t];
    let len = um(rng.random_range(2800.0..3300.0));
    let half_w = um(rng.random_range(140.0..190.0));
    let angle = u[1].atan2(u[0]).to_degrees();
    let samples = 40;
    let mut outline: Vector<Point> = Vector::new();
    for side in [1.0, -1.0] {
        for i in 0..=samples {
            let i = if side > 0.0 { i } else { samples - i };
            let f = f64::from(i) / f64::from(samples);
            let taper = if f < 0.12 {
                (f / 0.12).sqrt()
            } else {
                1.0 - 0.85 * (f - 0.12) / 0.88
            };
            outline.push(pt(at(len * (0.5 - f), side * half_w * taper.max(0.08))));
        }
    }
    let contour: Vector<Vector<Point>> = Vector::from_iter([outline]);
    let mut body = blank(CV_8U, 0.0);
    let white = Scalar::all(255.0);
    imgproc::fill_poly(
        &mut body,
        &contour,
        white,
        imgproc::LINE_AA,
        0,
        Point::default(),
    )
    .unwrap();
    canvas.paint(&body, 1.0, if look.transparent { BODY } else { EDGE });
    canvas.mark_specimen(&body);
    let mut edge = blank(CV_8U, 0.0);
    imgproc::polylines(&mut edge, &contour, true, white, 2, imgproc::LINE_AA, 0).unwrap();
    canvas.paint(&edge, 0.7, EDGE);
    let yolk_paint = YOLK.scaled(look.yolk_strength);
    let yolk_s = len * rng.random_range(0.12..0.2);
    let yolk = at(yolk_s, rng.random_range(-0.2..0.2) * half_w);
    let axes = [
        um(rng.random_range(230.0..290.0)),
        um(rng.random_range(190.0..230.0)),
    ];
    let extension = at(yolk_s - axes[0] - um(200.0), 0.0);
    canvas.paint(
        &ellipse_mask(extension, [um(320.0), um(60.0)], angle),
        1.5,
        yolk_paint,
    );
    canvas.paint(&ellipse_mask(yolk, axes, angle), 1.5, yolk_paint);
    let eye = at(
        0.5 * len - um(rng.random_range(190.0..240.0)),
        rng.random_range(-0.3..0.3) * half_w,
    );
    canvas.paint(&ellipse_mask(eye, [um(115.0), um(100.0)], angle), 1.0, EYE);
    let mut dots = blank(CV_8U, 0.0);
    for _ in 0..rng.random_range(12..28) {
        let p = at(
            rng.random_range(-0.45..0.4) * len,
            rng.random_range(-0.8..0.8) * half_w,
        );
        let r = rng.random_range(2..5);
        imgproc::circle(&mut dots, pt(p), r, white, -1, imgproc::LINE_AA, 0).unwrap();
    }
    canvas.paint(&dots, 0.8, PIGMENT);
    let offset = half_w + um(rng.random_range(0.0..250.0));
    let walls: Vec<_> = [1.0, -1.0]
        .iter()
        .map(|side| (at(-3000.0, side * offset), at(3000.0, side * offset)))
        .collect();
    canvas.paint(&lines_mask(&walls, 3), 1.0, WALL);
    (yolk, 0.5 * (axes[0] + axes[1]))
}

/// Embryo at `c`: chorion, cells, off-centre yolk, well walls; returns yolk centre and radius.
pub fn embryo(
    canvas: &mut Canvas,
    rng: &mut ChaCha8Rng,
    c: [f64; 2],
    look: &Look,
) -> ([f64; 2], f64) {
    let um = |v: f64| v / look.um_per_px;
    let chorion = um(rng.random_range(560.0..650.0));
    let inside = ellipse_mask(c, [chorion, chorion], 0.0);
    canvas.paint(&inside, 1.0, CHORION);
    canvas.mark_specimen(&inside);
    let mut ring = blank(CV_8U, 0.0);
    let white = Scalar::all(255.0);
    imgproc::circle(
        &mut ring,
        pt(c),
        chorion.round() as i32,
        white,
        3,
        imgproc::LINE_AA,
        0,
    )
    .unwrap();
    canvas.paint(&ring, 0.8, EDGE);
    let r = um(rng.random_range(290.0..340.0));
    let dir = rng.random_range(0.0..TAU);
    let off = rng.random_range(0.0..0.3) * (chorion - r);
    let yolk = [c[0] + off * dir.cos(), c[1] + off * dir.sin()];
    let cap = [yolk[0] + 0.8 * r * dir.cos(), yolk[1] + 0.8 * r * dir.sin()];
    let cap_angle = dir.to_degrees() + 90.0;
    canvas.paint(
        &ellipse_mask(cap, [0.7 * r, 0.45 * r], cap_angle),
        2.0,
        CELLS,
    );
    canvas.paint(
        &ellipse_mask(yolk, [r, r], 0.0),
        1.5,
        YOLK.scaled(look.yolk_strength),
    );
    let side = chorion + um(rng.random_range(20.0..200.0));
    let (top, bottom) = (-10.0, f64::from(H) + 10.0);
    let walls = [
        ([c[0] - side, top], [c[0] - side, bottom]),
        ([c[0] + side, top], [c[0] + side, bottom]),
    ];
    canvas.paint(&lines_mask(&walls, 3), 1.0, WALL);
    (yolk, r)
}

/// Dust specks, a few larger particles and one curly fibre, anywhere in the frame.
pub fn dirt(canvas: &mut Canvas, rng: &mut ChaCha8Rng) {
    let mut m = blank(CV_8U, 0.0);
    let white = Scalar::all(255.0);
    let anywhere = |rng: &mut ChaCha8Rng| {
        [
            rng.random_range(0.0..f64::from(W)),
            rng.random_range(0.0..f64::from(H)),
        ]
    };
    for _ in 0..rng.random_range(8..16) {
        let c = pt(anywhere(rng));
        imgproc::circle(
            &mut m,
            c,
            rng.random_range(1..4),
            white,
            -1,
            imgproc::LINE_AA,
            0,
        )
        .unwrap();
    }
    for _ in 0..rng.random_range(1..4) {
        let c = pt(anywhere(rng));
        let axes = Size::new(rng.random_range(5..14), rng.random_range(4..10));
        let angle = rng.random_range(0.0..180.0);
        imgproc::ellipse(
            &mut m,
            c,
            axes,
            angle,
            0.0,
            360.0,
            white,
            -1,
            imgproc::LINE_AA,
            0,
        )
        .unwrap();
    }
    let mut fibre: Vector<Point> = Vector::new();
    let mut p = anywhere(rng);
    let mut heading = rng.random_range(0.0..TAU);
    for _ in 0..rng.random_range(25..50) {
        fibre.push(pt(p));
        heading += rng.random_range(-0.25..0.25);
        p = [p[0] + 8.0 * heading.cos(), p[1] + 8.0 * heading.sin()];
    }
    let thickness = rng.random_range(2..4);
    imgproc::polylines(&mut m, &fibre, false, white, thickness, imgproc::LINE_AA, 0).unwrap();
    canvas.paint(&m, 0.8, DIRT);
}
