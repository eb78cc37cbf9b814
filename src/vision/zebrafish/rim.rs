//! Yolk rim fit, the robustness step after seed 001 Fig. 1a-vii's HoughCircles: each candidate
//! circle is scored by the yolk's edge along it, and the chosen one is refitted to that edge.
//!
//! On real bright-field images (issue 11) the largest circle in the region is often not the
//! yolk: the chorion ring, or the curled body and yolk together, make larger circles. What they
//! lack is the yolk's own edge: the specimen-bright contrast image falls steeply, outward, right
//! on the yolk's circle. The score is that outward fall along the circle (a few µm of slack),
//! averaged over 72 directions; the fit moves the circle onto the steepest outward fall in each
//! direction (a least-squares circle through those points, iterated).

use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;

use std::sync::LazyLock;

use crate::vision::error::{CvContext, VisionError};

/// Directions sampled around a circle.
const DIRECTIONS: usize = 72;
/// Radial slack of the score, px of the search scale, either side of the circle.
const SLACK_PX: f64 = 2.0;
/// The fit looks for the edge within this fraction of the radius inside and outside.
const FIT_BAND: f64 = 0.25;
/// Radial steps of the fit's search band.
const FIT_STEPS: usize = 21;
/// Directions whose edge is weaker than this quantile of all directions' edges are left out
/// of the fit (tissue lying over the rim there).
const FIT_KEEP_QUANTILE: f64 = 0.4;
/// Fit iterations.
const FIT_ITERATIONS: usize = 3;
/// The gradient noise is the median of every this-many-th gradient value (speed step).
const NOISE_SAMPLE_STEP: usize = 7;

/// How well a circle follows a yolk edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimScore {
    /// Mean outward fall of the contrast image across the circle, gray levels per px of the
    /// search scale (negative parts count as 0).
    pub strength: f64,
    /// Fraction of directions in which the fall exceeds three noise σ of the gradient.
    pub coverage: f64,
}

/// The gradient of the smoothed contrast image the candidates are searched in.
pub struct RimImage {
    /// Row-major x and y Sobel derivatives (8 × the gradient in gray levels per px),
    /// `width` × `height`.
    gx: Vec<i16>,
    gy: Vec<i16>,
    width: i32,
    height: i32,
    /// Robust 1 σ of one gradient component over the image, gray levels per px (the median
    /// absolute value of every [`NOISE_SAMPLE_STEP`]-th one / 0.6745: most of it is
    /// background).
    noise: f64,
    /// +1 when the image is specimen-bright, −1 when the specimen is dark.
    sign: f64,
}

/// The 3 × 3 Sobel derivative is 8 × the gradient.
const SOBEL_GAIN: f64 = 8.0;

impl RimImage {
    /// The gradient of `image` (8-bit; darker specimen when `specimen_is_dark`) after a
    /// Gaussian of `sigma_px`, as gray levels per px (3 × 3 Sobel / 8, both derivatives in one
    /// pass).
    pub fn new(image: &Mat, sigma_px: f64, specimen_is_dark: bool) -> Result<Self, VisionError> {
        const OP: &str = "yolk rim (gradient)";
        let mut smooth = Mat::default();
        imgproc::gaussian_blur(
            image,
            &mut smooth,
            Size::new(0, 0),
            sigma_px.max(0.3),
            sigma_px.max(0.3),
            core::BORDER_REPLICATE,
        )
        .op(OP)?;
        let (mut dx, mut dy) = (Mat::default(), Mat::default());
        imgproc::spatial_gradient(&smooth, &mut dx, &mut dy, 3, core::BORDER_REPLICATE).op(OP)?;
        let (width, height) = (smooth.cols(), smooth.rows());
        let as_vec = |m: Mat| -> Result<Vec<i16>, VisionError> {
            let m = if m.is_continuous() {
                m
            } else {
                m.try_clone().op(OP)?
            };
            Ok(m.data_typed::<i16>().op(OP)?.to_vec())
        };
        let (gx, gy) = (as_vec(dx)?, as_vec(dy)?);
        // Every NOISE_SAMPLE_STEP-th value: tens of thousands of sampled gradients have the
        // median of them all to well within its use (a three-σ floor).
        let mut magnitudes: Vec<u16> = gx
            .iter()
            .step_by(NOISE_SAMPLE_STEP)
            .map(|v| v.unsigned_abs())
            .collect();
        let noise = if magnitudes.is_empty() {
            0.0
        } else {
            let mid = magnitudes.len() / 2;
            let (_, median, _) = magnitudes.select_nth_unstable(mid);
            f64::from(*median) / SOBEL_GAIN / 0.6745
        };
        let sign = if specimen_is_dark { -1.0 } else { 1.0 };
        Ok(Self {
            gx,
            gy,
            width,
            height,
            noise,
            sign,
        })
    }

