//! Malformed rig files give errors naming file, 1-based line and field (issue 4 item 9):
//! bad TOML, unknown driver, missing port, bad limits, unknown field, a device axis used twice.

use crate::rig::file::{RigError, RigFile};
use std::path::{Path, PathBuf};

fn layout(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("layouts")
        .join(name)
}

/// rig-sim.toml with `from` replaced by `to` (once), parsed as `layouts/rig-x.toml`.
fn edited(from: &str, to: &str) -> Result<RigFile, RigError> {
    let text = std::fs::read_to_string(layout("rig-sim.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    RigFile::parse(Path::new("layouts/rig-x.toml"), &text.replacen(from, to, 1))
}

/// The line in rig-sim.toml of the first line of `to`.
fn line_of(to: &str) -> usize {
    let text = std::fs::read_to_string(layout("rig-sim.toml")).unwrap();
    let at = text.find(to.lines().next().unwrap()).unwrap();
    text[..at].matches('\n').count() + 1
}

#[track_caller]
fn assert_field_error(r: Result<RigFile, RigError>, line: usize, field: &str, says: &str) {
    let e = r.unwrap_err();
    let msg = e.to_string();
    let RigError::Field {
        file,
        line: l,
        field: f,
        ..
    } = &e
    else {
        panic!("{msg}")
    };
    assert_eq!(
        (file.as_str(), *l, f.as_str()),
        ("layouts/rig-x.toml", line, field),
        "{msg}"
    );
    assert!(
        msg.starts_with(&format!("layouts/rig-x.toml line {line}: {field}: ")),
        "{msg}"
    );
    assert!(msg.contains(says), "{msg}");
}

#[test]
fn malformed_rig_files_name_file_line_and_field() {
    let stage = "[stage]\ndriver = \"sim\"";
    let l = line_of(stage) + 1;
    let bbd = "[stage]\ndriver = \"thorlabs-bbd103\"";
    assert_field_error(edited(stage, bbd), l, "stage.port", "required by driver");
    let bad = "[stage]\ndriver = \"thorlabs-bbd104\"";
    assert_field_error(
        edited(stage, bad),
        l,
        "stage.driver",
        "unknown driver \"thorlabs-bbd104\"",
    );
    let l = line_of("max_um = 75000.0");
    assert_field_error(
        edited("max_um = 75000.0", "max_um = -5.0"),
        l,
        "stage.y.max_um",
        "above min_um",
    );
    assert_field_error(
        edited("max_um = 75000.0", "max_um = \"far\""),
        l,
        "stage.y.max_um",
        "",
    );
    assert_field_error(
        edited("max_um = 75000.0", "max_um = 75000.0 ]"),
        l,
        "stage.y.max_um",
        "",
    );
    assert_field_error(
        edited("max_um = 75000.0", "max_uum = 75000.0"),
        l,
        "stage.y.max_uum",
        "",
    );
    let z = "[manipulator.z]\nmin_um = 0.0";
    let l = line_of(z) + 1;
    let dup = "[manipulator.z]\naxis = 1\nmin_um = 0.0";
    assert_field_error(edited(z, dup), l, "manipulator.z.axis", "already rig x");
    let inj = "[injector]\ndriver = \"sim\"";
    let l = line_of(inj) + 1;
    let nano = "[injector]\ndriver = \"nanoject3-trigger\"\nport = \"/dev/null\"\nline = \"cts\"";
    assert_field_error(edited(inj, nano), l + 2, "injector.line", "");
    let cam = "[camera]\ndriver = \"sim\"";
    let folder = "[camera]\ndriver = \"folder\"\npath = \"x\"\nfps = 0";
    assert_field_error(edited(cam, folder), line_of(cam) + 3, "camera.fps", "> 0");
    let e = RigFile::load(Path::new("layouts/none.toml")).unwrap_err();
    assert!(
        e.to_string().starts_with("layouts/none.toml: cannot read"),
        "{e}"
    );
}

#[test]
fn aravis_camera_fields_are_checked_by_name() {
    let cam = "[camera]\ndriver = \"sim\"";
    let l = line_of(cam);
    let aravis = |rest: &str| edited(cam, &format!("[camera]\ndriver = \"aravis\"\n{rest}"));
    assert_field_error(
        aravis("pixel_format = \"Mono12Packed\""),
        l + 2,
        "camera.pixel_format",
        "\"Mono12Packed\" is not one of Mono8, Mono16, RGB8",
    );
    assert_field_error(
        aravis("exposure = 100.0"),
        l + 2,
        "camera.exposure",
        "takes exposure_us",
    );
    assert_field_error(
        aravis("exposure_us = -5.0"),
        l + 2,
        "camera.exposure_us",
        "> 0",
    );
    assert_field_error(aravis("gain = nan"), l + 2, "camera.gain", "finite");
    assert_field_error(aravis("fps = 0.0"), l + 2, "camera.fps", "> 0");
    assert_field_error(aravis("device = \" \""), l + 2, "camera.device", "empty");
    let first = aravis("").unwrap();
    let crate::rig::file::CameraSpec::Aravis(s) = first.camera else {
        panic!("{:?}", first.camera)
    };
    assert_eq!(
        (s.device, s.pixel_format, s.exposure_us, s.gain, s.fps),
        (
            None,
            crate::devices::cameras::aravis::PixelFormat::Mono8,
            None,
            None,
            None
        )
    );
}
