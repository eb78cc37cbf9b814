//! The simulated stereoscope camera looking down the optical axis at the sample holder (seed 000
//! II-A, II-C, III-B, III-C): a 3.2 cm disk of white BioMed resin with a faint print texture, the
//! 7 mm cavity of red medium (phenol red) holding a ~5 mm agarose gel, the 24 thinned and
//! perforated hybrid markers, the dark stage around it; Gaussian defocus blur that grows strictly
//! with the distance of the holder's top face from the focal plane, and sensor noise.
//!
//! Image axes: image x = table +x, image y = table −y (looking down), the image centre on the
//! optical axis (table x = y = 0). Textures are fixed to the holder, so they move with the stage.
//! No vignetting: the frame is evenly lit.

use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use std::cell::RefCell;

/// The stereoscope camera (seed 000 II-A: a stereoscope-mounted camera, magnification fixed by
/// hand) and its defocus (III-B: "defocus attenuates high spatial frequencies").
#[derive(Clone, Debug, PartialEq)]
pub struct StereoscopeModel {
    /// Frame width in px.
    pub width: u32,
    /// Frame height in px.
    pub height: u32,
    /// Object-side pixel size in µm.
    pub um_per_px: f64,
    /// Blur sigma in px with the holder's top face in the focal plane.
    pub focus_sigma_px: f64,
    /// Growth of the defocus blur in px per µm of defocus.
    pub blur_px_per_um: f64,
    /// Largest blur sigma rendered, px.
    pub max_sigma_px: f64,
    /// Sensor noise standard deviation in 8-bit gray levels.
    pub noise_sigma: f64,
}

impl Default for StereoscopeModel {
    /// 1280 × 1024 px at 6 µm/px (a 7.7 × 6.1 mm field of view), 0.7 px blur in focus growing by
    /// 0.02 px/µm of defocus up to 40 px, 2 gray levels of noise.
    fn default() -> Self {
        Self {
            width: 1280,
            height: 1024,
            um_per_px: 6.0,
            focus_sigma_px: 0.7,
            blur_px_per_um: 0.02,
            max_sigma_px: 40.0,
            noise_sigma: 2.0,
        }
    }
}

impl StereoscopeModel {
    /// The defocus blur sigma in px at `defocus_um`: `hypot(s0, c·|dz|)`, capped at
    /// `max_sigma_px`. Strictly increasing in |dz| below the cap, with no flat depth of field,
    /// so the focus score of seed 000 eq. 4 has a unique peak.
    pub fn blur_sigma_px(&self, defocus_um: f64) -> f64 {
        self.focus_sigma_px
            .hypot(self.blur_px_per_um * defocus_um.abs())
            .min(self.max_sigma_px)
    }

    /// The field of view in mm, width and height.
    pub fn field_of_view_mm(&self) -> [f64; 2] {
        let s = self.um_per_px * 1e-3;
        [f64::from(self.width) * s, f64::from(self.height) * s]
    }

    /// Image coordinates (px, pixel centres at integers) of the table point `xy_mm`.
    pub fn px_from_table_mm(&self, xy_mm: [f64; 2]) -> [f64; 2] {
        let k = 1e3 / self.um_per_px;
        [
            (f64::from(self.width) - 1.0) / 2.0 + xy_mm[0] * k,
            (f64::from(self.height) - 1.0) / 2.0 - xy_mm[1] * k,
        ]
    }

    fn check(&self) -> Result<(), VisionError> {
        let ok = self.width > 0
            && self.height > 0
            && self.width <= 8192
            && self.height <= 8192
            && self.um_per_px > 0.0
            && self.focus_sigma_px > 0.0
            && self.blur_px_per_um >= 0.0
            && self.max_sigma_px >= self.focus_sigma_px
            && self.noise_sigma >= 0.0;
        if ok {
            return Ok(());
        }
        Err(VisionError::InvalidParams {
            op: OP,
            reason: format!("stereoscope model out of range: {self:?}"),
        })
    }
}

/// One hybrid marker of seed 000 III-C: a cross with a circle at the end of its radial arm that
/// points towards the holder centre.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerPlacement {
    /// Distance of the cross centre from the holder centre, mm.
    pub radius_mm: f64,
    /// Direction of the cross centre from the holder centre, degrees from holder +x towards +y.
    pub angle_deg: f64,
}

