//! Every file the app reads, hostile (issue 13): MAM layouts, rig files, the users file and its
//! lock file, yolk parameter files, pose rig files, and the images `microinject replay` reads.
//! Fuzz-style property tests (proptest) feed random text and bytes, and the shipped files
//! mutated (truncated, bytes deleted or inserted, values replaced by hostile ones). Each loader
//! must answer with its typed error naming the file, or with a value the app can use without
//! hanging; it never panics. The replays must go on past a bad image and still process the
//! good ones. 256 cases per cheap property, 48 where each case checks a password (argon2);
//! PROPTEST_CASES overrides both.

use microinject::auth::lockout::{LockFile, LockFileError, log_in};
use microinject::auth::{AuthError, Role, UserStore};
use microinject::layout::{LayoutError, MamLayout};
use microinject::rig::file::{RigError, RigFile};
use microinject::vision::pose::rig::PoseRig;
use microinject::vision::zebrafish::YolkParams;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant, SystemTime};

/// `default` cases, or PROPTEST_CASES when set.
fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    ProptestConfig::with_cases(cases)
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).expect("shipped file")
}

/// One edit of a text file.
#[derive(Clone, Debug)]
enum Edit {
    /// Keep only the first n characters.
    Truncate(usize),
    /// Delete up to n characters from a position.
    Delete(usize, usize),
    /// Insert text at a position.
    Insert(usize, String),
    /// Replace the value on line n (the text after its `=`) with a hostile one.
    Value(usize, String),
    /// Repeat line n.
    Repeat(usize),
}

/// Values and fragments that break parsers and checks.
fn hostile_token() -> impl Strategy<Value = String> {
    let fixed = prop::sample::select(vec![
        "",
        "=",
        "[",
        "]",
        "[[zones]]",
        "[stage]",
        "\"",
        "'''",
        "#",
        "\n",
        "{",
        "}",
        ",",
        "nan",
        "inf",
        "-inf",
        "1e309",
        "-1",
        "0",
        "-0.0",
        "4294967295",
        "4294967296",
        "99999999999999999999",
        "-9223372036854775808",
        "1.7976931348623157e308",
        "true",
        "\"\"",
        "[]",
        "[1]",
        "[0, 0]",
        "[4294967295, 4294967295]",
        "[1, 2, 3]",
        "{}",
        "\"\u{0}\"",
        "\"é\u{feff}\"",
        "\"../../../etc/passwd\"",
        "\"sim\"",
        "\"thorlabs-bbd103\"",
        "\"sutter-mpc200\"",
        "\"$argon2id$v=19$m=4294967295,t=1,p=1$c2FsdHNhbHQ$aGFzaA\"",
    ])
    .prop_map(str::to_string);
    prop_oneof![3 => fixed, 1 => ".{0,12}"]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), 1usize..40).prop_map(|(at, n)| Edit::Delete(at, n)),
        (any::<usize>(), hostile_token()).prop_map(|(at, s)| Edit::Insert(at, s)),
        (any::<usize>(), hostile_token()).prop_map(|(line, v)| Edit::Value(line, v)),
        any::<usize>().prop_map(Edit::Repeat),
    ]
}

/// `text` after `edits`, each at positions taken modulo the current length.
fn mutate(text: &str, edits: &[Edit]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for e in edits {
        let len = chars.len();
        match e {
            Edit::Truncate(at) => chars.truncate(at % (len + 1)),
            Edit::Delete(at, n) => {
                let at = at % (len + 1);
                chars.drain(at..(at + n).min(len));
            }
            Edit::Insert(at, s) => {
                let at = at % (len + 1);
                chars.splice(at..at, s.chars());
            }
            Edit::Value(line, _) | Edit::Repeat(line) => {
                let joined: String = chars.iter().collect();
                let mut lines: Vec<String> = joined.split('\n').map(str::to_string).collect();
                let k = line % lines.len();
                if let Edit::Value(_, v) = e {
                    if let Some((key, _)) = lines[k].split_once('=') {
                        lines[k] = format!("{key}= {v}");
                    }
                } else {
                    lines.insert(k, lines[k].clone());
                }
                chars = lines.join("\n").chars().collect();
            }
        }
    }
    chars.into_iter().collect()
}

