//! Stitching of the grid search (seed 000 III-C, eq. 5–7, after VFSMS [22]): tiles shrunk to
//! the analysis pixel size, each registered to the one before it in the serpentine order by
//! phase correlation around the commanded stage move (eq. 5, translation only), the
//! translations chained from the first tile (eq. 6) and the tiles blended with weights that
//! fall to zero at their borders (eq. 7).

use super::{HolderParams, OP, gray_f32};
use crate::vision::error::{CvContext, VisionError};
use crate::vision::phase_correlation::unbiased_size;
use opencv::core::{self, Mat, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// Fewest pixels of predicted overlap, each way, for a pair to be registered.
const MIN_OVERLAP_PX: i32 = 24;
/// Sigma of the low-pass taken off the tiles before registration, analysis px (0.5 mm).
const HIGH_PASS_SIGMA_PX: f64 = 25.0;

/// One stereoscope frame of the grid search.
#[derive(Clone, Debug)]
pub struct Tile {
    /// The frame, 8-bit BGR or gray.
    pub image: Mat,
    /// Grid row.
    pub row: usize,
    /// Grid column.
    pub col: usize,
    /// Where the image centre lies in the stage frame (commanded), mm.
    pub center_mm: [f64; 2],
}

/// How one consecutive pair registered (seed 000 eq. 5).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PairResidual {
    /// The earlier tile (row, col).
    pub from: [usize; 2],
    /// The later tile (row, col).
    pub to: [usize; 2],
    /// Registered minus commanded offset of the later tile, µm (zero when not registered).
    pub correction_um: [f64; 2],
    /// Phase-correlation response (0 when the tiles did not overlap).
    pub response: f64,
    /// RMS difference of the high-passed levels over the overlap after alignment, the residual
    /// of eq. 5 per pixel (gray levels; `None` when the tiles did not overlap).
    pub rms_level: Option<f64>,
    /// Whether the registration was trusted; if not, the commanded move was kept.
    pub registered: bool,
}

/// The stitched scan (eq. 7) in the stage frame.
#[derive(Debug)]
pub struct Mosaic {
    /// Blended gray levels, 32-bit float, at `um_per_px`.
    pub image: Mat,
    /// 255 where at least one tile contributes, 8-bit.
    pub valid: Mat,
    /// Stage-frame position of pixel (0, 0), mm.
    pub origin_mm: [f64; 2],
    /// Pixel size, µm.
    pub um_per_px: f64,
    /// Each consecutive pair's registration, in scan order.
    pub pairs: Vec<PairResidual>,
    /// Where each tile was commanded and where the registration put it, in scan order.
    pub placements: Vec<TilePlacement>,
}

/// One tile's place in the mosaic (eq. 6): the commanded centre and the registered one, both in
/// the stage frame; their difference is what the stage really did against what it was told.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TilePlacement {
    /// The tile (row, col).
    pub at: [usize; 2],
    /// Its commanded image centre, mm.
    pub commanded_mm: [f64; 2],
    /// Its image centre after registration and chaining, mm.
    pub registered_mm: [f64; 2],
}

impl Mosaic {
    /// Stage-frame mm of the mosaic pixel `px`.
    pub fn stage_mm_from_px(&self, px: [f64; 2]) -> [f64; 2] {
        let s = self.um_per_px * 1e-3;
        [self.origin_mm[0] + px[0] * s, self.origin_mm[1] + px[1] * s]
    }

    /// The mosaic pixel of the stage-frame point `mm` (the inverse of
    /// [`Mosaic::stage_mm_from_px`]).
    pub fn px_from_stage_mm(&self, mm: [f64; 2]) -> [f64; 2] {
        let s = 1e3 / self.um_per_px;
        [
            (mm[0] - self.origin_mm[0]) * s,
            (mm[1] - self.origin_mm[1]) * s,
        ]
    }