/// The sample holder of seed 000 II-C and III-C, in its own frame (mm, origin at the centre of
/// its top face, axes parallel to the table's).
#[derive(Clone, Debug, PartialEq)]
pub struct SampleHolder {
    /// Disk diameter, mm.
    pub diameter_mm: f64,
    /// Diameter of the central cavity filled with red medium, mm.
    pub cavity_diameter_mm: f64,
    /// Diameter of the agarose gel disk in the cavity, mm.
    pub gel_diameter_mm: f64,
    /// Where the gel's centre lies, mm from the holder centre.
    pub gel_offset_mm: [f64; 2],
    /// Length of each bar of a marker's cross, mm.
    pub cross_arm_mm: f64,
    /// Width of each bar of a marker's cross, mm.
    pub cross_width_mm: f64,
    /// Radius of a marker's circle, centred at the inner end of the radial bar, mm.
    pub circle_radius_mm: f64,
    /// The markers.
    pub markers: Vec<MarkerPlacement>,
}

impl Default for SampleHolder {
    /// Seed 000 III-C: 32 mm disk, 7 mm cavity, 5 mm gel (II-C) slightly off centre, and 24
    /// markers (4 mm × 1 mm cross bars, 1 mm-radius circle): 8 on an inner ring at 8 mm and 16 on
    /// an outer ring at 13 mm, staggered so that no two touch.
    fn default() -> Self {
        let inner = (0..8).map(|i| MarkerPlacement {
            radius_mm: 8.0,
            angle_deg: 22.5 + 45.0 * f64::from(i),
        });
        let outer = (0..16).map(|i| MarkerPlacement {
            radius_mm: 13.0,
            angle_deg: 11.25 + 22.5 * f64::from(i),
        });
        Self {
            diameter_mm: 32.0,
            cavity_diameter_mm: 7.0,
            gel_diameter_mm: 5.0,
            gel_offset_mm: [0.25, -0.15],
            cross_arm_mm: 4.0,
            cross_width_mm: 1.0,
            circle_radius_mm: 1.0,
            markers: inner.chain(outer).collect(),
        }
    }
}

/// Where the holder's rim lies relative to the optical axis, the ground truth of the holder edge
/// detector (seed 000 III-C: "once any edge of the sample holder enters the stereoscope's FoV").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HolderEdgeTruth {
    /// Signed distance from the image centre to the rim along the line through the holder
    /// centre, µm: positive when the image centre lies on the holder.
    pub rim_distance_um: f64,
    /// Unit vector in the table's x/y from the image centre towards the holder centre (zero
    /// when they coincide).
    pub towards_centre: [f64; 2],
    /// True when the rim crosses the frame.
    pub rim_in_view: bool,
}

/// The true rim position for the holder centred at `holder_centre_table_mm` (seed 000 III-C).
pub fn holder_edge_truth(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_table_mm: [f64; 3],
) -> HolderEdgeTruth {
    let [cx, cy, _] = holder_centre_table_mm;
    let d = cx.hypot(cy);
    let r = holder.diameter_mm / 2.0;
    let towards_centre = if d > 0.0 {
        [cx / d, cy / d]
    } else {
        [0.0, 0.0]
    };
    let [fw, fh] = model.field_of_view_mm();
    let (hw, hh) = (fw / 2.0, fh / 2.0);
    let near = (cx.abs() - hw).max(0.0).hypot((cy.abs() - hh).max(0.0));
    let far = (cx.abs() + hw).hypot(cy.abs() + hh);
    HolderEdgeTruth {
        rim_distance_um: (r - d) * 1e3,
        towards_centre,
        rim_in_view: near <= r && r <= far,
    }
}

/// Render the stereoscope frame (8-bit BGR) with the holder's top-face centre at
/// `holder_centre_table_mm`: defocus in µm is `(z − focal_plane_z_mm)·1000` (seed 000 III-B),
/// blurred by [`StereoscopeModel::blur_sigma_px`]; the noise pattern is fixed by `noise_seed`, so
/// the same arguments give the same frame. About 10–14 ms for 1280 × 1024 px on two cores;
/// the textures (about 50 MB at that size) are built once per thread, model and holder.
pub fn render_stereoscope(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    holder_centre_table_mm: [f64; 3],
    focal_plane_z_mm: f64,
    noise_seed: u64,
) -> Result<Mat, VisionError> {
    model.check()?;
    if holder_centre_table_mm.iter().any(|v| !v.is_finite()) || !focal_plane_z_mm.is_finite() {
        return Err(VisionError::InvalidParams {
            op: OP,
            reason: format!(
                "holder centre {holder_centre_table_mm:?} mm or focal plane {focal_plane_z_mm} mm is not finite"
            ),
        });
    }
    let defocus_um = (holder_centre_table_mm[2] - focal_plane_z_mm) * 1e3;
    with_cache(model, holder, |cache| {
        let sharp = compose(cache, holder_centre_table_mm)?;
        let soft = defocused(&sharp, model.blur_sigma_px(defocus_um))?;
        cache.with_noise(&soft, noise_seed)
    })
    .op(OP)
}