/// The shipped text with 1..6 edits, or random text.
fn hostile_text(base: &'static str) -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::collection::vec(edit(), 1..6).prop_map(move |e| mutate(base, &e)),
        1 => ".{0,200}",
    ]
}

/// Random bytes, or the shipped text's bytes cut anywhere (also inside a character).
fn hostile_bytes(base: &'static str) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..300),
        (any::<usize>(), any::<u8>()).prop_map(move |(at, b)| {
            let mut bytes = base.as_bytes().to_vec();
            let at = at % (bytes.len() + 1);
            bytes.truncate(at);
            bytes.push(b);
            bytes
        }),
    ]
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// A temporary file holding `bytes`, named `name`.
fn file_with(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).expect("temp file");
    path
}

// ---------------------------------------------------------------- layouts

/// An accepted layout is one the app can walk: a bounded grid, every well inside it.
fn usable_layout(layout: &MamLayout) -> Result<(), TestCaseError> {
    prop_assert!(
        layout.rows <= 1000 && layout.columns <= 1000,
        "{}×{}",
        layout.rows,
        layout.columns
    );
    let t = Instant::now();
    for w in layout.wells() {
        prop_assert!(w.m >= 1 && w.m <= layout.rows && w.n >= 1 && w.n <= layout.columns);
        prop_assert!(w.center_um.iter().all(|c| c.is_finite()), "{w:?}");
    }
    prop_assert!(t.elapsed() < Duration::from_secs(2));
    Ok(())
}

fn layout_error_names_file(e: &LayoutError, file: &str) -> Result<(), TestCaseError> {
    prop_assert!(e.to_string().starts_with(file), "{e}");
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn hostile_layout_text_is_a_named_error_or_a_usable_layout(
        text in hostile_text(leak(shipped("layouts/mam-seed001.toml"))),
        other in hostile_text(leak(shipped("layouts/plate-4x6.toml"))),
    ) {
        for t in [text, other] {
            match MamLayout::from_toml_str(&t, "hostile-layout.toml") {
                Ok(layout) => usable_layout(&layout)?,
                Err(e) => layout_error_names_file(&e, "hostile-layout.toml")?,
            }
        }
    }

    #[test]
    fn hostile_layout_bytes_are_a_named_error_or_a_usable_layout(
        bytes in hostile_bytes(leak(shipped("layouts/mam-seed001.toml"))),
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let path = file_with(&dir, "layout.toml", &bytes);
        let shown = path.display().to_string();
        match MamLayout::load(&path) {
            Ok(layout) => usable_layout(&layout)?,
            Err(e) => layout_error_names_file(&e, &shown)?,
        }
    }
}

#[test]
fn a_layout_too_large_to_walk_is_refused_naming_the_line() {
    let text = "name = \"x\"\nrows = 4294967295\ncolumns = 4294967295\npitch_x_um = 1.0\n\
                pitch_y_um = 1.0\n[[zones]]\nkind = \"embryo\"\nrows = [1, 4294967295]\n\
                columns = [1, 4294967295]\ngroove = { width_um = 0.5, length_um = 0.5 }\n";
    let e = MamLayout::from_toml_str(text, "huge.toml").expect_err("refused");
    assert!(e.to_string().starts_with("huge.toml line 2: rows"), "{e}");
    let wide = shipped("layouts/plate-4x6.toml")
        .replace("pitch_x_um = 4500.0", "pitch_x_um = 1.7976931348623157e308");
    let e = MamLayout::from_toml_str(&wide, "wide.toml").expect_err("refused");
    assert!(
        e.to_string().contains("wide.toml line 8: pitch_x_um"),
        "{e}"
    );
}

// ---------------------------------------------------------------- rig files