    /// The score of the circle at `center` (px of the window) with `radius` px.
    pub fn score(&self, center: [f64; 2], radius: f64) -> RimScore {
        let floor = 3.0 * self.noise;
        let (mut sum, mut covered) = (0.0, 0usize);
        for (cos, sin) in directions() {
            let mut best = f64::NEG_INFINITY;
            let mut dr = -SLACK_PX;
            while dr <= SLACK_PX + 1e-9 {
                best = best.max(self.outward_fall(center, radius + dr, cos, sin));
                dr += 1.0;
            }
            sum += best.max(0.0);
            covered += usize::from(best > floor);
        }
        RimScore {
            strength: sum / DIRECTIONS as f64,
            coverage: covered as f64 / DIRECTIONS as f64,
        }
    }

    /// The circle refitted to the steepest outward fall within ±25 % of its radius in every
    /// direction; `None` when the fit leaves that band or has too few points.
    pub fn fit(&self, mut center: [f64; 2], mut radius: f64) -> Option<([f64; 2], f64)> {
        for _ in 0..FIT_ITERATIONS {
            let mut edges: Vec<(f64, [f64; 2])> = directions()
                .map(|(cos, sin)| {
                    let mut best = (f64::NEG_INFINITY, center);
                    for step in 0..FIT_STEPS {
                        let t = step as f64 / (FIT_STEPS - 1) as f64;
                        let r = radius * (1.0 - FIT_BAND + 2.0 * FIT_BAND * t);
                        let fall = self.outward_fall(center, r, cos, sin);
                        if fall > best.0 {
                            best = (fall, [center[0] + r * cos, center[1] + r * sin]);
                        }
                    }
                    best
                })
                .collect();
            let mut falls: Vec<f64> = edges.iter().map(|e| e.0).collect();
            falls.sort_by(f64::total_cmp);
            let keep_above = falls[(FIT_KEEP_QUANTILE * falls.len() as f64) as usize];
            edges.retain(|e| e.0 > keep_above);
            let points: Vec<[f64; 2]> = edges.into_iter().map(|e| e.1).collect();
            let (c, r) = fit_circle(&points)?;
            if !(0.7 * radius..=1.3 * radius).contains(&r) {
                return None;
            }
            (center, radius) = (c, r);
        }
        Some((center, radius))
    }

    /// How steeply the image goes from specimen to surround outward at distance `r` along
    /// direction (cos, sin): minus the radial gradient of a specimen-bright image.
    fn outward_fall(&self, center: [f64; 2], r: f64, cos: f64, sin: f64) -> f64 {
        let (x, y) = (center[0] + r * cos, center[1] + r * sin);
        let at = |grid: &[i16]| sample(grid, self.width, self.height, x, y);
        -self.sign * (at(&self.gx) * cos + at(&self.gy) * sin) / SOBEL_GAIN
    }
}