const OP: &str = "stereoscope render";

/// Side of the periodic texture tiles, px.
const TILE: i32 = 512;
/// Fixed-point bits of the drawing primitives (1/16 px).
const SHIFT: i32 = 4;
/// How far the noise window can shift: 257² distinct noise patterns.
const NOISE_MARGIN: i32 = 256;

const STAGE_BGR: [f64; 3] = [52.0, 54.0, 56.0];
const SHADOW_BGR: [f64; 3] = [30.0, 31.0, 32.0];
const RESIN_BGR: [f64; 3] = [214.0, 222.0, 226.0];
const MARKER_BGR: [f64; 3] = [128.0, 132.0, 136.0];
const PERFORATION_BGR: [f64; 3] = [70.0, 72.0, 75.0];
const WALL_BGR: [f64; 3] = [38.0, 26.0, 120.0];
const MEDIUM_BGR: [f64; 3] = [62.0, 44.0, 196.0];
const GEL_BGR: [f64; 3] = [150.0, 118.0, 214.0];
const GEL_RIM_BGR: [f64; 3] = [178.0, 150.0, 228.0];

/// The per-thread images that do not change from frame to frame: holder-fixed textures, each a
/// periodic tile repeated to one tile more than the frame each way, and the noise field.
struct Cache {
    model: StereoscopeModel,
    holder: SampleHolder,
    stage: Mat,
    resin: Mat,
    marker: Mat,
    gel: Mat,
    noise: Mat,
}

thread_local! {
    static CACHE: RefCell<Option<Cache>> = const { RefCell::new(None) };
}

fn with_cache<R>(
    model: &StereoscopeModel,
    holder: &SampleHolder,
    f: impl FnOnce(&Cache) -> opencv::Result<R>,
) -> opencv::Result<R> {
    let cache = match CACHE.take() {
        Some(c) if c.model == *model && c.holder == *holder => c,
        _ => Cache::new(model, holder)?,
    };
    let result = f(&cache);
    CACHE.set(Some(cache));
    result
}

impl Cache {
    fn new(model: &StereoscopeModel, holder: &SampleHolder) -> opencv::Result<Self> {
        let size = Size::new(model.width as i32, model.height as i32);
        let px = |um: f64| um / model.um_per_px;
        // Print texture of the resin: fine grain, a coarser mottle, and layer lines ~50 µm apart
        // (a whole number of periods per tile, so the tile repeats seamlessly).
        let fine = grain(11, px(4.0).max(0.6))?;
        let mottle = grain(12, px(20.0))?;
        let periods = (f64::from(TILE) / px(50.0)).round().max(1.0);
        let lines = layer_lines(periods, &grain(13, px(60.0))?)?;
        let resin_tex = weighted(&[(&fine, 4.0), (&mottle, 3.0), (&lines, 2.5)])?;
        let gel_tex = weighted(&[
            (&grain(14, px(10.0))?, 5.0),
            (&grain(15, px(60.0))?, 4.0),
            (&grain(18, px(4.0).max(0.6))?, 3.0),
        ])?;
        let stage_tex = weighted(&[(&grain(16, px(8.0))?, 3.0), (&mottle, 2.0)])?;
        let mut marker = coloured(&resin_tex, MARKER_BGR, 0.8)?;
        perforate(&mut marker, px(60.0), 12)?;
        Ok(Self {
            model: model.clone(),
            holder: holder.clone(),
            stage: repeated(&coloured(&stage_tex, STAGE_BGR, 1.0)?, size)?,
            resin: repeated(&coloured(&resin_tex, RESIN_BGR, 1.0)?, size)?,
            marker: repeated(&marker, size)?,
            gel: repeated(&coloured(&gel_tex, GEL_BGR, 1.0)?, size)?,
            noise: noise_field(size, model.noise_sigma)?,
        })
    }