fn rig_error_names_file(e: &RigError, file: &str) -> Result<(), TestCaseError> {
    prop_assert!(e.to_string().starts_with(file), "{e}");
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn hostile_rig_text_is_a_named_error_or_a_checked_rig(
        sim in hostile_text(leak(shipped("layouts/rig-sim.toml"))),
        lab in hostile_text(leak(shipped("layouts/rig-lab-example.toml"))),
        pty in hostile_text(leak(shipped("layouts/rig-sim-pty.toml"))),
        aravis in hostile_text(leak(shipped("layouts/rig-aravis-fake.toml"))),
    ) {
        for text in [sim, lab, pty, aravis] {
            match RigFile::parse(Path::new("layouts/hostile-rig.toml"), &text) {
                Ok(rig) => {
                    for a in rig.stage.axes.iter().chain(rig.manipulator.axes.iter()) {
                        let (min, max) = (a.limits_um.min_um, a.limits_um.max_um);
                        prop_assert!(min.is_finite() && max.is_finite() && min < max);
                        prop_assert!(a.sign == 1.0 || a.sign == -1.0);
                    }
                }
                Err(e) => rig_error_names_file(&e, "layouts/hostile-rig.toml")?,
            }
        }
    }

    #[test]
    fn hostile_rig_bytes_are_a_named_error(
        bytes in hostile_bytes(leak(shipped("layouts/rig-lab-example.toml"))),
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let path = file_with(&dir, "rig.toml", &bytes);
        if let Err(e) = RigFile::load(&path) {
            rig_error_names_file(&e, &path.display().to_string())?;
        }
    }
}

// ---------------------------------------------------------------- users and lock file

const PASSWORD: &str = "tricaine-168";

/// A users file with two users (hashed once: argon2 is slow on purpose).
fn users_text() -> &'static str {
    static TEXT: OnceLock<&'static str> = OnceLock::new();
    TEXT.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("users.toml");
        let mut store = UserStore::load(&path).expect("empty store");
        store.add("ana", PASSWORD, Role::Admin).expect("add");
        store.add("ben.o", PASSWORD, Role::Operator).expect("add");
        store.save().expect("save");
        leak(std::fs::read_to_string(&path).expect("saved"))
    })
}

fn auth_error_names_file(e: &AuthError, file: &Path) -> Result<(), TestCaseError> {
    prop_assert!(e.to_string().contains(&file.display().to_string()), "{e}");
    Ok(())
}

