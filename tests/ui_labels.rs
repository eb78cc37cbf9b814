//! "Label yolks" in the picture list (issue 11), driven as a biologist would: pictures drawn
//! with OpenCV in the picture folder, one already labelled; click the yolk centre in the large
//! view and drag out the radius, Save; "No yolk to inject" with a reason; the detector's verdict
//! against the label; a labels file with a bad line is reported and not overwritten.

#[path = "common/app.rs"]
mod app_setup;

use app_setup::{harness, options, run_until, save, wait_connected};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use microinject::app::MicroinjectApp;
use microinject::app::image_display::ViewSource;
use microinject::app::yolk_labels::LabelsState;
use microinject::replay::labels::read_labels;
use microinject::replay::report::Verdict;
use opencv::core::{CV_8UC3, Mat, Point, Scalar};
use opencv::imgproc::{LINE_AA, circle};
use std::path::Path;
use std::time::Duration;

const WAIT: Duration = Duration::from_secs(30);

/// A 268 × 224 picture: light background, chorion ring and a dark-rimmed yolk disc of radius
/// 35 px centred at `(x, y)`.
fn embryo_picture(path: &Path, x: i32, y: i32) {
    let mut image = Mat::new_rows_cols_with_default(224, 268, CV_8UC3, Scalar::all(175.0)).unwrap();
    let at = Point::new(x, y);
    circle(&mut image, at, 63, Scalar::all(120.0), 2, LINE_AA, 0).unwrap();
    circle(&mut image, at, 35, Scalar::all(115.0), -1, LINE_AA, 0).unwrap();
    circle(&mut image, at, 33, Scalar::all(55.0), 4, LINE_AA, 0).unwrap();
    assert!(opencv::imgcodecs::imwrite_def(path, &image).unwrap());
}

fn labels_read(app: &MicroinjectApp) -> bool {
    matches!(app.pictures().labelling.state, LabelsState::Read(_))
}

fn show(h: &mut Harness<'_, MicroinjectApp>, row: &str, picture: &Path) {
    h.get_by_label(row).click();
    run_until(h, "the picture shown", WAIT, |a| {
        a.view_source() == &ViewSource::Picture(picture.to_path_buf())
    });
}

fn is_enabled(h: &Harness<'_, MicroinjectApp>, label: &str) -> bool {
    !h.get_by_label(label).accesskit_node().is_disabled()
}