    /// The mosaic with every pixel outside the tiles set to the brightest inside them (the
    /// resin), so nothing beyond the mosaic's edge reads as a dark marker or cavity wall.
    pub fn outside_as_resin(&self) -> Result<Mat, VisionError> {
        let mut filled = self.image.clone();
        let mut outside = Mat::default();
        core::bitwise_not_def(&self.valid, &mut outside).op(OP)?;
        let mut top = 0.0;
        core::min_max_loc(&self.image, None, Some(&mut top), None, None, &self.valid).op(OP)?;
        filled.set_to(&Scalar::all(top), &outside).op(OP)?;
        Ok(filled)
    }

    /// The mosaic as 8-bit gray, for display and files.
    pub fn to_gray8(&self) -> Result<Mat, VisionError> {
        let mut out = Mat::default();
        self.image
            .convert_to(&mut out, core::CV_8U, 1.0, 0.0)
            .op(OP)?;
        Ok(out)
    }
}

/// Stitch the grid search's tiles (seed 000 eq. 5–7). Tiles must share one size; they are
/// registered in serpentine order (row by row, every other row backwards), each against the one
/// before, starting from the commanded offset; a pair whose correction exceeds
/// `max_correction_um` or whose response is below `min_response` keeps the commanded move.
/// The chain (eq. 6) is placed in the stage frame by the mean of the commanded positions.
pub fn stitch_tiles(
    tiles: &[Tile],
    um_per_px: f64,
    params: &HolderParams,
) -> Result<Mosaic, VisionError> {
    check_tiles(tiles, um_per_px)?;
    let mut order: Vec<&Tile> = tiles.iter().collect();
    order.sort_by_key(|t| {
        (
            t.row,
            if t.row % 2 == 0 {
                t.col
            } else {
                usize::MAX - t.col
            },
        )
    });
    let k = params.analysis_um_per_px / um_per_px;
    let shrunk = order
        .iter()
        .map(|t| shrink(&t.image, k))
        .collect::<Result<Vec<_>, _>>()?;
    let size = shrunk[0].size().op(OP)?;
    let px_per_mm = 1e3 / params.analysis_um_per_px;
    let commanded: Vec<[f64; 2]> = order
        .iter()
        .map(|t| [t.center_mm[0] * px_per_mm, t.center_mm[1] * px_per_mm])
        .collect();
    let mut chain = vec![[0.0; 2]];
    let mut pairs = Vec::with_capacity(order.len().saturating_sub(1));
    for t in 1..order.len() {
        let d0 = [
            commanded[t][0] - commanded[t - 1][0],
            commanded[t][1] - commanded[t - 1][1],
        ];
        let (d, mut pair) = register_pair(&shrunk[t - 1], &shrunk[t], d0, params)?;
        pair.from = [order[t - 1].row, order[t - 1].col];
        pair.to = [order[t].row, order[t].col];
        pairs.push(pair);
        let last = chain[t - 1];
        chain.push([last[0] + d[0], last[1] + d[1]]);
    }
    let n = order.len() as f64;
    let anchor = [0, 1].map(|i| {
        commanded
            .iter()
            .zip(&chain)
            .map(|(q, p)| q[i] - p[i])
            .sum::<f64>()
            / n
    });
    let half = [
        (f64::from(size.width) - 1.0) / 2.0,
        (f64::from(size.height) - 1.0) / 2.0,
    ];
    let corners: Vec<[f64; 2]> = chain
        .iter()
        .map(|p| [p[0] + anchor[0] - half[0], p[1] + anchor[1] - half[1]])
        .collect();
    let lo = [0, 1].map(|i| {
        corners
            .iter()
            .map(|c| c[i])
            .fold(f64::INFINITY, f64::min)
            .floor()
    });
    let hi = [0, 1].map(|i| {
        corners
            .iter()
            .map(|c| c[i])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
    });
    let canvas = Size::new(
        (hi[0] - lo[0]) as i32 + size.width + 1,
        (hi[1] - lo[1]) as i32 + size.height + 1,
    );
    let placed: Vec<[f64; 2]> = corners
        .iter()
        .map(|c| [c[0] - lo[0], c[1] - lo[1]])
        .collect();
    let (image, valid) = blend(&shrunk, &placed, canvas)?;
    let placements = order
        .iter()
        .zip(&chain)
        .map(|(t, p)| TilePlacement {
            at: [t.row, t.col],
            commanded_mm: t.center_mm,
            registered_mm: [0, 1].map(|i| (p[i] + anchor[i]) / px_per_mm),
        })
        .collect();
    Ok(Mosaic {
        image,
        valid,
        origin_mm: [lo[0] / px_per_mm, lo[1] / px_per_mm],
        um_per_px: params.analysis_um_per_px,
        pairs,
        placements,
    })
}