/// Login over the users file at `users` (wrong password, then the right one) ends, names
/// the users or lock file when it refuses for a file's sake, and never panics.
fn login_goes_on(users: &Path) -> Result<(), TestCaseError> {
    let lock = LockFile::beside(users);
    for password in ["wrong-password", PASSWORD] {
        let t = Instant::now();
        let result = log_in(users, "ana", password, SystemTime::now());
        prop_assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
        if let Err(e) = result {
            let text = e.to_string();
            let named = text.contains(&users.display().to_string())
                || text.contains(&lock.path().display().to_string());
            let refused = text.contains("Wrong user name")
                || text.contains("locked")
                || text.contains("No users");
            prop_assert!(named || refused, "{text}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn hostile_users_file_is_a_named_error_and_login_goes_on(
        text in hostile_text(users_text()),
        bytes in hostile_bytes(users_text()),
        as_bytes in any::<bool>(),
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let contents = if as_bytes { bytes } else { text.into_bytes() };
        let path = file_with(&dir, "users.toml", &contents);
        match UserStore::load(&path) {
            Ok(store) => prop_assert!(store.list().iter().all(|u| !u.name.is_empty())),
            Err(e) => auth_error_names_file(&e, &path)?,
        }
        login_goes_on(&path)?;
    }

    #[test]
    fn hostile_lock_file_is_named_rewritten_and_login_goes_on(
        text in hostile_text("failures = 3\nlocked_until_unix_ms = 1700000000000\n"),
        failures in any::<u32>(),
        until in prop::option::of(any::<u64>()),
        shape in 0..3,
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let users = file_with(&dir, "users.toml", users_text().as_bytes());
        let contents = match (shape, until) {
            (0, _) => text,
            (1, Some(ms)) => format!("failures = {failures}\nlocked_until_unix_ms = {ms}\n"),
            _ => format!("failures = {failures}\n"),
        };
        let lock = LockFile::beside(&users);
        std::fs::write(lock.path(), contents).map_err(|e| TestCaseError::fail(e.to_string()))?;
        match lock.load() {
            Ok((_, Some(corrupt))) => {
                let malformed = matches!(corrupt, LockFileError::Malformed { .. });
                prop_assert!(malformed, "{}", corrupt);
                prop_assert!(corrupt.to_string().contains(&lock.path().display().to_string()));
            }
            Ok((_, None)) => {}
            Err(e) => prop_assert!(false, "a readable lock file failed to load: {e}"),
        }
        login_goes_on(&users)?;
        prop_assert!(lock.load().is_ok_and(|(_, corrupt)| corrupt.is_none()), "rewritten");
    }
}

#[test]
fn a_lock_file_counting_u32_max_failures_still_logs_in_after_the_lock_out() {
    let dir = tempfile::tempdir().unwrap();
    let users = file_with(&dir, "users.toml", users_text().as_bytes());
    let lock = LockFile::beside(&users);
    std::fs::write(lock.path(), format!("failures = {}\n", u32::MAX)).unwrap();
    let e = log_in(&users, "ana", "wrong-password", SystemTime::now()).expect_err("wrong");
    assert!(e.to_string().contains("locked"), "{e}");
    let later = SystemTime::now() + Duration::from_secs(31);
    assert!(log_in(&users, "ana", PASSWORD, later).is_ok());
}

#[test]
fn a_users_file_whose_hash_would_cost_gigabytes_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let hash =
        "$argon2id$v=19$m=4194304,t=1,p=1$c2FsdHNhbHRzYWx0$aGFzaGhhc2hoYXNoaGFzaGhhc2hoYXNoaGFzaA";
    let text = format!("[[user]]\nname = \"ana\"\nrole = \"admin\"\npassword_hash = \"{hash}\"\n");
    let path = file_with(&dir, "users.toml", text.as_bytes());
    let e = UserStore::load(&path).expect_err("refused");
    assert!(
        matches!(e, AuthError::Malformed { line: 4, .. }) && e.to_string().contains("users.toml"),
        "{e}"
    );
    let t = Instant::now();
    assert!(log_in(&path, "ana", PASSWORD, SystemTime::now()).is_err());
    assert!(t.elapsed() < Duration::from_secs(5));
}

// ---------------------------------------------------------------- yolk parameters, pose rig

/// Every field of the yolk parameters, as TOML.
fn yolk_text() -> &'static str {
    static TEXT: OnceLock<&'static str> = OnceLock::new();
    TEXT.get_or_init(|| leak(toml::to_string(&YolkParams::default()).expect("serialises")))
}

/// The pose rig file of the simulated IMD table (as a recording writes it).
fn pose_rig_text() -> &'static str {
    static TEXT: OnceLock<&'static str> = OnceLock::new();
    TEXT.get_or_init(|| leak(microinject::sim::imd::ImdScene::default().rig.to_toml()))
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn hostile_yolk_parameters_are_a_named_error_or_valid(
        text in hostile_text(yolk_text()),
        shipped_text in hostile_text(leak(shipped("assets/yolk-sim.toml"))),
        bytes in hostile_bytes(yolk_text()),
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let files = [text.into_bytes(), shipped_text.into_bytes(), bytes];
        for (i, contents) in files.iter().enumerate() {
            let path = file_with(&dir, &format!("yolk-{i}.toml"), contents);
            match YolkParams::load(&path) {
                Ok(p) => prop_assert!(p.validate().is_ok()),
                Err(e) => prop_assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
            }
        }
    }

    #[test]
    fn hostile_pose_rig_file_is_a_named_error_or_checked(
        text in hostile_text(pose_rig_text()),
        bytes in hostile_bytes(pose_rig_text()),
    ) {
        let dir = tempfile::tempdir().map_err(|e| TestCaseError::fail(e.to_string()))?;
        for (i, contents) in [text.into_bytes(), bytes].iter().enumerate() {
            let path = file_with(&dir, &format!("rig-{i}.toml"), contents);
            match PoseRig::load(&path) {
                Ok(rig) => prop_assert!(rig.check().is_ok()),
                Err(e) => prop_assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
            }
        }
    }
}

