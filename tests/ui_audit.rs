//! The Audit window driven as a lab manager would (issue 13 item 4): a wrong then a right
//! password and a changed illumination land in the journal's audit trail; the Audit toggle in
//! the top bar opens the window, which reads the trail on a worker, and its filter narrows the
//! rows to the one asked for.

#[path = "common/app.rs"]
mod app_setup;

use app_setup::{PASSWORD, USER, harness, log_in, options, run_until, wait_connected};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use microinject::app::MicroinjectApp;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(30);

fn kinds(app: &MicroinjectApp) -> Vec<String> {
    let rows = &app.audit_window().rows;
    rows.iter().map(|r| r.kind.clone()).collect()
}

/// Press Refresh until the window's rows hold `kind` (rows are written on worker threads).
fn refresh_until(h: &mut Harness<'_, MicroinjectApp>, kind: &str) {
    let deadline = std::time::Instant::now() + WAIT;
    while !kinds(h.state()).iter().any(|k| k == kind) {
        assert!(
            std::time::Instant::now() < deadline,
            "no {kind} row: {:?}",
            kinds(h.state())
        );
        if !h.state().audit_window().busy() {
            h.get_by_label("Refresh").click();
        }
        std::thread::sleep(Duration::from_millis(20));
        h.run_steps(2);
    }
}

#[test]
fn the_audit_window_shows_logins_and_a_parameter_change_and_filters_them() {
    let dir = tempfile::tempdir().expect("temp dir");
    let options = options(dir.path());
    let mut h = harness(&options);
    wait_connected(&mut h);
    log_in(&mut h, USER, "not-the-password");
    assert!(h.state().session().is_none());
    log_in(&mut h, USER, PASSWORD);
    assert!(h.state().session().is_some());
    h.get_by_label("Illumination").click();
    h.run_steps(3);
    h.get_by_label("Dark background").click();
    h.run_steps(3);
    h.get_by_label("Audit").click();
    run_until(&mut h, "the audit window read the trail", WAIT, |a| {
        a.audit_window().open && !a.audit_window().busy()
    });
    refresh_until(&mut h, "parameter");
    let kinds = kinds(h.state());
    assert_eq!(kinds, ["login refused", "login", "parameter"], "{kinds:?}");
    let change = &h.state().audit_window().rows[2];
    assert_eq!(
        (change.who.as_str(), change.what.as_str()),
        (USER, "illumination")
    );
    assert_eq!(change.old.as_deref(), Some("BrightField"));
    assert_eq!(change.new.as_deref(), Some("DarkBackground"));
    let filter = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "Filter");
    filter.focus();
    filter.type_text("refused");
    h.run_steps(3);
    let shown: Vec<String> = h
        .state()
        .audit_window()
        .shown()
        .iter()
        .map(|r| r.kind.clone())
        .collect();
    assert_eq!(shown, ["login refused"]);
    assert!(h.query_by_label("1 of 3 events shown").is_some());
}
