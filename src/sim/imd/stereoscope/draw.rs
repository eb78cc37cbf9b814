//! The sharp frame of the simulated stereoscope (seed 000 II-C, III-C): the stage, the holder
//! disk with its shadow, the hybrid markers, the cavity of red medium and the gel, pasted from
//! the holder-fixed textures and drawn with area-true disks in fixed point.

use super::StereoscopeModel;
use super::texture::{Cache, TILE};
use opencv::core::{self, Mat, Point, Rect, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Fixed-point bits of the drawing primitives (1/16 px).
pub(super) const SHIFT: i32 = 4;

const SHADOW_BGR: [f64; 3] = [30.0, 31.0, 32.0];
const WALL_BGR: [f64; 3] = [38.0, 26.0, 120.0];
const MEDIUM_BGR: [f64; 3] = [62.0, 44.0, 196.0];
const GEL_RIM_BGR: [f64; 3] = [178.0, 150.0, 228.0];

pub(super) fn bgr_scalar(bgr: [f64; 3]) -> Scalar {
    Scalar::new(bgr[0], bgr[1], bgr[2], 0.0)
}

/// A point in the drawing primitives' fixed point.
pub(super) fn fixed(p: [f64; 2]) -> Point {
    Point::new((p[0] * 16.0).round() as i32, (p[1] * 16.0).round() as i32)
}

/// Where holder-frame points land in the frame.
struct Placement<'a> {
    model: &'a StereoscopeModel,
    centre_mm: [f64; 2],
    px_per_mm: f64,
}

impl Placement<'_> {
    fn px(&self, h_mm: [f64; 2]) -> [f64; 2] {
        let c = self.centre_mm;
        self.model
            .px_from_table_mm([c[0] + h_mm[0], c[1] + h_mm[1]])
    }

    /// The part of the frame within `radius_mm` of the holder point `h_mm`, if any.
    fn bounds(&self, h_mm: [f64; 2], radius_mm: f64) -> Option<Rect> {
        let [u, v] = self.px(h_mm);
        let r = radius_mm * self.px_per_mm + 2.0;
        let x0 = ((u - r).floor().max(0.0)) as i32;
        let y0 = ((v - r).floor().max(0.0)) as i32;
        let x1 = ((u + r).ceil().min(f64::from(self.model.width))) as i32;
        let y1 = ((v + r).ceil().min(f64::from(self.model.height))) as i32;
        (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
    }
}

/// The sharp frame: stage, holder disk, markers, cavity with medium, gel.
pub(super) fn compose(cache: &Cache, centre_mm: [f64; 3]) -> opencv::Result<Mat> {
    let (model, holder) = (&cache.model, &cache.holder);
    let place = Placement {
        model,
        centre_mm: [centre_mm[0], centre_mm[1]],
        px_per_mm: 1e3 / model.um_per_px,
    };
    let [u0, v0] = place.px([0.0, 0.0]);
    let (ox, oy) = (
        (-u0.round() as i64).rem_euclid(i64::from(TILE)) as i32,
        (-v0.round() as i64).rem_euclid(i64::from(TILE)) as i32,
    );
    let frame = Rect::new(0, 0, model.width as i32, model.height as i32);
    let window = |r: Rect| Rect::new(r.x + ox, r.y + oy, r.width, r.height);
    let mut img = cache.stage.roi(window(frame))?.try_clone()?;
    let r_holder = holder.diameter_mm / 2.0;
    let mm = |v: f64| v * place.px_per_mm;
    if let Some(b) = place.bounds([0.0, 0.0], r_holder + 0.3) {
        let c = rel(place.px([0.0, 0.0]), b);
        let shadow = bgr_scalar(SHADOW_BGR);
        fill_disk(
            &mut img.roi_mut(b)?,
            c,
            mm(r_holder + 0.25),
            shadow,
            imgproc::LINE_AA,
        )?;
    }
    paste_disk(&mut img, &cache.resin, &place, [0.0, 0.0], r_holder, window)?;
    paste_markers(&mut img, cache, &place, window)?;
    let r_cav = holder.cavity_diameter_mm / 2.0;
    if let Some(b) = place.bounds([0.0, 0.0], r_cav) {
        let c = rel(place.px([0.0, 0.0]), b);
        let mut roi = img.roi_mut(b)?;
        for (r, bgr) in [(r_cav, WALL_BGR), (r_cav - 0.12, MEDIUM_BGR)] {
            fill_disk(&mut roi, c, mm(r), bgr_scalar(bgr), imgproc::LINE_AA)?;
        }
    }
    let r_gel = holder.gel_diameter_mm / 2.0;
    paste_disk(
        &mut img,
        &cache.gel,
        &place,
        holder.gel_offset_mm,
        r_gel,
        window,
    )?;
    if let Some(b) = place.bounds(holder.gel_offset_mm, r_gel) {
        let c = rel(place.px(holder.gel_offset_mm), b);
        let ring = Vector::<Vector<Point>>::from_iter([circle_polygon(c, mm(r_gel))]);
        let rim = bgr_scalar(GEL_RIM_BGR);
        let mut roi = img.roi_mut(b)?;
        imgproc::polylines(&mut roi, &ring, true, rim, 2, imgproc::LINE_AA, SHIFT)?;
    }
    Ok(img)
}