/// Values that parse but would hang a frame or poison the pose: named errors, not accepted.
#[test]
fn unbounded_and_non_finite_values_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (line, field) in [
        ("dilation_iterations = 2147483647", "dilation_iterations"),
        ("flatten_window_um = inf", "flatten_window_um"),
        ("um_per_px = nan", "um_per_px"),
        ("rim_candidates = 18446744073709551615", "rim_candidates"),
    ] {
        let path = file_with(&dir, "yolk.toml", line.as_bytes());
        let e = YolkParams::load(&path).expect_err(line).to_string();
        assert!(e.contains(field) && e.contains("yolk.toml"), "{line}: {e}");
    }
    for (from, to) in [("cx = ", "cx = nan # "), ("k1 = ", "k1 = inf # ")] {
        let text = pose_rig_text().replacen(from, to, 1);
        assert_ne!(text, pose_rig_text(), "{from} is in the rig file");
        let path = file_with(&dir, "rig.toml", text.as_bytes());
        let e = PoseRig::load(&path).expect_err(to).to_string();
        assert!(e.contains("finite") && e.contains("rig.toml"), "{to}: {e}");
    }
    let text = pose_rig_text().replacen("yaw_deg = ", "yaw_deg = -inf # ", 1);
    let path = file_with(&dir, "rig.toml", text.as_bytes());
    let e = PoseRig::load(&path).expect_err("yaw").to_string();
    assert!(e.contains("finite"), "{e}");
}

// ---------------------------------------------------------------- replay inputs

/// Run the binary with `args`, killing it (and failing) past `limit`.
fn run_bounded(args: &[&std::ffi::OsStr], limit: Duration) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let t = Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("microinject {args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().expect("output")
}

/// A PNG header claiming `w` × `h` pixels, with a correct IHDR checksum and no image data.
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut chunk = b"IHDR".to_vec();
    chunk.extend(w.to_be_bytes());
    chunk.extend(h.to_be_bytes());
    chunk.extend([8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&chunk);
    png.extend(crc32(&chunk).to_be_bytes());
    png
}