fn check_tiles(tiles: &[Tile], um_per_px: f64) -> Result<(), VisionError> {
    let bad = |reason: String| Err(VisionError::InvalidParams { op: OP, reason });
    if !(um_per_px.is_finite() && um_per_px > 0.0 && um_per_px < 1e4) {
        return bad(format!("pixel size {um_per_px} µm is not a positive size"));
    }
    let Some(first) = tiles.first() else {
        return bad("no tiles".into());
    };
    let size = first.image.size().op(OP)?;
    for t in tiles {
        if t.image.empty() || t.image.size().op(OP)? != size {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: format!(
                    "tile ({}, {}) is empty or not {}×{} px like the first",
                    t.row, t.col, size.width, size.height
                ),
            });
        }
        if t.center_mm.iter().any(|v| !v.is_finite() || v.abs() > 1e4) {
            return bad(format!(
                "tile ({}, {}) centre {:?} mm is not finite",
                t.row, t.col, t.center_mm
            ));
        }
        let twins = tiles.iter().filter(|o| (o.row, o.col) == (t.row, t.col));
        if twins.count() > 1 {
            return bad(format!("two tiles at row {}, column {}", t.row, t.col));
        }
    }
    Ok(())
}

/// A tile in gray at the analysis scale: `k` source px per analysis px, the image centre kept
/// on the image centre (anti-aliased by a Gaussian when shrinking).
fn shrink(image: &Mat, k: f64) -> Result<Mat, VisionError> {
    let gray = gray_f32(image, OP)?;
    let src = gray.size().op(OP)?;
    let w = ((f64::from(src.width) / k).floor() as i32).max(MIN_OVERLAP_PX * 2);
    let h = ((f64::from(src.height) / k).floor() as i32).max(MIN_OVERLAP_PX * 2);
    let smooth = if k > 1.0 {
        let sigma = 0.5 * (k * k - 1.0).sqrt();
        let mut s = Mat::default();
        imgproc::gaussian_blur(
            &gray,
            &mut s,
            Size::new(0, 0),
            sigma,
            sigma,
            core::BORDER_REFLECT,
        )
        .op(OP)?;
        s
    } else {
        gray
    };
    let cs = [
        (f64::from(src.width) - 1.0) / 2.0,
        (f64::from(src.height) - 1.0) / 2.0,
    ];
    let cd = [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0];
    let m =
        Mat::from_slice_2d(&[[k, 0.0, cs[0] - k * cd[0]], [0.0, k, cs[1] - k * cd[1]]]).op(OP)?;
    let mut out = Mat::default();
    imgproc::warp_affine(
        &smooth,
        &mut out,
        &m,
        Size::new(w, h),
        imgproc::INTER_LINEAR | imgproc::WARP_INVERSE_MAP,
        core::BORDER_REPLICATE,
        Scalar::all(0.0),
    )
    .op(OP)?;
    Ok(out)
}