/// The (cos, sin) of the [`DIRECTIONS`] directions, computed once.
static UNIT_VECTORS: LazyLock<[(f64, f64); DIRECTIONS]> = LazyLock::new(|| {
    std::array::from_fn(|k| {
        let a = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
        (a.cos(), a.sin())
    })
});

fn directions() -> impl Iterator<Item = (f64, f64)> {
    UNIT_VECTORS.iter().copied()
}

/// Bilinear sample of a row-major `w` × `h` grid, border replicated.
fn sample(data: &[i16], w: i32, h: i32, x: f64, y: f64) -> f64 {
    if w == 0 || h == 0 {
        return 0.0;
    }
    let x = x.clamp(0.0, f64::from(w - 1));
    let y = y.clamp(0.0, f64::from(h - 1));
    let (x0, y0) = (x.floor() as i32, y.floor() as i32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - f64::from(x0), y - f64::from(y0));
    let at = |xi: i32, yi: i32| f64::from(data[(yi * w + xi) as usize]);
    let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
    let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// Least-squares (algebraic, Kåsa) circle through `points`: solves
/// `2·a·x + 2·b·y + c = x² + y²` with centre (a, b) and radius √(c + a² + b²).
fn fit_circle(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 8 {
        return None;
    }
    let rows = points.len();
    let a = nalgebra::DMatrix::from_fn(rows, 3, |i, j| match j {
        0 => 2.0 * points[i][0],
        1 => 2.0 * points[i][1],
        _ => 1.0,
    });
    let b = nalgebra::DVector::from_fn(rows, |i, _| points[i][0].powi(2) + points[i][1].powi(2));
    let solution = a.svd(true, true).solve(&b, 1e-9).ok()?;
    let (cx, cy, c) = (solution[0], solution[1], solution[2]);
    let r2 = c + cx * cx + cy * cy;
    (r2 > 1.0).then(|| ([cx, cy], r2.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC1, Point, Scalar};

    fn disk(center: Point, radius: i32, level: f64) -> Mat {
        let mut image =
            Mat::new_rows_cols_with_default(200, 240, CV_8UC1, Scalar::all(0.0)).unwrap();
        imgproc::circle(
            &mut image,
            center,
            radius,
            Scalar::all(level),
            -1,
            imgproc::LINE_AA,
            0,
        )
        .unwrap();
        image
    }

    #[test]
    fn the_yolk_edge_scores_higher_than_a_larger_circle_around_it() {
        let rim = RimImage::new(&disk(Point::new(120, 100), 40, 120.0), 1.5, false).unwrap();
        let on_edge = rim.score([120.0, 100.0], 40.0);
        let around = rim.score([125.0, 100.0], 52.0);
        assert!(on_edge.coverage > 0.95, "{on_edge:?}");
        assert!(
            on_edge.strength > 3.0 * around.strength,
            "{on_edge:?} vs {around:?}"
        );
    }

    #[test]
    fn the_fit_moves_an_offset_circle_onto_the_edge() {
        let rim = RimImage::new(&disk(Point::new(120, 100), 40, 120.0), 1.5, false).unwrap();
        let (c, r) = rim.fit([126.0, 95.0], 36.0).unwrap();
        assert!(
            (c[0] - 120.0).abs() < 0.5 && (c[1] - 100.0).abs() < 0.5,
            "{c:?}"
        );
        assert!((r - 40.0).abs() < 1.0, "{r}");
    }

    #[test]
    fn the_circle_fit_recovers_a_circle_from_exact_points() {
        let points: Vec<[f64; 2]> = (0..20)
            .map(|k| {
                let a = f64::from(k) * 0.3;
                [10.0 + 5.0 * a.cos(), -4.0 + 5.0 * a.sin()]
            })
            .collect();
        let (c, r) = fit_circle(&points).unwrap();
        assert!((c[0] - 10.0).abs() < 1e-6 && (c[1] + 4.0).abs() < 1e-6);
        assert!((r - 5.0).abs() < 1e-6);
    }
}
