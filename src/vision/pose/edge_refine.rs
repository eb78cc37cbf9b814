//! Sub-pixel marker corners from the marker's outer edges: along each side of the black square
//! the dark-to-bright step to the white paper is located to a fraction of a pixel on profiles
//! across the side, a line is fitted through those points, and the corners are where adjacent
//! lines meet. Unlike a corner window (OpenCV's `CORNER_REFINE_SUBPIX`), it never reaches the
//! marker's inner bits, so it stays accurate on markers only 20 px wide (the USB context cameras
//! of seed 000 III-A).

use nalgebra::{Matrix2, Point2, Vector2};

/// A gray image borrowed as rows of bytes.
pub struct GrayView<'a> {
    /// Pixels, row-major.
    pub data: &'a [u8],
    /// Width in px.
    pub width: usize,
    /// Height in px.
    pub height: usize,
}

impl GrayView<'_> {
    /// Bilinear intensity at `p` (pixel centres at integer coordinates); `None` outside.
    fn at(&self, p: Vector2<f64>) -> Option<f64> {
        let (x0, y0) = (p.x.floor(), p.y.floor());
        if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= self.width as f64 || y0 + 1.0 >= self.height as f64 {
            return None;
        }
        let (fx, fy) = (p.x - x0, p.y - y0);
        let (x, y) = (x0 as usize, y0 as usize);
        let v = |xx: usize, yy: usize| f64::from(self.data[yy * self.width + xx]);
        let top = v(x, y) * (1.0 - fx) + v(x + 1, y) * fx;
        let bottom = v(x, y + 1) * (1.0 - fx) + v(x + 1, y + 1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}

/// Half length of the search across a side, px.
const SEARCH_PX: f64 = 2.5;
/// Step of the profile across a side, px.
const STEP_PX: f64 = 0.25;
/// Largest move of a corner from the detector's estimate, px; beyond it the estimate is kept.
const MAX_SHIFT_PX: f64 = 3.0;

/// Where, along `normal` through `p`, the intensity steps up (dark inside, bright outside): the
/// centroid of the rise around its steepest point (robust to blurred, flat-topped steps).
fn edge_along(img: &GrayView<'_>, p: Vector2<f64>, normal: Vector2<f64>) -> Option<Vector2<f64>> {
    let n = (2.0 * SEARCH_PX / STEP_PX) as usize;
    let profile: Vec<f64> = (0..=n)
        .map(|i| img.at(p + normal * (-SEARCH_PX + i as f64 * STEP_PX)))
        .collect::<Option<_>>()?;
    let diff: Vec<f64> = profile.windows(2).map(|w| w[1] - w[0]).collect();
    let (k, &best) = diff.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if best <= 2.0 || k == 0 || k + 1 == diff.len() {
        return None;
    }
    let keep = 0.05 * best;
    let lo = (0..=k)
        .rev()
        .take_while(|&i| diff[i] > keep)
        .last()
        .unwrap_or(k);
    let hi = (k..diff.len())
        .take_while(|&i| diff[i] > keep)
        .last()
        .unwrap_or(k);
    let (mut sum, mut weight) = (0.0, 0.0);
    for (i, &d) in diff.iter().enumerate().take(hi + 1).skip(lo) {
        sum += (i as f64 + 0.5) * d;
        weight += d;
    }
    let t = -SEARCH_PX + sum / weight * STEP_PX;
    Some(p + normal * t)
}

/// Total-least-squares line through `points`: a point on it and its unit direction.
fn fit_line(points: &[Vector2<f64>]) -> Option<(Vector2<f64>, Vector2<f64>)> {
    if points.len() < 4 {
        return None;
    }
    let mean = points.iter().sum::<Vector2<f64>>() / points.len() as f64;
    let mut cov = Matrix2::zeros();
    for p in points {
        let d = p - mean;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let i = if eig.eigenvalues[0] > eig.eigenvalues[1] {
        0
    } else {
        1
    };
    Some((mean, eig.eigenvectors.column(i).into()))
}

fn intersect(
    a: (Vector2<f64>, Vector2<f64>),
    b: (Vector2<f64>, Vector2<f64>),
) -> Option<Vector2<f64>> {
    let m = Matrix2::from_columns(&[a.1, -b.1]);
    let t = m.try_inverse()? * (b.0 - a.0);
    Some(a.0 + a.1 * t.x)
}

/// The four corners (OpenCV order) refined on the marker's outer edges; a corner whose sides
/// could not be fitted, or that would move more than 3 px, keeps its estimate.
pub fn refine_corners(img: &GrayView<'_>, corners: [Point2<f64>; 4]) -> [Point2<f64>; 4] {
    let centre = corners.iter().map(|p| p.coords).sum::<Vector2<f64>>() / 4.0;
    let lines: Vec<Option<(Vector2<f64>, Vector2<f64>)>> = (0..4)
        .map(|k| {
            let (a, b) = (corners[k].coords, corners[(k + 1) % 4].coords);
            let along = b - a;
            let length = along.norm();
            let mut normal = Vector2::new(-along.y, along.x) / length.max(1e-9);
            if normal.dot(&((a + b) / 2.0 - centre)) < 0.0 {
                normal = -normal;
            }
            let samples = (length / 1.5).floor().max(4.0) as usize;
            let points: Vec<Vector2<f64>> = (0..samples)
                .filter_map(|i| {
                    let s = 0.15 + 0.7 * (i as f64 + 0.5) / samples as f64;
                    edge_along(img, a + along * s, normal)
                })
                .collect();
            fit_line(&points)
        })
        .collect();
    std::array::from_fn(|k| {
        let before = lines[(k + 3) % 4];
        let after = lines[k];
        match before.zip(after).and_then(|(l0, l1)| intersect(l0, l1)) {
            Some(p) if (p - corners[k].coords).norm() <= MAX_SHIFT_PX => Point2::from(p),
            _ => corners[k],
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark square from (10.3, 12.7) to (30.3, 32.7) on white, each pixel its area coverage.
    fn square() -> Vec<u8> {
        let (x0, y0, x1, y1) = (10.3, 12.7, 30.3, 32.7);
        let cover =
            |a: f64, lo: f64, hi: f64| ((a + 0.5).min(hi) - (a - 0.5).max(lo)).clamp(0.0, 1.0);
        let mut data = vec![0u8; 48 * 48];
        for y in 0..48 {
            for x in 0..48 {
                let c = cover(x as f64, x0, x1) * cover(y as f64, y0, y1);
                data[y * 48 + x] = (230.0 - 200.0 * c).round() as u8;
            }
        }
        data
    }

    #[test]
    fn corners_of_an_antialiased_square_to_a_tenth_of_a_pixel() {
        let data = square();
        let img = GrayView {
            data: &data,
            width: 48,
            height: 48,
        };
        let truth = [[10.3, 12.7], [30.3, 12.7], [30.3, 32.7], [10.3, 32.7]]
            .map(|[x, y]| Point2::new(x, y));
        let rough = truth.map(|p| p + Vector2::new(0.9, -0.8));
        let refined = refine_corners(&img, rough);
        for k in 0..4 {
            assert!(
                (refined[k] - truth[k]).norm() < 0.1,
                "corner {k}: {} vs {}",
                refined[k],
                truth[k]
            );
        }
    }
}