    /// The fixed-point frame `img` plus the window of the noise field picked by `seed`,
    /// rounded and saturated to 8 bits.
    fn with_noise(&self, img: &Mat, seed: u64) -> opencv::Result<Mat> {
        let h = splitmix64(seed);
        let span = (NOISE_MARGIN + 1) as u64;
        let (ox, oy) = ((h % span) as i32, ((h >> 32) % span) as i32);
        let window = self.noise.roi(Rect::new(ox, oy, img.cols(), img.rows()))?;
        let mut noisy = Mat::default();
        core::add(img, &window, &mut noisy, &core::no_array(), -1)?;
        let mut out = Mat::default();
        noisy.convert_to(&mut out, core::CV_8UC3, 1.0 / FIXED, 0.0)?;
        Ok(out)
    }
}

/// Unit-variance Gaussian noise smoothed by `sigma_px`, periodic over the tile.
fn grain(seed: i32, sigma_px: f64) -> opencv::Result<Mat> {
    core::set_rng_seed(seed)?;
    let zero = Scalar::all(0.0);
    let mut raw = Mat::new_rows_cols_with_default(TILE, TILE, core::CV_32FC1, zero)?;
    core::randn(&mut raw, &zero, &Scalar::all(1.0))?;
    let pad = ((4.0 * sigma_px).ceil() as i32 + 1).min(TILE);
    let mut wrapped = Mat::default();
    core::copy_make_border(
        &raw,
        &mut wrapped,
        pad,
        pad,
        pad,
        pad,
        core::BORDER_WRAP,
        zero,
    )?;
    let mut smooth = Mat::default();
    imgproc::gaussian_blur(
        &wrapped,
        &mut smooth,
        Size::new(0, 0),
        sigma_px,
        sigma_px,
        core::BORDER_REFLECT,
    )?;
    let tile = smooth.roi(Rect::new(pad, pad, TILE, TILE))?.try_clone()?;
    let (mut mean, mut sd) = (Mat::default(), Mat::default());
    core::mean_std_dev(&tile, &mut mean, &mut sd, &core::no_array())?;
    let (m, s) = (*mean.at::<f64>(0)?, *sd.at::<f64>(0)?);
    let mut unit = Mat::default();
    tile.convert_to(&mut unit, core::CV_32F, 1.0 / s.max(1e-9), -m / s.max(1e-9))?;
    Ok(unit)
}

/// Stripes along image x, `periods` per tile, their phase wandering with `wobble`.
fn layer_lines(periods: f64, wobble: &Mat) -> opencv::Result<Mat> {
    let mut data = Vec::with_capacity((TILE * TILE) as usize);
    let k = std::f64::consts::TAU * periods / f64::from(TILE);
    for y in 0..TILE {
        for x in 0..TILE {
            let w = f64::from(*wobble.at_2d::<f32>(y, x)?);
            data.push(((k * f64::from(y) + 0.8 * w).sin() * std::f64::consts::SQRT_2) as f32);
        }
    }
    Mat::new_rows_cols_with_data(TILE, TILE, &data)?.try_clone()
}

/// The weighted sum of single-channel f32 tiles.
fn weighted(parts: &[(&Mat, f64)]) -> opencv::Result<Mat> {
    let zero = Scalar::all(0.0);
    let mut sum = Mat::new_rows_cols_with_default(TILE, TILE, core::CV_32FC1, zero)?;
    for (tile, w) in parts {
        let mut next = Mat::default();
        core::scale_add(*tile, *w, &sum, &mut next)?;
        sum = next;
    }
    Ok(sum)
}

/// An 8-bit BGR tile: `bgr` plus `gain` times the texture (gray, so the colour stays).
fn coloured(tex: &Mat, bgr: [f64; 3], gain: f64) -> opencv::Result<Mat> {
    let mut tex3 = Mat::default();
    imgproc::cvt_color(tex, &mut tex3, imgproc::COLOR_GRAY2BGR, 0)?;
    let mut lit = Mat::default();
    let base = Scalar::new(bgr[0], bgr[1], bgr[2], 0.0);
    core::scale_add(
        &tex3,
        gain,
        &Mat::new_size_with_default(tex3.size()?, core::CV_32FC3, base)?,
        &mut lit,
    )?;
    let mut out = Mat::default();
    lit.convert_to(&mut out, core::CV_8UC3, 1.0, 0.0)?;
    Ok(out)
}

