//! The end of a blurred, tapered glass bar along its axis (seed 000 III-D's "tip", located to
//! a fraction of a pixel): the darkness summed across the axis rises from the tip's end `t0`
//! and grows as the glass widens, its widening slowing along the taper, all blurred by a
//! Gaussian of σ: with `u = t − t0`, `z = u/σ`,
//! `f(t) = c + a·Φ(z) + b·(u·Φ(z) + σ·φ(z)) + q·((u² + σ²)·Φ(z) + σ·u·φ(z))`
//! (a blurred step, ramp and quadratic ramp). For each σ of a ladder and `t0` on a grid,
//! `a, b, c, q` are a linear least-squares fit; the best `t0` is refined by a parabola through
//! its neighbours' residuals. The half-maximum of the profile would put a blurred tip inwards
//! by about 0.18·σ² px on this taper; without the quadratic term, the slowing taper of a
//! real pipette put the fit's end inwards by about 0.45·σ (measured on the simulated
//! stereoscope, `microinject bench tip`).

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

/// The three blurred terms of the model at `u = t − t0`: step `Φ(z)`, ramp `u·Φ(z) + σ·φ(z)`
/// and quadratic ramp `(u² + σ²)·Φ(z) + σ·u·φ(z)`, `z = u/σ`.
fn blurred_terms(u: f64, sigma: f64) -> [f64; 3] {
    let z = u / sigma;
    let (c, d) = (cdf(z), pdf(z));
    [
        c,
        u * c + sigma * d,
        (u * u + sigma * sigma) * c + sigma * u * d,
    ]
}

/// Residual sum of squares of the best `c + Σ pᵢ·gᵢ` fit to `f` over the terms of `basis`
/// that `used` keeps, and `[c, p…]` (0 for the terms left out: their rows of the normal
/// equations are the identity's).
fn linear_fit(f: &[f64], basis: &[[f64; 3]], used: [bool; 3]) -> Option<(f64, [f64; 4])> {
    let mut m = nalgebra::Matrix4::<f64>::zeros();
    let mut rhs = nalgebra::Vector4::<f64>::zeros();
    let mut sff = 0.0;
    for (g, &y) in basis.iter().zip(f) {
        let g = nalgebra::Vector4::new(
            1.0,
            if used[0] { g[0] } else { 0.0 },
            if used[1] { g[1] } else { 0.0 },
            if used[2] { g[2] } else { 0.0 },
        );
        m.ger(1.0, &g, &g, 1.0);
        rhs.axpy(y, &g, 1.0);
        sff += y * y;
    }
    for (j, _) in used.iter().enumerate().filter(|(_, u)| !**u) {
        m[(j + 1, j + 1)] = 1.0;
    }
    let p = m.lu().solve(&rhs)?;
    let rss = sff - p.dot(&rhs);
    Some((rss, [p[0], p[1], p[2], p[3]]))
}

/// The best fit with the glass's physics as constraints: the end is a step into darkness
/// (`a ≥ 0`) and the taper's widening slows (`q ≤ 0`); while a term's fit breaks its
/// constraint it is held at 0 and the rest refitted (the step first, then the quadratic term).
fn constrained_fit(f: &[f64], basis: &[[f64; 3]]) -> Option<(f64, [f64; 4])> {
    let mut used = [true; 3];
    loop {
        let fit = linear_fit(f, basis, used)?;
        let p = fit.1;
        let broken = [(0, p[1] < 0.0), (2, p[3] > 0.0)]
            .into_iter()
            .find(|&(j, breaks)| used[j] && breaks);
        match broken {
            Some((j, _)) => used[j] = false,
            None => return Some(fit),
        }
    }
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
    let mut basis = vec![[0.0; 3]; f.len()];
    let mut score = |t0: f64, sigma: f64| -> Option<(f64, [f64; 4])> {
        for (g, (t, _)) in basis.iter_mut().zip(samples) {
            *g = blurred_terms(t - t0, sigma);
        }
        constrained_fit(&f, &basis)
    };
    let n = ((t_range[1] - t_range[0]) / step).ceil() as usize + 1;
    let mut best: Option<(f64, usize, f64, f64)> = None;
    for &sigma in sigmas {
        for i in 0..n {
            let t0 = t_range[0] + step * i as f64;
            let Some((rss, p)) = score(t0, sigma) else {
                continue;
            };
            if p[1] + (p[2] + p[3] * sigma) * sigma > 0.0 && best.is_none_or(|b| rss < b.0) {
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

    /// The sharp profile `c + a·H(u) + b·u·H(u) + q·u²·H(u)` blurred by σ, sampled at `t`.
    fn blurred_taper(t0: f64, sigma: f64, [c, a, b, q]: [f64; 4]) -> Vec<(f64, f64)> {
        (-40..80)
            .map(|i| {
                let t = f64::from(i);
                let [step, ramp, quad] = blurred_terms(t - t0, sigma);
                (t, c + a * step + b * ramp + q * quad)
            })
            .collect()
    }

    /// A fine σ ladder: the ladder's step biases t0 (with 10 % steps the nearest σ, 5.7, puts
    /// it 0.5 px short at σ = 6), and these tests are about the model, not the ladder.
    fn fine_ladder() -> Vec<f64> {
        (0..175).map(|k| 0.7 * 1.02f64.powi(k)).collect()
    }

    #[test]
    fn a_blurred_taper_s_end_is_found_where_it_is_not_at_its_half_maximum() {
        let samples = blurred_taper(3.3, 6.0, [2.0, 40.0, 9.0, 0.0]);
        let fit = fit_end(&samples, [-20.0, 20.0], 0.25, &fine_ladder()).unwrap();
        assert!((fit.t0 - 3.3).abs() < 0.3, "{fit:?}");
    }

    #[test]
    fn a_slowing_taper_does_not_pull_a_blurred_end_inwards() {
        // The glass widens ever more slowly (q < 0); a step-and-ramp model fitted to this put
        // the end about 0.45·σ inwards.
        for sigma in [4.0, 10.0, 16.0] {
            let samples = blurred_taper(-2.0, sigma, [0.0, 30.0, 14.0, -0.08]);
            let fit = fit_end(&samples, [-25.0, 25.0], 0.25, &fine_ladder()).unwrap();
            assert!((fit.t0 + 2.0).abs() < 0.5, "σ {sigma}: {fit:?}");
            assert!(
                (fit.sigma - sigma).abs() < 0.1 * sigma,
                "σ {sigma}: {fit:?}"
            );
        }
    }

    #[test]
    fn the_end_is_never_a_step_out_of_darkness() {
        // Noise on a sharp end: free of constraints, a wide blur with a negative step and a
        // steep ramp fitted a noisy profile better and put the end 15 px outwards.
        let mut samples = blurred_taper(0.0, 1.0, [0.0, 200.0, 18.0, -0.02]);
        for (i, s) in samples.iter_mut().enumerate() {
            s.1 += [25.0, -30.0, 10.0, -5.0, 35.0, -20.0, 0.0][i % 7];
        }
        let fit = fit_end(&samples, [-25.0, 25.0], 0.25, &fine_ladder()).unwrap();
        assert!(fit.step >= 0.0, "{fit:?}");
        assert!(fit.t0.abs() < 1.5, "{fit:?}");
    }
}
