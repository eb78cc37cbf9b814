//! Run metrics of seed 001 eq. 12–15 (R_suc = N_suc/N_total, R_sur = N_sur/N_suc,
//! T_suc = T_total/N_suc, T_sur = T_total/N_sur), grouped like Table 3 (cumulative after each
//! row of the layout), and the Fig. 8 series (cumulative successes and time vs samples).

use crate::store::{Attempt, Outcome};

/// One line of seed 001 Table 3, cumulative up to `n_total` samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsRow {
    /// Samples handled so far (N_total).
    pub n_total: usize,
    /// Rig time so far, s (T_total).
    pub t_total_s: f64,
    /// Successful injections (N_suc).
    pub n_suc: usize,
    /// Eq. 12: N_suc / N_total.
    pub r_suc: f64,
    /// Eq. 14: T_total / N_suc, s (infinite with no success).
    pub t_suc_s: f64,
    /// Survivors the next day (N_sur), on the last line once entered.
    pub n_sur: Option<u32>,
    /// Eq. 13: N_sur / N_suc.
    pub r_sur: Option<f64>,
    /// Eq. 15: T_total / N_sur, s.
    pub t_sur_s: Option<f64>,
}

impl MetricsRow {
    fn new(n_total: usize, t_total_s: f64, n_suc: usize, n_sur: Option<u32>) -> Self {
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::INFINITY };
        Self {
            n_total,
            t_total_s,
            n_suc,
            r_suc: if n_total > 0 {
                n_suc as f64 / n_total as f64
            } else {
                0.0
            },
            t_suc_s: ratio(t_total_s, n_suc as f64),
            n_sur,
            r_sur: n_sur.map(|s| ratio(f64::from(s), n_suc as f64)),
            t_sur_s: n_sur.map(|s| ratio(t_total_s, f64::from(s))),
        }
    }
}

/// Everything the data display and the export show of a run.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RunMetrics {
    /// Cumulative lines after every `group` samples, plus a last partial line (Table 3).
    pub rows: Vec<MetricsRow>,
    /// Fig. 8a: (samples, cumulative successes) after each sample.
    pub cumulative_successes: Vec<(usize, usize)>,
    /// Fig. 8b: (samples, cumulative rig time in s) after each sample.
    pub cumulative_time_s: Vec<(usize, f64)>,
    /// Grooves whose injection is uncertain (check by eye).
    pub uncertain: usize,
}

impl RunMetrics {
    /// The last cumulative line (the whole run so far).
    pub fn total(&self) -> Option<&MetricsRow> {
        self.rows.last()
    }
}

/// Metrics of `attempts` (serpentine order) in groups of `group` samples (seed 001: a row of
/// 11), with `n_sur` on the last line. Every attempt counts toward N_total and T_total; only
/// injections judged or confirmed successful count toward N_suc.
pub fn run_metrics(attempts: &[Attempt], group: usize, n_sur: Option<u32>) -> RunMetrics {
    let mut out = RunMetrics::default();
    let (mut t, mut suc) = (0.0, 0usize);
    let group = group.max(1);
    for (i, a) in attempts.iter().enumerate() {
        let n = i + 1;
        t += a.cycle_s;
        if a.outcome == Outcome::Injected && a.success == Some(true) {
            suc += 1;
        }
        if a.outcome == Outcome::Uncertain {
            out.uncertain += 1;
        }
        out.cumulative_successes.push((n, suc));
        out.cumulative_time_s.push((n, t));
        if n % group == 0 || n == attempts.len() {
            out.rows.push(MetricsRow::new(n, t, suc, None));
        }
    }
    if let Some(last) = out.rows.last_mut() {
        *last = MetricsRow::new(last.n_total, last.t_total_s, last.n_suc, n_sur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attempt(success: bool, cycle_s: f64) -> Attempt {
        Attempt {
            seq: 0,
            m: 1,
            n: 1,
            kind: "embryo".into(),
            outcome: Outcome::Injected,
            target_px: None,
            detection: String::new(),
            image_path: None,
            stage_um: None,
            volume_nl: Some(2.0),
            success: Some(success),
            success_by: Some("auto".into()),
            tries: 1,
            cycle_s,
            detect_real_ms: None,
            note: String::new(),
        }
    }

    #[test]
    fn table_3_last_line_is_reproduced() {
        // Seed 001 Table 3: 88 samples, 1124.42 s, 81 successes, 76 survivors.
        let per = 1124.42 / 88.0;
        let attempts: Vec<Attempt> = (0..88).map(|i| attempt(i >= 7, per)).collect();
        let m = run_metrics(&attempts, 11, Some(76));
        assert_eq!(m.rows.len(), 8);
        let last = m.total().unwrap();
        assert_eq!((last.n_total, last.n_suc), (88, 81));
        assert!((last.r_suc * 100.0 - 92.05).abs() < 0.01);
        assert!((last.t_suc_s - 13.88).abs() < 0.01);
        assert!((last.r_sur.unwrap() * 100.0 - 93.83).abs() < 0.01);
        assert!((last.t_sur_s.unwrap() - 14.79).abs() < 0.01);
        assert_eq!(m.rows[0].n_total, 11);
        assert_eq!(m.rows[0].n_sur, None);
        assert_eq!(m.cumulative_successes[87], (88, 81));
    }
}
