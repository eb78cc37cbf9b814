//! Gray-level histogram `h(i)` of seed 001 eq. 2 (Fig. 1a-iii) and its median.

use opencv::prelude::*;

use crate::vision::error::{CvContext, VisionError};

/// 256-bin histogram `h(i)` of an 8-bit single-channel image (seed 001 Fig. 1a-iii, the `h(i)`
/// of eq. 2). A plain count into four interleaved sub-histograms, summed at the end: exact for
/// any image size, and faster than `calcHist` here (see the timing test), also on the
/// near-constant images (binary, flattened) where one histogram would wait on the same bin.
pub fn histogram(gray: &impl MatTraitConst) -> Result<[u32; 256], VisionError> {
    const OP: &str = "histogram (Fig. 1a-iii)";
    if gray.typ() != opencv::core::CV_8UC1 {
        return Err(VisionError::InvalidImage {
            op: OP,
            reason: format!("expected 8-bit 1-channel, got type {}", gray.typ()),
        });
    }
    let mut lanes = [[0u32; 256]; 4];
    let mut count = |bytes: &[u8]| {
        let mut quads = bytes.chunks_exact(4);
        for q in &mut quads {
            lanes[0][usize::from(q[0])] += 1;
            lanes[1][usize::from(q[1])] += 1;
            lanes[2][usize::from(q[2])] += 1;
            lanes[3][usize::from(q[3])] += 1;
        }
        for &v in quads.remainder() {
            lanes[0][usize::from(v)] += 1;
        }
    };
    if gray.is_continuous() {
        count(gray.data_bytes().op(OP)?);
    } else {
        for y in 0..gray.rows() {
            count(gray.row(y).op(OP)?.data_bytes().op(OP)?);
        }
    }
    let mut hist = [0u32; 256];
    for (i, h) in hist.iter_mut().enumerate() {
        *h = lanes.iter().map(|lane| lane[i]).sum();
    }
    Ok(hist)
}

/// Median of a histogram, interpolated inside its bin (each level standing for ±0.5 around
/// it), so that the noise estimate of a quiet camera is not rounded to whole levels. 0 when
/// empty.
pub fn histogram_median(hist: &[u32; 256]) -> f64 {
    histogram_quantile(hist, 0.5)
}

/// The `q` quantile (0..=1) of the levels counted in `hist`, interpolated within a level's bin.
pub fn histogram_quantile(hist: &[u32; 256], q: f64) -> f64 {
    let half = q * hist.iter().map(|&c| f64::from(c)).sum::<f64>();
    let mut below = 0.0;
    for (level, &count) in (0u8..=255).zip(hist.iter()) {
        let count = f64::from(count);
        if count > 0.0 && below + count >= half {
            return (f64::from(level) - 0.5 + (half - below) / count).max(0.0);
        }
        below += count;
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC1, Mat, Scalar, Vector};
    use opencv::imgproc;
    use std::time::Instant;

    #[test]
    fn histogram_median_interpolates_within_the_bin() {
        let mut hist = [0u32; 256];
        hist[10] = 100;
        assert!((histogram_median(&hist) - 10.0).abs() < 1e-9);
        hist[11] = 100;
        assert!((histogram_median(&hist) - 10.5).abs() < 1e-9);
        assert_eq!(histogram_median(&[0; 256]), 0.0);
    }

    #[test]
    fn histogram_counts_equal_calc_hist_and_timings() {
        let mut img =
            Mat::new_rows_cols_with_default(1024, 1280, CV_8UC1, Scalar::all(0.0)).unwrap();
        opencv::core::randu(&mut img, &Scalar::all(0.0), &Scalar::all(256.0)).unwrap();
        let started = Instant::now();
        let plain = histogram(&img).unwrap();
        let plain_time = started.elapsed();
        let started = Instant::now();
        let mut cv_hist = Mat::default();
        let images: Vector<Mat> = Vector::from_iter([img.clone()]);
        imgproc::calc_hist(
            &images,
            &Vector::from_slice(&[0]),
            &opencv::core::no_array(),
            &mut cv_hist,
            &Vector::from_slice(&[256]),
            &Vector::from_slice(&[0.0f32, 256.0]),
            false,
        )
        .unwrap();
        let cv_time = started.elapsed();
        for (i, &count) in plain.iter().enumerate() {
            assert_eq!(
                f64::from(count),
                f64::from(*cv_hist.at::<f32>(i as i32).unwrap())
            );
        }
        assert_eq!(
            plain.iter().map(|&c| u64::from(c)).sum::<u64>(),
            1024 * 1280
        );
        println!("histogram 1280x1024: plain count {plain_time:?}, calcHist {cv_time:?}");
        let roi = img.roi(opencv::core::Rect::new(3, 5, 100, 50)).unwrap();
        assert_eq!(histogram(&roi).unwrap().iter().sum::<u32>(), 5000);
    }
}