#[test]
fn label_yolks_by_click_and_drag_or_no_yolk_and_save_to_labels_jsonl() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    let folder = opts.picture_folder.clone();
    std::fs::create_dir_all(&folder).unwrap();
    let (a, b) = (folder.join("20hpf_a.png"), folder.join("30hpf_b.png"));
    embryo_picture(&a, 120, 100);
    embryo_picture(&b, 150, 120);
    let labels_file = folder.join("labels.jsonl");
    let b_line = r#"{"file": "30hpf_b.png", "hpf": 30, "yolk": {"center_px": [150.0, 120.0], "radius_px": 35.0}, "note": "kept"}"#;
    std::fs::write(&labels_file, format!("{b_line}\n")).unwrap();

    let mut h = harness(&opts);
    wait_connected(&mut h);
    run_until(&mut h, "the labels file read", WAIT, labels_read);
    assert!(
        h.query_by_label("30hpf_b.png  [yolk]").is_some(),
        "b is marked labelled"
    );
    assert!(h.query_by_label("1 of 2 labelled").is_some());

    show(&mut h, "20hpf_a.png", &a);
    h.get_by_label("Label yolks").click();
    h.run_steps(3);
    assert!(!is_enabled(&h, "Save label"), "nothing set yet");

    // Press on the yolk centre, drag out to its rim (36 px to the right), release.
    let view = h
        .state()
        .image_display()
        .view()
        .expect("the picture is drawn");
    let centre = view.screen_from_image_px([120.0, 100.0]);
    let rim = view.screen_from_image_px([156.0, 100.0]);
    h.drag_at(centre);
    h.run_steps(2);
    h.hover_at(centre + (rim - centre) * 0.5);
    h.run_steps(2);
    h.hover_at(rim);
    h.run_steps(2);
    h.drop_at(rim);
    h.run_steps(3);
    let draft = h.state().pictures().labelling.draft.clone().unwrap();
    let yolk = draft.yolk.expect("a circle was dragged out");
    assert!(
        (yolk.center_px[0] - 120.0).abs() <= 0.1 && (yolk.center_px[1] - 100.0).abs() <= 0.1,
        "centre in image px at the view's scale {}: {:?}",
        view.scale,
        yolk.center_px
    );
    assert!((yolk.radius_px - 36.0).abs() <= 0.1, "{}", yolk.radius_px);

    h.get_by_label("Save label").click();
    run_until(&mut h, "a's label saved", WAIT, |app| {
        app.pictures().labelling.mark(&a).is_some() && !app.pictures().labelling.saving
    });
    let text = std::fs::read_to_string(&labels_file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert_eq!(lines[1], b_line, "b's line is kept as written");
    let saved = read_labels(&labels_file).unwrap();
    let a_label = saved.get("20hpf_a.png").unwrap();
    assert_eq!(a_label.yolk, Some(yolk));
    assert!(h.query_by_label("20hpf_a.png  [yolk]").is_some());

    // The detector's circle with the label: hit or miss.
    h.get_by_label("Visual recognition").click();
    run_until(&mut h, "the recognition result", WAIT, |app| {
        app.image_display().overlay.is_some()
    });
    let app = h.state();
    let verdict = app
        .pictures()
        .labelling
        .verdict(&a, app.image_display().overlay.as_ref())
        .expect("a label and the detector's marks");
    println!("detector on the drawn picture: {}", verdict.words());
    assert!(
        matches!(verdict, Verdict::Hit { .. }),
        "the drawn yolk is found: {verdict:?}"
    );
    save(&mut h, "label-yolks.png");

    // b: no yolk to inject, with a reason; its hpf and note stay.
    show(&mut h, "30hpf_b.png  [yolk]", &b);
    h.get_by_label("No yolk to inject").click();
    h.run_steps(2);
    assert!(!is_enabled(&h, "Save label"), "a reason is needed");
    let reason = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "No yolk, because");
    reason.focus();
    reason.type_text("dead, coagulated");
    h.run_steps(2);
    h.get_by_label("Save label").click();
    run_until(&mut h, "b's no-yolk label saved", WAIT, |app| {
        app.pictures().labelling.mark(&b) == Some("no yolk")
    });
    let saved = read_labels(&labels_file).unwrap();
    let b_label = saved.get("30hpf_b.png").unwrap();
    assert_eq!(b_label.yolk, None);
    assert_eq!(b_label.reason.as_deref(), Some("dead, coagulated"));
    assert_eq!(
        (b_label.hpf, b_label.note.as_deref()),
        (Some(30.0), Some("kept"))
    );
    assert_eq!(saved.get("20hpf_a.png").unwrap().yolk, Some(yolk));

    // A bad line: reported, Save refused, the file untouched.
    let broken = format!(
        "{}{{\"file\": oops\n",
        std::fs::read_to_string(&labels_file).unwrap()
    );
    std::fs::write(&labels_file, &broken).unwrap();
    h.get_by_label("Refresh").click();
    run_until(
        &mut h,
        "the broken labels file read",
        WAIT,
        |app| matches!(&app.pictures().labelling.state, LabelsState::Read(l) if !l.bad_lines.is_empty()),
    );
    assert!(
        h.query_by_label_contains("line 3: not a label").is_some(),
        "the bad line is named"
    );
    let reason = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "No yolk, because");
    reason.focus();
    reason.type_text(" (again)");
    h.run_steps(2);
    assert!(
        h.state()
            .pictures()
            .labelling
            .draft
            .as_ref()
            .unwrap()
            .edited
    );
    assert!(
        !is_enabled(&h, "Save label"),
        "no save over a file with a bad line"
    );
    assert_eq!(std::fs::read_to_string(&labels_file).unwrap(), broken);
}
