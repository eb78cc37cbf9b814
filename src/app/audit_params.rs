//! Every change the operator makes to the parameters in force (region 2 of seed 001 Fig. 3a and
//! the recognition parameters) becomes an audit row, from one place: once per frame, when no
//! value is being dragged or typed, the parameters are compared with those last recorded and
//! each field that differs is recorded with its old and new value, by the user logged in.
//! Changes made while nobody is logged in, and the values read from the rig and the journal
//! when the rig connects, are taken as the baseline; values that follow from an audited event
//! (the points after Teach B, the recognition scale after a calibration) are recorded too, as
//! the parameters in force changed.
//! The rows are written on a worker thread; a journal that refuses one says so in the running
//! status.

use super::main_window::{Background, MicroinjectApp};
use super::parameters::Parameters;
use crate::store::{AuditEvent, AuditKind};
use crate::vision::zebrafish::YolkParams;

/// The parameters as last recorded in the audit trail.
#[derive(Default)]
pub struct ParameterAudit {
    recorded: Option<(Parameters, YolkParams)>,
}

impl ParameterAudit {
    /// The rows for what changed from the values last recorded to `now`, by `who`; `now`
    /// becomes the values last recorded.
    pub fn changes(&mut self, who: &str, now: (&Parameters, &YolkParams)) -> Vec<AuditEvent> {
        let Some((p0, y0)) = self.recorded.replace((now.0.clone(), now.1.clone())) else {
            return Vec::new();
        };
        let (p1, y1) = now;
        let fields = [
            AuditEvent::parameter(
                who,
                "stage jog step, µm",
                &p0.stage_step_um,
                &p1.stage_step_um,
            ),
            AuditEvent::parameter(
                who,
                "needle jog step, µm",
                &p0.needle_step_um,
                &p1.needle_step_um,
            ),
            AuditEvent::parameter(
                who,
                "injection point B, µm",
                &p0.points.injection_point_um,
                &p1.points.injection_point_um,
            ),
            AuditEvent::parameter(
                who,
                "standby point A, µm",
                &p0.points.standby_point_um,
                &p1.points.standby_point_um,
            ),
            AuditEvent::parameter(
                who,
                "injector volume, nL",
                &p0.injector.volume_nl,
                &p1.injector.volume_nl,
            ),
            AuditEvent::parameter(
                who,
                "injector rate, nL/s",
                &p0.injector.rate_nl_per_s,
                &p1.injector.rate_nl_per_s,
            ),
            AuditEvent::parameter(who, "focus, µm", &p0.focus_um, &p1.focus_um),
            AuditEvent::parameter(who, "illumination", &p0.illumination, &p1.illumination),
        ];
        let mut events: Vec<AuditEvent> = fields.into_iter().flatten().collect();
        events.extend(recognition_changes(who, &y0, y1));
        events
    }

    /// Take `now` as the values last recorded, without a row (nobody logged in).
    pub fn baseline(&mut self, now: (&Parameters, &YolkParams)) {
        self.recorded = Some((now.0.clone(), now.1.clone()));
    }
}

/// One row per recognition parameter that differs (the fields of its TOML file, values as
/// written there); one row for the whole set should they not form a TOML table.
fn recognition_changes(who: &str, old: &YolkParams, new: &YolkParams) -> Vec<AuditEvent> {
    if old == new {
        return Vec::new();
    }
    let (Ok(before), Ok(after)) = (toml::Table::try_from(old), toml::Table::try_from(new)) else {
        return AuditEvent::parameter(who, "recognition parameters", old, new)
            .into_iter()
            .collect();
    };
    after
        .iter()
        .filter(|(key, value)| before.get(*key) != Some(*value))
        .map(|(key, value)| {
            let mut event =
                AuditEvent::new(who, AuditKind::Parameter, format!("recognition {key}"))
                    .new_value(value.to_string());
            event.old = before.get(key).map(ToString::to_string);
            event
        })
        .collect()
}

impl MicroinjectApp {
    /// Record the parameter changes of this frame, once the operator has let go of the value.
    pub(super) fn audit_parameters(&mut self, ctx: &egui::Context) {
        let settled = ctx.input(|i| !i.pointer.any_down()) && ctx.memory(|m| m.focused().is_none());
        if !settled {
            return;
        }
        let now = (&self.params, &self.vision_params.params);
        let Some(who) = self.session.as_ref().map(|s| s.user.clone()) else {
            self.parameter_audit.baseline(now);
            return;
        };
        for event in self.parameter_audit.changes(&who, now) {
            self.record_audit(event);
        }
    }

    /// Write `event` to the journal on a worker thread; a refusal shows in the running status.
    pub(super) fn record_audit(&self, event: AuditEvent) {
        let (journal, tx) = (self.journal_path.clone(), self.background.0.clone());
        std::thread::spawn(move || {
            if let Err(e) = crate::store::audit::record_in(&journal, &event) {
                let words = format!("audit row not written ({} {}): {e}", event.kind, event.what);
                let _ = tx.send(Background::Note(Err(words)));
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::InjectorSettings;
    use crate::workflow::InjectionPoints;

    #[test]
    fn each_changed_field_is_one_row_with_old_and_new() {
        let points = InjectionPoints::from_injection_point([100.0, 200.0, 300.0]);
        let injector = InjectorSettings {
            volume_nl: 4.6,
            rate_nl_per_s: 46.0,
        };
        let mut p = Parameters::new(points, injector);
        let mut y = YolkParams::default();
        let mut audit = ParameterAudit::default();
        audit.baseline((&p, &y));
        assert!(audit.changes("ann", (&p, &y)).is_empty());
        p.injector.volume_nl = 9.2;
        y.um_per_px = 3.0;
        let rows = audit.changes("ann", (&p, &y));
        let what: Vec<_> = rows.iter().map(|r| r.what.as_str()).collect();
        assert_eq!(what, ["injector volume, nL", "recognition um_per_px"]);
        assert_eq!(rows[0].old.as_deref(), Some("4.6"));
        assert_eq!(rows[0].new.as_deref(), Some("9.2"));
        assert_eq!(rows[1].new.as_deref(), Some("3.0"));
        assert!(audit.changes("ann", (&p, &y)).is_empty());
    }
}
