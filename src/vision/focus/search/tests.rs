//! Unit tests of the focus searches (seed 000 III-B) on noisy analytic S(z) curves: the ternary
//! search as written and where it fails, the scan-and-parabola search's accuracy and image
//! count, peaks at the range ends, and the errors.

use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::convert::Infallible;

fn gaussian(z0: f64, w: f64) -> impl Fn(f64) -> f64 {
    move |z| 100.0 + 50.0 * (-(z - z0).powi(2) / (2.0 * w * w)).exp()
}

fn lorentzian(z0: f64, w: f64, p: i32) -> impl Fn(f64) -> f64 {
    move |z| 137.0 + 300.0 / (1.0 + ((z - z0) / w).powi(2)).powi(p)
}

/// A measurement of `f` with Gaussian noise of `sd` (Box-Muller).
fn noisy(
    f: impl Fn(f64) -> f64,
    sd: f64,
    rng: &mut ChaCha8Rng,
) -> impl FnMut(f64) -> Result<f64, Infallible> {
    move |z| {
        let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        Ok(f(z) + sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos())
    }
}

#[test]
fn ternary_follows_the_seed_and_counts_images() {
    let f = gaussian(123.0, 200.0);
    let r = ternary_search(-1000.0, 1000.0, 10.0, |z| Ok::<_, Infallible>(f(z))).unwrap();
    // 2000 · (2/3)^n ≤ 10 first at n = 14: 28 images, both ends moved off the range ends.
    assert_eq!(r.images, 28);
    assert_eq!(r.samples.len(), r.images);
    assert!((r.samples[0].0 - (-1000.0 / 3.0)).abs() < 1e-9);
    assert!((r.samples[1].0 - 1000.0 / 3.0).abs() < 1e-9);
    assert!(r.bracket_um[1] - r.bracket_um[0] <= 10.0);
    assert!((r.best_z_um - 123.0).abs() <= 10.0, "{r:?}");
    // The peak at the low end: l never moves, so S(l) costs one more image.
    let g = gaussian(-1000.0, 200.0);
    let r = ternary_search(-1000.0, 1000.0, 10.0, |z| Ok::<_, Infallible>(g(z))).unwrap();
    assert_eq!(r.images, 29);
    assert_eq!(r.best_z_um, -1000.0);
    // Nothing to narrow: only the two ends.
    let r = ternary_search(0.0, 5.0, 10.0, |z| Ok::<_, Infallible>(g(z))).unwrap();
    assert_eq!((r.images, r.best_z_um), (2, 0.0));
}

#[test]
fn ternary_loses_the_peak_where_the_curve_is_flat() {
    // A narrow peak far from the first thirds: S(m1) = S(m2) on the floor, so the seed's
    // rule keeps (l, m2) and drops the peak near h.
    let f = lorentzian(900.0, 30.0, 3);
    let flat = |z: f64| Ok::<_, Infallible>((f(z) * 100.0).round() / 100.0);
    let r = ternary_search(-1000.0, 1000.0, 10.0, flat).unwrap();
    assert!((r.best_z_um - 900.0).abs() > 100.0, "{r:?}");
    let r = scan_parabola_search(-1000.0, 1000.0, &ScanParabola::default(), flat).unwrap();
    assert!((r.best_z_um - 900.0).abs() <= 10.0, "{r:?}");
}

fn worst_error(
    f: impl Fn(f64, &mut ChaCha8Rng) -> (f64, FocusSearch),
    trials: usize,
) -> (f64, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut err, mut images) = (0.0f64, 0);
    for _ in 0..trials {
        let (z0, r) = f(rng.random_range(-1000.0..=1000.0), &mut rng);
        err = err.max((r.best_z_um - z0).abs());
        images = images.max(r.images);
    }
    (err, images)
}

#[test]
fn scan_parabola_finds_noisy_analytic_peaks_with_few_images() {
    let s = ScanParabola::default();
    let cases = [
        ("gaussian w 60", 60.0, None, 0.2),
        ("lorentzian w 40", 40.0, Some(1), 0.3),
        ("lorentzian³ w 60", 60.0, Some(3), 0.2),
    ];
    for (name, w, power, sd) in cases {
        let (err, images) = worst_error(
            |z0, rng| {
                let mut rng = ChaCha8Rng::seed_from_u64(rng.random());
                let r = match power {
                    None => {
                        let m = noisy(gaussian(z0, w), sd, &mut rng);
                        scan_parabola_search(-1000.0, 1000.0, &s, m)
                    }
                    Some(p) => {
                        let m = noisy(lorentzian(z0, w, p), sd, &mut rng);
                        scan_parabola_search(-1000.0, 1000.0, &s, m)
                    }
                };
                (z0, r.unwrap())
            },
            200,
        );
        assert!(
            err <= 10.0 && images <= 12,
            "{name}: worst error {err} µm, {images} images"
        );
    }
}

#[test]
fn scan_parabola_handles_a_peak_at_or_beyond_the_range_end() {
    let s = ScanParabola::default();
    for (z0, expect) in [
        (1000.0, 1000.0),
        (-1000.0, -1000.0),
        (1100.0, 1000.0),
        (-985.0, -985.0),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = scan_parabola_search(
            -1000.0,
            1000.0,
            &s,
            noisy(lorentzian(z0, 60.0, 3), 0.2, &mut rng),
        )
        .unwrap();
        assert!((r.best_z_um - expect).abs() <= 10.0, "peak at {z0}: {r:?}");
        assert!(r.images <= 12 && r.samples.iter().all(|p| (-1000.0..=1000.0).contains(&p.0)));
    }
}

#[test]
fn errors_name_the_cause() {
    let s = ScanParabola::default();
    let ok = |_: f64| Ok::<_, Infallible>(1.0);
    assert!(matches!(
        ternary_search(1.0, 0.0, 1.0, ok),
        Err(SearchError::InvalidParams(_))
    ));
    assert!(matches!(
        ternary_search(0.0, 1.0, 0.0, ok),
        Err(SearchError::InvalidParams(_))
    ));
    let few = ScanParabola {
        scan_points: 2,
        ..s
    };
    assert!(matches!(
        scan_parabola_search(0.0, 1.0, &few, ok),
        Err(SearchError::InvalidParams(_))
    ));
    let nan = |_: f64| Ok::<_, Infallible>(f64::NAN);
    assert!(matches!(
        scan_parabola_search(0.0, 1.0, &s, nan),
        Err(SearchError::NotFinite { .. })
    ));
    let fail = |z: f64| if z > 0.5 { Err("grab failed") } else { Ok(1.0) };
    let e = ternary_search(0.0, 1.0, 0.1, fail).unwrap_err();
    assert!(
        matches!(
            e,
            SearchError::Measure {
                source: "grab failed",
                ..
            }
        ),
        "{e}"
    );
}