/// Punch `per_side`² holes of `radius_px` on a square grid into a marker tile (seed 000 III-C:
/// the marker regions are "thinned and perforated").
fn perforate(tile: &mut Mat, radius_px: f64, per_side: i32) -> opencv::Result<()> {
    let pitch = f64::from(TILE) / f64::from(per_side);
    let colour = bgr_scalar(PERFORATION_BGR);
    for j in 0..per_side {
        for i in 0..per_side {
            let c = fixed([(f64::from(i) + 0.5) * pitch, (f64::from(j) + 0.5) * pitch]);
            let r = (radius_px * 16.0).round() as i32;
            imgproc::circle(tile, c, r, colour, -1, imgproc::LINE_AA, SHIFT)?;
        }
    }
    Ok(())
}

/// `tile` repeated to one tile more than `size` each way, so any window of `size` can start at
/// any offset within a tile.
fn repeated(tile: &Mat, size: Size) -> opencv::Result<Mat> {
    let nx = (size.width + TILE - 1) / TILE + 1;
    let ny = (size.height + TILE - 1) / TILE + 1;
    core::repeat(tile, ny, nx)
}

fn noise_field(size: Size, sigma: f64) -> opencv::Result<Mat> {
    core::set_rng_seed(17)?;
    let zero = Scalar::all(0.0);
    let (w, h) = (size.width + NOISE_MARGIN, size.height + NOISE_MARGIN);
    let mut noise = Mat::new_rows_cols_with_default(h, w, core::CV_16SC3, zero)?;
    core::randn(&mut noise, &zero, &Scalar::all(sigma * FIXED))?;
    Ok(noise)
}

fn bgr_scalar(bgr: [f64; 3]) -> Scalar {
    Scalar::new(bgr[0], bgr[1], bgr[2], 0.0)
}