/// Register `b` against `a` (seed 000 eq. 5, translation only) around the commanded offset
/// `d0` of b's content relative to a's, px: phase correlation over the predicted overlap.
fn register_pair(
    a: &Mat,
    b: &Mat,
    d0: [f64; 2],
    params: &HolderParams,
) -> Result<([f64; 2], PairResidual), VisionError> {
    let size = a.size().op(OP)?;
    let di = [d0[0].round() as i32, d0[1].round() as i32];
    let (ow, oh) = (size.width - di[0].abs(), size.height - di[1].abs());
    let mut pair = PairResidual {
        from: [0, 0],
        to: [0, 0],
        correction_um: [0.0; 2],
        response: 0.0,
        rms_level: None,
        registered: false,
    };
    if ow < MIN_OVERLAP_PX || oh < MIN_OVERLAP_PX {
        return Ok((d0, pair));
    }
    let (ew, eh) = (unbiased_size(ow).op(OP)?, unbiased_size(oh).op(OP)?);
    let inset = [(ow - ew) / 2, (oh - eh) / 2];
    let ra = Rect::new(di[0].max(0) + inset[0], di[1].max(0) + inset[1], ew, eh);
    let rb = Rect::new(
        (-di[0]).max(0) + inset[0],
        (-di[1]).max(0) + inset[1],
        ew,
        eh,
    );
    let (ow, oh) = (ew, eh);
    let (ca, cb) = (a.roi(ra).op(OP)?, b.roi(rb).op(OP)?);
    let (ca, cb) = (high_pass(&ca)?, high_pass(&cb)?);
    let mut window = Mat::default();
    imgproc::create_hanning_window(&mut window, Size::new(ow, oh), core::CV_32F).op(OP)?;
    let mut response = 0.0;
    let s = imgproc::phase_correlate(&ca, &cb, &window, Some(&mut response)).op(OP)?;
    // b's crop is a's crop moved by s: its content sits s further on in a.
    let d = [f64::from(di[0]) - s.x, f64::from(di[1]) - s.y];
    let correction = [d[0] - d0[0], d[1] - d0[1]];
    let um = params.analysis_um_per_px;
    pair.response = response;
    let trusted = response >= params.min_response
        && correction[0].hypot(correction[1]) * um <= params.max_correction_um;
    let d = if trusted { d } else { d0 };
    pair.registered = trusted;
    pair.correction_um = [(d[0] - d0[0]) * um, (d[1] - d0[1]) * um];
    pair.rms_level = Some(aligned_rms(
        &ca,
        &cb,
        [d[0] - f64::from(di[0]), d[1] - f64::from(di[1])],
    )?);
    Ok((d, pair))
}

/// `img` minus its Gaussian blur of [`HIGH_PASS_SIGMA_PX`]: the light's vignetting and
/// gradient, the same in every tile, would pull the correlation towards the commanded move.
fn high_pass(img: &impl core::ToInputArray) -> Result<Mat, VisionError> {
    let mut low = Mat::default();
    let s = HIGH_PASS_SIGMA_PX;
    imgproc::gaussian_blur(img, &mut low, Size::new(0, 0), s, s, core::BORDER_REFLECT).op(OP)?;
    let mut out = Mat::default();
    core::subtract(img, &low, &mut out, &core::no_array(), -1).op(OP)?;
    Ok(out)
}

/// RMS difference of `a` and `b` moved by `t` px onto it, away from the border.
fn aligned_rms(a: &Mat, b: &Mat, t: [f64; 2]) -> Result<f64, VisionError> {
    let size = a.size().op(OP)?;
    let m = Mat::from_slice_2d(&[[1.0, 0.0, -t[0]], [0.0, 1.0, -t[1]]]).op(OP)?;
    let mut moved = Mat::default();
    imgproc::warp_affine(
        b,
        &mut moved,
        &m,
        size,
        imgproc::INTER_LINEAR,
        core::BORDER_REPLICATE,
        Scalar::all(0.0),
    )
    .op(OP)?;
    let margin = (t[0].abs().max(t[1].abs()).ceil() as i32) + 2;
    let inner = Rect::new(
        margin,
        margin,
        (size.width - 2 * margin).max(1),
        (size.height - 2 * margin).max(1),
    );
    let inner = inner & Rect::new(0, 0, size.width, size.height);
    let (pa, pb) = (a.roi(inner).op(OP)?, moved.roi(inner).op(OP)?);
    let norm = core::norm2(&pa, &pb, core::NORM_L2, &core::no_array()).op(OP)?;
    Ok(norm / f64::from(inner.area().max(1)).sqrt())
}