/// CRC-32 (IEEE) as PNG uses it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn replay_yolk_goes_on_past_truncated_and_fake_images() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frames");
    std::fs::create_dir(&input).unwrap();
    let sample = root().join("assets/sample-frames/frame-000.jpg");
    std::fs::copy(&sample, input.join("good-a.jpg")).unwrap();
    let picture = image::open(&sample).unwrap();
    picture.save(input.join("good-b.png")).unwrap();
    let mut hostile: Vec<(String, Vec<u8>)> = Vec::new();
    for ext in ["png", "tif", "bmp"] {
        let full = dir.path().join(format!("full.{ext}"));
        picture.save(&full).unwrap();
        let bytes = std::fs::read(&full).unwrap();
        for percent in [1, 10, 50, 90, 99] {
            let cut = bytes.len() * percent / 100;
            hostile.push((format!("cut-{percent}.{ext}"), bytes[..cut].to_vec()));
        }
    }
    let jpg = std::fs::read(&sample).unwrap();
    for percent in [1, 10, 50, 90] {
        hostile.push((
            format!("cut-{percent}.jpg"),
            jpg[..jpg.len() * percent / 100].to_vec(),
        ));
    }
    hostile.push(("empty.png".into(), Vec::new()));
    hostile.push((
        "text.jpg".into(),
        b"these are not the pixels you want".to_vec(),
    ));
    hostile.push(("huge.png".into(), png_claiming(60_000, 60_000)));
    hostile.push(("zero.png".into(), png_claiming(0, 0)));
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    hostile.push(("noise.bmp".into(), noise.clone()));
    hostile.push(("noise.tiff".into(), [b"II*\0".as_slice(), &noise].concat()));
    for (name, bytes) in &hostile {
        std::fs::write(input.join(name), bytes).unwrap();
    }
    std::fs::create_dir(input.join("folder.png")).unwrap();
    let out = dir.path().join("results.jsonl");
    let output = run_bounded(
        &[
            "replay".as_ref(),
            "--pipeline".as_ref(),
            "yolk".as_ref(),
            "--input".as_ref(),
            input.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--config".as_ref(),
            root().join("assets/yolk-sim.toml").as_os_str(),
        ],
        Duration::from_secs(120),
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), hostile.len() + 3, "one line per image name");
    for good in ["good-a.jpg", "good-b.png"] {
        let r = lines.iter().find(|l| l["file"] == good).unwrap();
        assert!(r.get("error").is_none(), "{r}");
        assert!(r["found"].is_boolean(), "{r}");
    }
    for (name, _) in &hostile {
        let r = lines.iter().find(|l| l["file"] == name.as_str()).unwrap();
        let readable = r["found"].is_boolean();
        let reported = r["error"].as_str().is_some_and(|e| !e.is_empty());
        assert!(readable || reported, "{r}");
        if ["empty.png", "text.jpg", "huge.png", "zero.png", "cut-1.png"].contains(&name.as_str()) {
            assert!(reported, "{r}");
        }
    }
    let folder = lines.iter().find(|l| l["file"] == "folder.png").unwrap();
    assert!(folder["error"].is_string(), "{folder}");
}

#[test]
fn replay_pose_goes_on_past_truncated_frames() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    microinject::sim::imd::experiment::simulated_trajectory(
        6,
        2,
        Some(&rec),
        &microinject::tasks::Cancel::never(),
        &mut |_, _| {},
    )
    .expect("recorded");
    let rig = PoseRig::load(&rec.join("rig.toml")).unwrap();
    let camera = rec.join(&rig.cameras[0].name);
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&camera)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    let cut: Vec<&PathBuf> = frames.iter().step_by(3).collect();
    for path in &cut {
        let bytes = std::fs::read(path).unwrap();
        std::fs::write(path, &bytes[..bytes.len() / 3]).unwrap();
    }
    let out = dir.path().join("poses.jsonl");
    let output = run_bounded(
        &[
            "replay".as_ref(),
            "--pipeline".as_ref(),
            "pose".as_ref(),
            "--rig".as_ref(),
            rec.join("rig.toml").as_os_str(),
            "--input".as_ref(),
            rec.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        Duration::from_secs(120),
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines = std::fs::read_to_string(&out).unwrap().lines().count();
    assert!(
        lines > 0,
        "the readable frames still give estimates: {stdout}"
    );
    for path in cut {
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            stdout.contains(&format!("{name}: unreadable image")),
            "{name}: {stdout}"
        );
    }
}

#[test]
fn cli_reports_hostile_files_by_name_and_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let users = file_with(
        &dir,
        "users.toml",
        b"[[user]]\nname = \"ana\"\nrole = 7\n\xff\xfe",
    );
    let output = run_bounded(
        &[
            "user".as_ref(),
            "--users".as_ref(),
            users.as_os_str(),
            "list".as_ref(),
        ],
        Duration::from_secs(30),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && output.status.code() != Some(101),
        "{stderr}"
    );
    assert!(stderr.contains("users.toml"), "{stderr}");
    let layout = file_with(&dir, "layout.toml", b"rows = [\n");
    let out = dir.path().join("frames");
    let output = run_bounded(
        &[
            "sim-frames".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--count".as_ref(),
            "1".as_ref(),
            "--layout".as_ref(),
            layout.as_os_str(),
        ],
        Duration::from_secs(60),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && output.status.code() != Some(101),
        "{stderr}"
    );
    assert!(stderr.contains("layout.toml"), "{stderr}");
}
