//! Drawing in image pixels with sub-pixel precision on a whole frame or a region of it, plus
//! translucent overlays and cached grain textures (the building blocks of seed 001 Fig. 1 images).

use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vec3b, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Fractional bits of the coordinates passed to OpenCV's drawing functions.
const SHIFT: i32 = 4;
const ONE: f64 = (1 << SHIFT) as f64;

/// A point in image px as an OpenCV fixed-point point, relative to `origin`.
fn fixed(p: [f64; 2], origin: [f64; 2]) -> Point {
    Point::new(
        ((p[0] - origin[0]) * ONE).round() as i32,
        ((p[1] - origin[1]) * ONE).round() as i32,
    )
}

/// A Mat to draw on, whose pixel (0, 0) is image pixel `origin`.
pub(super) struct Layer<'a> {
    pub mat: &'a mut Mat,
    pub origin: [f64; 2],
}

impl Layer<'_> {
    /// Filled (`thickness` < 0) or outlined circle in image px.
    pub fn circle(
        &mut self,
        c: [f64; 2],
        r: f64,
        color: Scalar,
        thickness: i32,
    ) -> opencv::Result<()> {
        let r = (r * ONE).round().max(1.0) as i32;
        let c = fixed(c, self.origin);
        imgproc::circle(self.mat, c, r, color, thickness, imgproc::LINE_AA, SHIFT)
    }

    /// Filled or outlined ellipse with semi-axes `axes` rotated by `angle_deg`.
    pub fn ellipse(
        &mut self,
        c: [f64; 2],
        axes: [f64; 2],
        angle_deg: f64,
        color: Scalar,
        thickness: i32,
    ) -> opencv::Result<()> {
        let axes = Size::new(
            (axes[0] * ONE).round().max(1.0) as i32,
            (axes[1] * ONE).round().max(1.0) as i32,
        );
        let c = fixed(c, self.origin);
        let aa = imgproc::LINE_AA;
        imgproc::ellipse(
            self.mat, c, axes, angle_deg, 0.0, 360.0, color, thickness, aa, SHIFT,
        )
    }

    /// Filled polygon.
    pub fn fill(&mut self, pts: &[[f64; 2]], color: Scalar) -> opencv::Result<()> {
        let poly = self.polygon(pts);
        let zero = Point::new(0, 0);
        imgproc::fill_poly(self.mat, &poly, color, imgproc::LINE_AA, SHIFT, zero)
    }

    /// Open or closed polyline.
    pub fn polyline(
        &mut self,
        pts: &[[f64; 2]],
        closed: bool,
        color: Scalar,
        thickness: i32,
    ) -> opencv::Result<()> {
        let poly = self.polygon(pts);
        let aa = imgproc::LINE_AA;
        imgproc::polylines(self.mat, &poly, closed, color, thickness.max(1), aa, SHIFT)
    }

    /// Straight line.
    pub fn line(
        &mut self,
        a: [f64; 2],
        b: [f64; 2],
        color: Scalar,
        thickness: i32,
    ) -> opencv::Result<()> {
        let (a, b) = (fixed(a, self.origin), fixed(b, self.origin));
        imgproc::line(
            self.mat,
            a,
            b,
            color,
            thickness.max(1),
            imgproc::LINE_AA,
            SHIFT,
        )
    }

    fn polygon(&self, pts: &[[f64; 2]]) -> Vector<Vector<Point>> {
        let ring: Vector<Point> = pts.iter().map(|&p| fixed(p, self.origin)).collect();
        Vector::from_iter([ring])
    }
}

/// The part of a `[u_min, v_min, u_max, v_max]` box (grown by `margin` px) inside a
/// `width` × `height` image, or `None` when they do not meet.
pub(super) fn clip(bbox: [f64; 4], margin: f64, width: i32, height: i32) -> Option<Rect> {
    let x0 = ((bbox[0] - margin).floor() as i32).max(0);
    let y0 = ((bbox[1] - margin).floor() as i32).max(0);
    let x1 = ((bbox[2] + margin).ceil() as i32).min(width);
    let y1 = ((bbox[3] + margin).ceil() as i32).min(height);
    (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}

/// The part of the frame within `margin` px of `points`, or `None` when they are all outside.
pub(super) fn around(points: &[[f64; 2]], margin: f64, width: i32, height: i32) -> Option<Rect> {
    let bbox = points
        .iter()
        .fold([f64::MAX, f64::MAX, f64::MIN, f64::MIN], |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        });
    clip(bbox, margin, width, height)
}