/// Blend the tiles placed with their top-left corners at `placed` (canvas px) into one image
/// (seed 000 eq. 7): weights are the product of each axis's distance to the tile border.
fn blend(tiles: &[Mat], placed: &[[f64; 2]], canvas: Size) -> Result<(Mat, Mat), VisionError> {
    let size = tiles[0].size().op(OP)?;
    let weight = border_weight(size)?;
    let zero = Scalar::all(0.0);
    let mut acc = Mat::new_size_with_default(canvas, core::CV_32F, zero).op(OP)?;
    let mut wsum = Mat::new_size_with_default(canvas, core::CV_32F, zero).op(OP)?;
    let roi_size = Size::new(size.width + 1, size.height + 1);
    for (tile, p) in tiles.iter().zip(placed) {
        let (ix, iy) = (p[0].floor(), p[1].floor());
        let m = Mat::from_slice_2d(&[[1.0, 0.0, p[0] - ix], [0.0, 1.0, p[1] - iy]]).op(OP)?;
        let roi = Rect::new(ix as i32, iy as i32, roi_size.width, roi_size.height);
        let warp = |src: &Mat| -> Result<Mat, VisionError> {
            let mut out = Mat::default();
            imgproc::warp_affine(
                src,
                &mut out,
                &m,
                roi_size,
                imgproc::INTER_LINEAR,
                core::BORDER_CONSTANT,
                zero,
            )
            .op(OP)?;
            Ok(out)
        };
        let (img, w) = (warp(tile)?, warp(&weight)?);
        let mut weighted = Mat::default();
        core::multiply(&img, &w, &mut weighted, 1.0, -1).op(OP)?;
        add_into(&mut acc, roi, &weighted)?;
        add_into(&mut wsum, roi, &w)?;
    }
    let mut valid = Mat::default();
    imgproc::threshold(&wsum, &mut valid, 1e-4, 255.0, imgproc::THRESH_BINARY).op(OP)?;
    let mut valid8 = Mat::default();
    valid
        .convert_to(&mut valid8, core::CV_8U, 1.0, 0.0)
        .op(OP)?;
    let mut safe = Mat::default();
    core::max(&wsum, &Scalar::all(1e-4), &mut safe).op(OP)?;
    let mut image = Mat::default();
    core::divide2(&acc, &safe, &mut image, 1.0, -1).op(OP)?;
    Ok((image, valid8))
}

/// `canvas[roi] += part`.
fn add_into(canvas: &mut Mat, roi: Rect, part: &Mat) -> Result<(), VisionError> {
    let mut sum = Mat::default();
    core::add(
        &canvas.roi(roi).op(OP)?,
        part,
        &mut sum,
        &core::no_array(),
        -1,
    )
    .op(OP)?;
    sum.copy_to(&mut canvas.roi_mut(roi).op(OP)?).op(OP)
}

/// The blend weight of eq. 7: `wx·wy`, each rising linearly from the border to the middle.
fn border_weight(size: Size) -> Result<Mat, VisionError> {
    let ramp = |n: i32| -> Vec<f32> {
        (0..n)
            .map(|i| {
                let edge = (i + 1).min(n - i) as f32;
                edge / (n as f32 / 2.0)
            })
            .collect()
    };
    let (wx, wy) = (ramp(size.width), ramp(size.height));
    let rows: Vec<Vec<f32>> = wy
        .iter()
        .map(|y| wx.iter().map(|x| x * y).collect())
        .collect();
    Mat::from_slice_2d(&rows).op(OP)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tile_registers_on_itself_with_no_correction_whatever_the_overlap_width() {
        let params = HolderParams::default();
        for width in [221, 222, 250, 301] {
            let mut noise =
                Mat::new_rows_cols_with_default(150, width, core::CV_32F, Scalar::all(0.0))
                    .unwrap();
            core::randn(&mut noise, &Scalar::all(128.0), &Scalar::all(40.0)).unwrap();
            let mut tile = Mat::default();
            imgproc::gaussian_blur(
                &noise,
                &mut tile,
                Size::new(0, 0),
                2.0,
                2.0,
                core::BORDER_REFLECT,
            )
            .unwrap();
            let (d, pair) = register_pair(&tile, &tile, [0.0, 0.0], &params).unwrap();
            assert!(pair.registered, "{width} px: {pair:?}");
            assert!(d[0].abs() < 0.02 && d[1].abs() < 0.02, "{width} px: {d:?}");
        }
    }
}