/// A frame point relative to the corner of `roi`.
fn rel(p: [f64; 2], roi: Rect) -> [f64; 2] {
    [p[0] - f64::from(roi.x), p[1] - f64::from(roi.y)]
}

/// A circle as a closed polygon in fixed point whose chords stay within 0.02 px of it.
/// OpenCV's own circles use 5° chords: up to 2.5 px inside the holder's rim at 6 µm/px.
fn circle_polygon(centre: [f64; 2], radius_px: f64) -> Vector<Point> {
    let n = (std::f64::consts::PI * (radius_px / 0.04).sqrt())
        .ceil()
        .clamp(16.0, 8192.0) as usize;
    (0..n)
        .map(|i| {
            let (s, c) = (std::f64::consts::TAU * i as f64 / n as f64).sin_cos();
            fixed([centre[0] + radius_px * c, centre[1] + radius_px * s])
        })
        .collect()
}

/// How far OpenCV's polygon fill reaches beyond the outline, px (measured: it fills a disk
/// about 0.41 px wider in radius with `LINE_8`, 0.62 px with `LINE_AA`).
fn fill_growth_px(line_type: i32) -> f64 {
    if line_type == imgproc::LINE_AA {
        0.62
    } else {
        0.41
    }
}

/// Fill the disk of `radius_px` around `centre` (px in `img`), true to its area.
pub(super) fn fill_disk(
    img: &mut impl core::ToInputOutputArray,
    centre: [f64; 2],
    radius_px: f64,
    colour: Scalar,
    line_type: i32,
) -> opencv::Result<()> {
    let r = (radius_px - fill_growth_px(line_type)).max(0.0);
    let poly = Vector::<Vector<Point>>::from_iter([circle_polygon(centre, r)]);
    imgproc::fill_poly(img, &poly, colour, line_type, SHIFT, Point::new(0, 0))
}

/// Copy `tex` into `img` inside the disk of `radius_mm` around the holder point `h_mm`.
fn paste_disk(
    img: &mut Mat,
    tex: &Mat,
    place: &Placement,
    h_mm: [f64; 2],
    radius_mm: f64,
    window: impl Fn(Rect) -> Rect,
) -> opencv::Result<()> {
    let Some(b) = place.bounds(h_mm, radius_mm) else {
        return Ok(());
    };
    let [u, v] = place.px(h_mm);
    let r = radius_mm * place.px_per_mm;
    let corners = [
        (f64::from(b.x), f64::from(b.y)),
        (f64::from(b.x + b.width), f64::from(b.y)),
        (f64::from(b.x), f64::from(b.y + b.height)),
        (f64::from(b.x + b.width), f64::from(b.y + b.height)),
    ];
    let inside = corners.iter().all(|(x, y)| (x - u).hypot(y - v) < r - 1.0);
    let src = tex.roi(window(b))?;
    let mut dst = img.roi_mut(b)?;
    if inside {
        return src.copy_to(&mut dst);
    }
    let mut mask = Mat::new_size_with_default(b.size(), core::CV_8UC1, Scalar::all(0.0))?;
    fill_disk(
        &mut mask,
        rel([u, v], b),
        r,
        Scalar::all(255.0),
        imgproc::LINE_8,
    )?;
    src.copy_to_masked(&mut dst, &mask)
}

/// Copy the perforated marker texture into every marker that reaches the frame.
fn paste_markers(
    img: &mut Mat,
    cache: &Cache,
    place: &Placement,
    window: impl Fn(Rect) -> Rect,
) -> opencv::Result<()> {
    let h = &cache.holder;
    let reach = h.cross_arm_mm / 2.0 + h.circle_radius_mm;
    for m in &h.markers {
        let (s, c) = m.angle_deg.to_radians().sin_cos();
        let centre = [m.radius_mm * c, m.radius_mm * s];
        let Some(b) = place.bounds(centre, reach) else {
            continue;
        };
        let at_rel = |radial: f64, tangential: f64| {
            let p = [
                centre[0] + radial * c - tangential * s,
                centre[1] + radial * s + tangential * c,
            ];
            rel(place.px(p), b)
        };
        let at = |radial: f64, tangential: f64| fixed(at_rel(radial, tangential));
        let (a, w) = (h.cross_arm_mm / 2.0, h.cross_width_mm / 2.0);
        let mut mask = Mat::new_size_with_default(b.size(), core::CV_8UC1, Scalar::all(0.0))?;
        let white = Scalar::all(255.0);
        for (lr, lt) in [(a, w), (w, a)] {
            let poly =
                Vector::<Point>::from_iter([at(-lr, -lt), at(lr, -lt), at(lr, lt), at(-lr, lt)]);
            imgproc::fill_convex_poly(&mut mask, &poly, white, imgproc::LINE_8, SHIFT)?;
        }
        let r_circle = h.circle_radius_mm * place.px_per_mm;
        fill_disk(&mut mask, at_rel(-a, 0.0), r_circle, white, imgproc::LINE_8)?;
        let src = cache.marker.roi(window(b))?;
        let mut dst = img.roi_mut(b)?;
        src.copy_to_masked(&mut dst, &mask)?;
    }
    Ok(())
}