/// The part of the frame within `margin` px of the disc at `c` with radius `r`.
pub(super) fn around_disc(
    c: [f64; 2],
    r: f64,
    margin: f64,
    width: i32,
    height: i32,
) -> Option<Rect> {
    clip(
        [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
        margin,
        width,
        height,
    )
}

/// Draw with `paint` on a copy of the image region `rect` and blend it back with opacity `alpha`,
/// for translucent tissue and glass.
pub(super) fn translucent(
    img: &mut Mat,
    rect: Rect,
    alpha: f64,
    paint: impl FnOnce(&mut Layer) -> opencv::Result<()>,
) -> opencv::Result<()> {
    let mut roi = img.roi_mut(rect)?;
    let base = roi.try_clone()?;
    let mut over = base.clone();
    let origin = [f64::from(rect.x), f64::from(rect.y)];
    paint(&mut Layer {
        mat: &mut over,
        origin,
    })?;
    core::add_weighted(&base, 1.0 - alpha, &over, alpha, 0.0, &mut roi, -1)
}

/// Add `amplitude` gray levels of the unit-variance `grain` tile (CV_32FC1) to the pixels of
/// `img` inside `mask_paint`'s shape, within `rect`. `seed` picks the tile offset, so a
/// specimen's texture is the same in every frame.
pub(super) fn add_grain(
    img: &mut Mat,
    rect: Rect,
    grain: &Mat,
    seed: u64,
    amplitude: f64,
    mask_paint: impl FnOnce(&mut Layer) -> opencv::Result<()>,
) -> opencv::Result<()> {
    let (tw, th) = (grain.cols() - rect.width, grain.rows() - rect.height);
    if tw <= 0 || th <= 0 {
        return Ok(());
    }
    let ox = (seed % tw as u64) as i32;
    let oy = ((seed >> 32) % th as u64) as i32;
    let tile = grain.roi(Rect::new(ox, oy, rect.width, rect.height))?;
    let mut scaled = Mat::default();
    tile.convert_to(&mut scaled, core::CV_16S, amplitude, 0.0)?;
    let mut noise3 = Mat::default();
    core::merge(
        &Vector::<Mat>::from_iter([scaled.clone(), scaled.clone(), scaled]),
        &mut noise3,
    )?;
    let mut mask = Mat::zeros(rect.height, rect.width, core::CV_8UC1)?.to_mat()?;
    let origin = [f64::from(rect.x), f64::from(rect.y)];
    mask_paint(&mut Layer {
        mat: &mut mask,
        origin,
    })?;
    let mut roi = img.roi_mut(rect)?;
    let base = roi.try_clone()?;
    core::add(&base, &noise3, &mut roi, &mask, core::CV_8U)
}

/// A filled disc shaded like a lit sphere: `rim` at the edge blending to `core` towards a centre
/// shifted up and left (the yolk of seed 001 Fig. 1a-i, 1c).
pub(super) fn shaded_disc(
    layer: &mut Layer,
    c: [f64; 2],
    r: f64,
    rim: Scalar,
    core: Scalar,
) -> opencv::Result<()> {
    let rings = 9;
    for i in 0..rings {
        let t = f64::from(i) / f64::from(rings - 1);
        let shift = 0.18 * r * t;
        let color = super::palette::mix(rim, core, t * t * (3.0 - 2.0 * t));
        layer.circle([c[0] - shift, c[1] - shift], r * (1.0 - 0.6 * t), color, -1)?;
    }
    Ok(())
}

/// Blend each pixel of `rect` toward `color` by `alpha(x, y)` in [0, 1], (x, y) the pixel centre
/// in image px: tissue that absorbs in transmitted light (alpha = 1 − its transmittance,
/// Beer–Lambert) or scatters on a dark background.
pub(super) fn tint(
    img: &mut Mat,
    rect: Rect,
    color: Scalar,
    alpha: impl Fn(f64, f64) -> f64,
) -> opencv::Result<()> {
    let target = [color[0], color[1], color[2]].map(|c| c.clamp(0.0, 255.0));
    let mut roi = img.roi_mut(rect)?;
    for row in 0..rect.height {
        let y = f64::from(rect.y + row);
        for (col, px) in roi.at_row_mut::<Vec3b>(row)?.iter_mut().enumerate() {
            let a = alpha(f64::from(rect.x) + col as f64, y).clamp(0.0, 1.0);
            if a > 0.0 {
                for ch in 0..3 {
                    let v = f64::from(px[ch]);
                    px[ch] = (v + (target[ch] - v) * a + 0.5) as u8;
                }
            }
        }
    }
    Ok(())
}

/// Samples of a unit-variance grain tile (CV_32FC1) at image px, shifted by a seed so each
/// specimen keeps its own texture in every frame.
pub(super) struct Grain<'a> {
    tile: &'a Mat,
    offset: [i32; 2],
}

impl<'a> Grain<'a> {
    /// The tile `tile` shifted by `seed`.
    pub fn new(tile: &'a Mat, seed: u64) -> Self {
        let (w, h) = (tile.cols().max(1) as u64, tile.rows().max(1) as u64);
        Self {
            tile,
            offset: [(seed % w) as i32, ((seed >> 32) % h) as i32],
        }
    }

    /// The grain at image px (x, y); the tile repeats.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let (w, h) = (self.tile.cols().max(1), self.tile.rows().max(1));
        let col = (x.round() as i32 + self.offset[0]).rem_euclid(w);
        let row = (y.round() as i32 + self.offset[1]).rem_euclid(h);
        self.tile
            .at_2d::<f32>(row, col)
            .map_or(0.0, |&v| f64::from(v))
    }
}
