//! The focus score of seed 000 III-B eq. 4: the sample variance of the 8-neighbour Laplacian.

use crate::vision::error::{CvContext, VisionError};
use opencv::core::{self, Mat, Point, Scalar};
use opencv::imgproc;
use opencv::prelude::*;

const OP: &str = "focus score (seed 000 eq. 4)";

/// The 8-neighbourhood kernel K of seed 000 eq. 4.
const KERNEL: [f64; 9] = [-1.0, -1.0, -1.0, -1.0, 8.0, -1.0, -1.0, -1.0, -1.0];

/// The focus score S of seed 000 III-B: the image in gray (converted from BGR if needed),
/// convolved in f64 with the 8-neighbour kernel K of eq. 4 with symmetric padding (MATLAB
/// "symmetric", which repeats the edge pixel, is OpenCV's `BORDER_REFLECT`, `fedcba|abcdefgh`),
/// then the sample variance `S = Σ(Lᵢ − L̄)² / (N − 1)` over all N pixels. K is symmetric, so
/// `filter2D`'s correlation equals the convolution. OpenCV's `Laplacian` with ksize 1 is the
/// 4-neighbour kernel and is not used.
pub fn focus_score(image: &Mat) -> Result<f64, VisionError> {
    let mut converted = Mat::default();
    let gray = match (image.depth(), image.channels()) {
        (core::CV_8U, 1) => image,
        (core::CV_8U, 3) => {
            imgproc::cvt_color(image, &mut converted, imgproc::COLOR_BGR2GRAY, 0).op(OP)?;
            &converted
        }
        _ => {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: format!("expected 8-bit gray or BGR, got type {}", image.typ()),
            });
        }
    };
    let n = gray.total();
    if n < 2 {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!("needs at least 2 pixels, got {n}"),
        });
    }
    let kernel = Mat::new_rows_cols_with_data(3, 3, &KERNEL).op(OP)?;
    let mut lap = Mat::default();
    imgproc::filter_2d(
        gray,
        &mut lap,
        core::CV_64F,
        &kernel,
        Point::new(-1, -1),
        0.0,
        core::BORDER_REFLECT,
    )
    .op(OP)?;
    let mean = core::mean(&lap, &core::no_array()).op(OP)?[0];
    let mut centred = Mat::default();
    core::subtract(
        &lap,
        &Scalar::all(mean),
        &mut centred,
        &core::no_array(),
        -1,
    )
    .op(OP)?;
    let ss = centred.dot(&centred).op(OP)?;
    Ok(ss / (n as f64 - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Naive reference: explicit symmetric padding, nested loops, two-pass sample variance.
    fn reference(img: &[Vec<f64>], kernel: &[[f64; 3]; 3]) -> f64 {
        let (h, w) = (img.len() as i64, img[0].len() as i64);
        // MATLAB "symmetric": index -1 maps to 0, index n maps to n - 1.
        let sym = |i: i64, n: i64| {
            if i < 0 {
                -i - 1
            } else if i >= n {
                2 * n - i - 1
            } else {
                i
            }
        };
        let mut l = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for (dy, row) in kernel.iter().enumerate() {
                    for (dx, k) in row.iter().enumerate() {
                        let yy = sym(y + dy as i64 - 1, h) as usize;
                        let xx = sym(x + dx as i64 - 1, w) as usize;
                        s += k * img[yy][xx];
                    }
                }
                l.push(s);
            }
        }
        let mean = l.iter().sum::<f64>() / l.len() as f64;
        l.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (l.len() as f64 - 1.0)
    }

    fn random_image(seed: u64, w: usize, h: usize) -> (Mat, Vec<Vec<f64>>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let rows: Vec<Vec<u8>> = (0..h)
            .map(|_| (0..w).map(|_| rng.random::<u8>()).collect())
            .collect();
        let mat = Mat::from_slice_2d(&rows).unwrap();
        let f = rows
            .iter()
            .map(|r| r.iter().map(|&v| f64::from(v)).collect())
            .collect();
        (mat, f)
    }

    const EIGHT: [[f64; 3]; 3] = [[-1.0, -1.0, -1.0], [-1.0, 8.0, -1.0], [-1.0, -1.0, -1.0]];
    const FOUR: [[f64; 3]; 3] = [[0.0, -1.0, 0.0], [-1.0, 4.0, -1.0], [0.0, -1.0, 0.0]];

    #[test]
    fn matches_the_naive_reference_with_symmetric_padding() {
        let (mat, f) = random_image(7, 13, 9);
        let s = focus_score(&mat).unwrap();
        let r = reference(&f, &EIGHT);
        assert!(((s - r) / r).abs() < 1e-9, "{s} vs {r}");
        assert!(((s - reference(&f, &FOUR)) / r).abs() > 0.05);
    }

    #[test]
    fn bgr_is_scored_in_gray_and_blur_lowers_the_score() {
        let (gray, _) = random_image(8, 64, 48);
        let mut bgr = Mat::default();
        imgproc::cvt_color(&gray, &mut bgr, imgproc::COLOR_GRAY2BGR, 0).unwrap();
        let s = focus_score(&gray).unwrap();
        assert!((focus_score(&bgr).unwrap() - s).abs() < 1e-9 * s);
        let mut soft = Mat::default();
        let size = opencv::core::Size::new(0, 0);
        imgproc::gaussian_blur(&gray, &mut soft, size, 1.0, 1.0, core::BORDER_REFLECT).unwrap();
        assert!(focus_score(&soft).unwrap() < 0.2 * s);
    }

    #[test]
    fn rejects_float_and_single_pixel_images() {
        let f = Mat::new_rows_cols_with_default(4, 4, core::CV_32FC1, Scalar::all(0.0)).unwrap();
        assert!(matches!(
            focus_score(&f),
            Err(VisionError::InvalidImage { .. })
        ));
        let one = Mat::new_rows_cols_with_default(1, 1, core::CV_8UC1, Scalar::all(0.0)).unwrap();
        assert!(matches!(
            focus_score(&one),
            Err(VisionError::InvalidImage { .. })
        ));
    }
}
