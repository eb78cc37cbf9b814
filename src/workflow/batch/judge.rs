//! Whether an injection succeeded (seed 001 N_suc, eq. 12). The run judges each injection it
//! made by what it can see for itself; the operator's inspection afterwards replaces that
//! judgement in the journal ([`crate::store::Journal::set_success`]). The simulator's truth never
//! judges a run: a benchmark may score the run against it only after the run.

/// Judges the injection just confirmed at groove (m, n).
pub trait SuccessJudge: Send {
    /// `Some(true)` when it hit the target, `Some(false)` when it missed, `None` when only the
    /// operator can tell; with the word recorded as who judged (`auto`).
    fn judge(&mut self, check: &InjectionCheck) -> Option<bool>;
}

/// What the run knows of one injection when it is confirmed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectionCheck {
    /// Target C's offset from injection point B's pixel in the frame taken after centring, px.
    pub residual_px: f64,
    /// Radius of the recognised yolk in that frame, px.
    pub yolk_radius_px: f64,
    /// The injector confirmed the programmed volume.
    pub confirmed: bool,
}

/// The run's own judgement: the injector confirmed, and the recognised yolk centre sat on
/// injection point B within half its radius when the needle went down (the hit criterion the
/// recognition is measured by).
#[derive(Clone, Copy, Debug, Default)]
pub struct AutoJudge;

impl SuccessJudge for AutoJudge {
    fn judge(&mut self, check: &InjectionCheck) -> Option<bool> {
        Some(check.confirmed && check.residual_px <= check.yolk_radius_px / 2.0)
    }
}

/// The judge that leaves every injection for the operator's inspection.
#[derive(Clone, Copy, Debug, Default)]
pub struct OperatorConfirms;

impl SuccessJudge for OperatorConfirms {
    fn judge(&mut self, _check: &InjectionCheck) -> Option<bool> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_judge_needs_the_confirmation_and_the_target_on_b() {
        let on_b = InjectionCheck {
            residual_px: 3.0,
            yolk_radius_px: 40.0,
            confirmed: true,
        };
        assert_eq!(AutoJudge.judge(&on_b), Some(true));
        let off_b = InjectionCheck {
            residual_px: 25.0,
            ..on_b
        };
        assert_eq!(AutoJudge.judge(&off_b), Some(false));
        let unconfirmed = InjectionCheck {
            confirmed: false,
            ..on_b
        };
        assert_eq!(AutoJudge.judge(&unconfirmed), Some(false));
        assert_eq!(OperatorConfirms.judge(&on_b), None);
    }
}
