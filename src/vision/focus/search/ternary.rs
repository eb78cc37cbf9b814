//! The ternary search of seed 000 III-B along the optical axis for the z that maximizes the
//! focus score S(z), exactly as the seed writes it.

use super::{FocusSearch, Probe, SearchError, check_range};

/// The ternary search of seed 000 III-B, exactly as written: while `|h − l| > ε`, set
/// `m1 = l + (h − l)/3`, `m2 = h − (h − l)/3`, measure S(m1) and S(m2) (two images per
/// iteration, none reused: the thirds of one iteration never coincide with the next's), and set
/// `(l, h) ← (m1, h)` if `S(m1) < S(m2)`, else `(l, h) ← (l, m2)`; then return the argmax of S
/// over `{l, m1, m2, h}` (the last iteration's m1 and m2). Our reading: S is a function of z, so
/// S(l) and S(h) at the end reuse the value measured there when l or h is an earlier m1 or m2,
/// and only an original end of the range that was never measured costs an image. With
/// `|h − l| ≤ ε` from the start the candidates are {l, h}. Finds the peak within ε when S is
/// unimodal and each comparison is right; where S is flat (far from focus, at the noise floor)
/// a comparison is a coin toss and the bracket can lose the peak.
pub fn ternary_search<E>(
    l_um: f64,
    h_um: f64,
    eps_um: f64,
    measure: impl FnMut(f64) -> Result<f64, E>,
) -> Result<FocusSearch, SearchError<E>> {
    check_range(l_um, h_um, eps_um)?;
    let mut probe = Probe {
        measure,
        samples: Vec::new(),
    };
    let (mut l, mut h) = (l_um, h_um);
    let mut last = Vec::new();
    while (h - l).abs() > eps_um {
        let (m1, m2) = (l + (h - l) / 3.0, h - (h - l) / 3.0);
        if !(l < m1 && m1 < m2 && m2 < h) {
            break; // the interval cannot shrink further in f64
        }
        let (s1, s2) = (probe.at(m1)?, probe.at(m2)?);
        if s1 < s2 {
            l = m1;
        } else {
            h = m2;
        }
        last = vec![(m1, s1), (m2, s2)];
    }
    let sl = probe.at_or_known(l)?;
    let sh = probe.at_or_known(h)?;
    let candidates = [(l, sl)].into_iter().chain(last).chain([(h, sh)]);
    let best = candidates.fold((l, sl), |b, c| if c.1 > b.1 { c } else { b });
    Ok(probe.finish(best.0, [l, h]))
}