/// A point in the drawing primitives' fixed point.
fn fixed(p: [f64; 2]) -> Point {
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
fn compose(cache: &Cache, centre_mm: [f64; 3]) -> opencv::Result<Mat> {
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
fn fill_disk(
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

/// Fixed-point scale of the blurred frame, so that rounding to 8 bits happens once, after the
/// noise (rounding the blurred frame itself would add a staircase whose Laplacian does not fall
/// with the blur).
const FIXED: f64 = 16.0;

/// `img` (8-bit) in fixed point, blurred by a Gaussian of `sigma` px. Large blurs run on a
/// Gaussian pyramid: `L` levels of `pyrDown` (each adds a variance of 1 px² at its input scale),
/// a Gaussian of sigma ≥ 1 at the small scale, `L` levels of `pyrUp` (1 px² each at its output
/// scale), so the total variance is `σ²` exactly and the result grows smoothly with `σ`.
fn defocused(img: &Mat, sigma: f64) -> opencv::Result<Mat> {
    let mut fixed_img = Mat::default();
    img.convert_to(&mut fixed_img, core::CV_16SC3, FIXED, 0.0)?;
    let border = core::BORDER_REFLECT;
    let size = img.size()?;
    let levels = (1..=5)
        .rev()
        .find(|&l| {
            let k = f64::from(1 << l);
            let small_enough = size.width.min(size.height) >> l >= 8;
            small_enough && sigma * sigma >= (5.0 * k * k - 2.0) / 3.0
        })
        .unwrap_or(0);
    let mut out = Mat::default();
    if levels == 0 {
        // A kernel out to 3σ (OpenCV picks 4σ for 16-bit images, a third slower).
        let k = 2 * (3.0 * sigma).ceil() as i32 + 1;
        imgproc::gaussian_blur(&fixed_img, &mut out, Size::new(k, k), sigma, sigma, border)?;
        return Ok(out);
    }
    let k = 1 << levels;
    let (pw, ph) = (
        (size.width + k - 1) / k * k - size.width,
        (size.height + k - 1) / k * k - size.height,
    );
    let mut cur = Mat::default();
    core::copy_make_border(&fixed_img, &mut cur, 0, ph, 0, pw, border, Scalar::all(0.0))?;
    for _ in 0..levels {
        let mut next = Mat::default();
        imgproc::pyr_down(&cur, &mut next, Size::new(0, 0), core::BORDER_DEFAULT)?;
        cur = next;
    }
    let kf = f64::from(k);
    let s = ((sigma * sigma - 2.0 * (kf * kf - 1.0) / 3.0) / (kf * kf)).sqrt();
    let mut soft = Mat::default();
    imgproc::gaussian_blur(&cur, &mut soft, Size::new(0, 0), s, s, border)?;
    cur = soft;
    for _ in 0..levels {
        let mut next = Mat::default();
        imgproc::pyr_up(&cur, &mut next, Size::new(0, 0), core::BORDER_DEFAULT)?;
        cur = next;
    }
    cur.roi(Rect::new(0, 0, size.width, size.height))?
        .copy_to(&mut out)?;
    Ok(out)
}

/// SplitMix64: spreads consecutive seeds over the whole u64 range.
fn splitmix64(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::focus::focus_score;

    /// A 12 × 8 mm view at 25 µm/px: fast, and large enough to hold the cavity.
    fn coarse() -> StereoscopeModel {
        StereoscopeModel {
            width: 480,
            height: 320,
            um_per_px: 25.0,
            ..Default::default()
        }
    }

    fn bgr_at(img: &Mat, px: [f64; 2]) -> [f64; 3] {
        let v = img
            .at_2d::<core::Vec3b>(px[1].round() as i32, px[0].round() as i32)
            .unwrap();
        [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
    }

    #[test]
    fn features_appear_where_the_holder_puts_them() {
        let (model, holder) = (coarse(), SampleHolder::default());
        let c = [-2.0, -0.5, 80.0];
        let img = render_stereoscope(&model, &holder, c, 80.0, 1).unwrap();
        assert_eq!(
            (img.cols(), img.rows(), img.typ()),
            (480, 320, core::CV_8UC3)
        );
        let at = |hx: f64, hy: f64| bgr_at(&img, model.px_from_table_mm([c[0] + hx, c[1] + hy]));
        let medium = at(3.1, 0.0);
        assert!(
            medium[2] > medium[1] + 100.0,
            "red medium in the cavity: {medium:?}"
        );
        let gel = at(0.25, -0.15);
        assert!(
            gel[0] > 120.0 && gel[2] > 180.0 && gel[2] > gel[1] + 50.0,
            "gel: {gel:?}"
        );
        let resin = at(4.7, 0.0);
        assert!(resin.iter().all(|&v| v > 185.0), "resin: {resin:?}");
        // The inner marker at 22.5°: its cross centre is darker than the resin around it.
        let (s, co) = 22.5f64.to_radians().sin_cos();
        let marker = at(8.0 * co, 8.0 * s);
        assert!(marker.iter().all(|&v| v < 160.0), "marker: {marker:?}");
        // Outside the holder: the dark stage.
        let off = render_stereoscope(&model, &holder, [20.0, 0.0, 80.0], 80.0, 1).unwrap();
        assert!(bgr_at(&off, [240.0, 160.0]).iter().all(|&v| v < 80.0));
    }

    #[test]
    fn the_picture_moves_with_the_holder() {
        let model = StereoscopeModel {
            width: 160,
            height: 128,
            noise_sigma: 0.0,
            ..Default::default()
        };
        let holder = SampleHolder::default();
        let dx_mm = 10.0 * model.um_per_px * 1e-3;
        // Away from half pixels, where the texture's whole-pixel offset could round either way.
        let a = render_stereoscope(&model, &holder, [3.31, 0.21, 80.0], 80.0, 1).unwrap();
        let b = render_stereoscope(&model, &holder, [3.31 + dx_mm, 0.21, 80.0], 80.0, 1).unwrap();
        let ra = a.roi(Rect::new(10, 10, 130, 108)).unwrap();
        let rb = b.roi(Rect::new(20, 10, 130, 108)).unwrap();
        let mut diff = Mat::default();
        core::absdiff(&ra, &rb, &mut diff).unwrap();
        let max = core::norm(&diff, core::NORM_INF, &core::no_array()).unwrap();
        assert!(max <= 1.0, "shifted by 10 px, the frames differ by {max}");
    }

    /// The variance of the 8-neighbour Laplacian of the fixed-point frame, in gray levels².
    fn fixed_sharpness(img: &Mat) -> f64 {
        let mut gray = Mat::default();
        let mut f = Mat::default();
        img.convert_to(&mut f, core::CV_32FC3, 1.0 / FIXED, 0.0)
            .unwrap();
        imgproc::cvt_color(&f, &mut gray, imgproc::COLOR_BGR2GRAY, 0).unwrap();
        let k = Mat::from_slice_2d(&[[-1.0f32, -1.0, -1.0], [-1.0, 8.0, -1.0], [-1.0, -1.0, -1.0]])
            .unwrap();
        let mut lap = Mat::default();
        let anchor = Point::new(-1, -1);
        imgproc::filter_2d(&gray, &mut lap, -1, &k, anchor, 0.0, core::BORDER_REFLECT).unwrap();
        let (mut mean, mut sd) = (Mat::default(), Mat::default());
        core::mean_std_dev(&lap, &mut mean, &mut sd, &core::no_array()).unwrap();
        sd.at::<f64>(0).unwrap().powi(2)
    }

    #[test]
    fn blur_grows_strictly_with_defocus_and_frames_repeat_per_seed() {
        let model = StereoscopeModel {
            width: 256,
            height: 200,
            ..Default::default()
        };
        let holder = SampleHolder::default();
        let sharp = with_cache(&model, &holder, |c| compose(c, [6.0, 2.0, 80.0])).unwrap();
        let mut last = f64::INFINITY;
        for dz in [
            0.0, 5.0, 20.0, 60.0, 120.0, 123.0, 200.0, 252.0, 400.0, 900.0, 1500.0, 2000.0,
        ] {
            let sigma = model.blur_sigma_px(dz);
            assert!(model.blur_sigma_px(dz + 1.0) > sigma || dz >= 2000.0);
            // Through every pyramid depth (σ = 2.45, 5.03, 10.2, 20.6 px), without a step.
            let s = fixed_sharpness(&defocused(&sharp, sigma).unwrap());
            assert!(
                s < last,
                "sharpness at {dz} µm ({sigma:.2} px): {s} ≥ {last}"
            );
            last = s;
        }
        let frame = |dz_um: f64, seed| {
            let z = 80.0 - dz_um * 1e-3;
            render_stereoscope(&model, &holder, [6.0, 2.0, z], 80.0, seed).unwrap()
        };
        let scores: Vec<f64> = [0.0, 30.0, 100.0]
            .iter()
            .map(|&dz| focus_score(&frame(dz, 3)).unwrap())
            .collect();
        assert!(scores[0] > scores[1] && scores[1] > scores[2], "{scores:?}");
        let same = |a: &Mat, b: &Mat| {
            let mut d = Mat::default();
            core::absdiff(a, b, &mut d).unwrap();
            core::count_non_zero(&d.reshape(1, 0).unwrap()).unwrap() == 0
        };
        assert!(same(&frame(30.0, 5), &frame(30.0, 5)));
        assert!(!same(&frame(30.0, 5), &frame(30.0, 6)));
    }

    #[test]
    fn edge_truth_follows_the_geometry() {
        let (model, holder) = (StereoscopeModel::default(), SampleHolder::default());
        let t = holder_edge_truth(&model, &holder, [-15.0, 0.0, 80.0]);
        assert!((t.rim_distance_um - 1000.0).abs() < 1e-9);
        assert_eq!(t.towards_centre, [-1.0, 0.0]);
        assert!(t.rim_in_view);
        assert!(!holder_edge_truth(&model, &holder, [0.0, 3.0, 80.0]).rim_in_view);
        assert!(!holder_edge_truth(&model, &holder, [0.0, 25.0, 80.0]).rim_in_view);
        assert!(holder_edge_truth(&model, &holder, [0.0, 18.0, 80.0]).rim_in_view);
    }

    #[test]
    fn disks_have_the_area_of_their_radius() {
        for line in [imgproc::LINE_8, imgproc::LINE_AA] {
            for r in [40.3, 250.7] {
                let zero = Scalar::all(0.0);
                let mut m = Mat::new_rows_cols_with_default(600, 600, core::CV_8UC1, zero).unwrap();
                fill_disk(&mut m, [300.2, 299.6], r, Scalar::all(255.0), line).unwrap();
                let area = core::sum_elems(&m).unwrap()[0] / 255.0;
                let eff = (area / std::f64::consts::PI).sqrt();
                assert!(
                    (eff - r).abs() < 0.1,
                    "line type {line}: radius {r} fills {eff}"
                );
            }
        }
    }

    #[test]
    fn rejects_a_bad_model() {
        let bad = StereoscopeModel {
            width: 0,
            ..Default::default()
        };
        let r = render_stereoscope(&bad, &SampleHolder::default(), [0.0; 3], 80.0, 1);
        assert!(matches!(r, Err(VisionError::InvalidParams { .. })));
    }
}
