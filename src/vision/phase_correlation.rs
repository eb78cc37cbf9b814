//! Image sizes at which OpenCV 4.6's `phaseCorrelate` has no half-pixel bias (issue 12's
//! stitching, eq. 5; issue 5's visual calibration).
//!
//! `phaseCorrelate` pads both images to the optimal DFT size; where that size is odd it reports
//! 0.5 px of shift along that axis between two identical images. Measured on 2026-12-25: images
//! 221, 222, 608 and 612 px wide (padded to 225 and 625) give 0.5 px; 216, 250, 301 and 320 px
//! wide give 0. A stitching chain of 24 pairs drifted by 100 µm from it, and a 2448 px camera
//! frame shrunk by 4 for calibration (612 px) was off by 2 px.

/// The largest size up to `n` that is even and its own optimal DFT size, so no padding is added
/// and none of it is odd; `n` when there is none above 2.
pub fn unbiased_size(n: i32) -> opencv::Result<i32> {
    let mut m = n;
    while m > 2 {
        if m % 2 == 0 && opencv::core::get_optimal_dft_size(m)? == m {
            return Ok(m);
        }
        m -= 1;
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_even_optimal_and_as_large_as_allowed() {
        assert_eq!(unbiased_size(221).unwrap(), 216);
        assert_eq!(unbiased_size(612).unwrap(), 600);
        assert_eq!(unbiased_size(250).unwrap(), 250);
        assert_eq!(unbiased_size(320).unwrap(), 320);
        assert_eq!(unbiased_size(2).unwrap(), 2);
    }
}
