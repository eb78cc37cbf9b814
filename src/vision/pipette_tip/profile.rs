//! The end of a blurred, tapered glass bar along its axis (seed 000 III-D's "tip", located to
//! a fraction of a pixel): the darkness summed across the axis grows linearly from the tip's
//! end `t0` (the glass widens), blurred by a Gaussian of σ:
//! `f(t) = c + a·Φ(z) + b·((t − t0)·Φ(z) + σ·φ(z))`, `z = (t − t0)/σ`. For each σ of a ladder
//! and `t0` on a grid, `a, b, c` are a linear least-squares fit; the best `t0` is refined by a
//! parabola through its neighbours' residuals. The half-maximum of the profile would put a
//! blurred tip inwards by about 0.18·σ² px on this taper; the model does not.

/// Standard normal density.
fn pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Standard normal distribution function (Abramowitz and Stegun 7.1.26 for erf, |error| below
/// 1.5·10⁻⁷).
fn cdf(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-x * x).exp();
    if z >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// Residual sum of squares of the best `c + a·g1 + b·g2` fit to `f`.
fn linear_fit(f: &[f64], g1: &[f64], g2: &[f64]) -> Option<(f64, [f64; 3])> {
    let n = f.len() as f64;
    let (mut s1, mut s2, mut s11, mut s12, mut s22) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut sf, mut s1f, mut s2f, mut sff) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..f.len() {
        let (a, b, y) = (g1[i], g2[i], f[i]);
        s1 += a;
        s2 += b;
        s11 += a * a;
        s12 += a * b;
        s22 += b * b;
        sf += y;
        s1f += a * y;
        s2f += b * y;
        sff += y * y;
    }
    let m = nalgebra::Matrix3::new(n, s1, s2, s1, s11, s12, s2, s12, s22);
    let rhs = nalgebra::Vector3::new(sf, s1f, s2f);
    let p = m.lu().solve(&rhs)?;
    let rss = sff - p.dot(&rhs);
    Some((rss, [p[0], p[1], p[2]]))
}

/// The fitted end of the bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct EndFit {
    /// Where the glass ends, in the samples' `t`.
    pub t0: f64,
    /// The blur σ, in the samples' units.
    pub sigma: f64,
    /// Darkness step at the end (`a`).
    pub step: f64,
}

/// Fits the blurred end of a tapered bar to `samples` (`t` increasing into the glass,
/// darkness summed across the axis), searching `t0` within `t_range` at `step` and σ over
/// `sigmas`. `None` when the fit finds no end darker than the background beyond it.
pub(super) fn fit_end(
    samples: &[(f64, f64)],
    t_range: [f64; 2],
    step: f64,
    sigmas: &[f64],
) -> Option<EndFit> {
    if samples.len() < 8 {
        return None;
    }
    let f: Vec<f64> = samples.iter().map(|s| s.1).collect();
    let mut g1 = vec![0.0; f.len()];
    let mut g2 = vec![0.0; f.len()];
    let mut score = |t0: f64, sigma: f64| -> Option<(f64, [f64; 3])> {
        for (i, (t, _)) in samples.iter().enumerate() {
            let z = (t - t0) / sigma;
            let c = cdf(z);
            g1[i] = c;
            g2[i] = (t - t0) * c + sigma * pdf(z);
        }
        linear_fit(&f, &g1, &g2)
    };
    let n = ((t_range[1] - t_range[0]) / step).ceil() as usize + 1;
    let mut best: Option<(f64, usize, f64, f64)> = None;
    for &sigma in sigmas {
        for i in 0..n {
            let t0 = t_range[0] + step * i as f64;
            let Some((rss, p)) = score(t0, sigma) else {
                continue;
            };
            if p[1] + p[2] * sigma > 0.0 && best.is_none_or(|b| rss < b.0) {
                best = Some((rss, i, sigma, p[1]));
            }
        }
    }
    let (rss, i, sigma, a) = best?;
    let t0 = t_range[0] + step * i as f64;
    let mut t_best = t0;
    if i > 0 && i + 1 < n {
        let lo = score(t0 - step, sigma).map(|r| r.0);
        let hi = score(t0 + step, sigma).map(|r| r.0);
        if let (Some(lo), Some(hi)) = (lo, hi) {
            let curv = lo - 2.0 * rss + hi;
            if curv > 0.0 {
                t_best = t0 + 0.5 * step * (lo - hi) / curv;
            }
        }
    }
    Some(EndFit {
        t0: t_best,
        sigma,
        step: a,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_distribution_function_is_right_to_a_millionth() {
        assert!((cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((cdf(1.0) - 0.841_344_746).abs() < 1e-6);
        assert!((cdf(-2.0) - 0.022_750_132).abs() < 1e-6);
    }

    #[test]
    fn a_blurred_taper_s_end_is_found_where_it_is_not_at_its_half_maximum() {
        let (t0, sigma, a, b) = (3.3, 6.0, 40.0, 9.0);
        let samples: Vec<(f64, f64)> = (-40..60)
            .map(|i| {
                let t = f64::from(i);
                let z = (t - t0) / sigma;
                (
                    t,
                    2.0 + a * cdf(z) + b * ((t - t0) * cdf(z) + sigma * pdf(z)),
                )
            })
            .collect();
        // A fine σ ladder: the ladder's step biases t0 (with 10 % steps the nearest σ, 5.7,
        // puts it 0.5 px short here), and this test is about the model, not the ladder.
        let sigmas: Vec<f64> = (0..120).map(|k| 0.7 * 1.02f64.powi(k)).collect();
        let fit = fit_end(&samples, [-20.0, 20.0], 0.5, &sigmas).unwrap();
        assert!((fit.t0 - t0).abs() < 0.3, "{fit:?}");
    }
}
