//! Hand labels of the yolk in each image of a folder (issue 11), in the format of
//! `assets/real-labels/README.md`: one JSON object per line,
//! `{"file", "hpf"?, "yolk": {"center_px": [x, y], "radius_px": r} | null, "reason"?, "note"?,
//! "chorion"?, "ambiguous"?}`, in the image's own pixels (x right, y down, pixel centres at
//! integer coordinates). A lab's own file needs only `file` and a `yolk` circle, or a `reason`
//! when the image has no yolk a needle could be aimed at. Fields this module does not know are
//! kept when a line is rewritten; other lines are kept as written.

use serde::{Deserialize, Serialize, Serializer};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The name of a folder's labels file, next to its images.
pub const LABELS_FILE: &str = "labels.jsonl";

/// A circle in image pixels (pixel centres at integer coordinates).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CirclePx {
    /// Centre `[x, y]`, px.
    pub center_px: [f64; 2],
    /// Radius, px.
    pub radius_px: f64,
}

/// One line of a labels file: the yolk of one image, or why it has none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct YolkLabel {
    /// The image's file name (no folder).
    pub file: String,
    /// Hours post fertilisation, when known.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "hpf_number"
    )]
    pub hpf: Option<f64>,
    /// The yolk; `None` (JSON `null`) when there is no yolk a needle could be aimed at.
    #[serde(default)]
    pub yolk: Option<CirclePx>,
    /// Why there is no yolk (with `yolk: null`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The chorion through the middle of its line, when labelled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chorion: Option<CirclePx>,
    /// The yolk is uncertain by more than a few px, or its `null` was a judgement call.
    #[serde(default)]
    pub ambiguous: bool,
    /// What was seen, in a few words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Fields of the line this module does not know, kept as they were.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// A failure to read or write a labels file, naming the file (and the line).
#[derive(Debug, thiserror::Error)]
pub enum LabelsError {
    /// The file cannot be read at all (missing, unreadable, not UTF-8).
    #[error("cannot read the labels file {path}: {source}")]
    Read {
        /// The labels file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// One line is not a label; the other lines are still read.
    #[error("{path} line {line}: {message}")]
    Line {
        /// The labels file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A save was refused because the file on disk has a line that cannot be read: writing it
    /// would lose that line.
    #[error(
        "{path} is not overwritten: line {line} cannot be read ({message}); fix that line first"
    )]
    NotOverwritten {
        /// The labels file.
        path: PathBuf,
        /// 1-based line number of the first bad line.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The label to save is not a valid line (no file name, no circle and no reason, …).
    #[error("not saved to {path}: the label of {file:?} {message}")]
    Invalid {
        /// The labels file.
        path: PathBuf,
        /// The image the label is for.
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// The file cannot be written.
    #[error("cannot write the labels file {path}: {source}")]
    Write {
        /// The labels file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The readable lines of a labels file and one error per line that is not.
#[derive(Debug, Clone, Default)]
pub struct Labels {
    /// The file they were read from.
    pub path: PathBuf,
    /// Every good line, in file order.
    pub labels: Vec<YolkLabel>,
    /// The lines that could not be read, in file order.
    pub bad_lines: Vec<BadLine>,
    by_file: HashMap<String, usize>,
}

/// A line of a labels file that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct BadLine {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong with it.
    pub message: String,
}

impl Labels {
    /// The label of image `file` (a file name), if it has one.
    pub fn get(&self, file: &str) -> Option<&YolkLabel> {
        self.by_file.get(file).map(|&i| &self.labels[i])
    }

    /// The bad lines as errors naming the file and the line.
    pub fn line_errors(&self) -> Vec<LabelsError> {
        self.bad_lines
            .iter()
            .map(|b| LabelsError::Line {
                path: self.path.clone(),
                line: b.line,
                message: b.message.clone(),
            })
            .collect()
    }
}

/// Parse the text of a labels file (no I/O): blank lines are skipped, a line that is not a label
/// (bad JSON, no file name, neither a circle nor a reason, a non-positive radius, a file labelled
/// twice) becomes a [`BadLine`] and the others are kept.
pub fn parse_labels(path: &Path, text: &str) -> Labels {
    let mut labels = Labels {
        path: path.to_path_buf(),
        ..Labels::default()
    };
    let mut first_lines: HashMap<String, usize> = HashMap::new();
    for (line, text) in numbered_lines(text) {
        let parsed = serde_json::from_str::<YolkLabel>(text)
            .map_err(|e| json_message(&e))
            .and_then(|label| check(&label).map(|()| label));
        let label = match parsed {
            Ok(label) => label,
            Err(message) => {
                labels.bad_lines.push(BadLine { line, message });
                continue;
            }
        };
        if let Some(first) = first_lines.get(&label.file) {
            let message = format!("{} is labelled again (first on line {first})", label.file);
            labels.bad_lines.push(BadLine { line, message });
            continue;
        }
        first_lines.insert(label.file.clone(), line);
        labels
            .by_file
            .insert(label.file.clone(), labels.labels.len());
        labels.labels.push(label);
    }
    labels
}

/// The non-blank lines of `text` with their 1-based numbers.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
}

/// Read a labels file: its good lines and its bad ones ([`parse_labels`]); an error only when
/// the file itself cannot be read.
pub fn read_labels(path: &Path) -> Result<Labels, LabelsError> {
    let text = std::fs::read_to_string(path).map_err(|source| LabelsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(parse_labels(path, &text))
}

/// The labels of the images in `folder` (its [`LABELS_FILE`]); no labels when there is no such
/// file.
pub fn read_folder_labels(folder: &Path) -> Result<Labels, LabelsError> {
    let path = folder.join(LABELS_FILE);
    match read_labels(&path) {
        Err(LabelsError::Read { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            Ok(Labels {
                path,
                ..Labels::default()
            })
        }
        read => read,
    }
}

/// Write `label` into the labels file at `path` atomically: it replaces the line of the same
/// image, or is inserted before the first line of a later file name (a sorted file stays
/// sorted); every other line is kept exactly as written. A missing file is created. Refused,
/// with nothing written, when the file cannot be read or has a bad line. Returns the labels
/// now in the file.
pub fn save_label(path: &Path, label: &YolkLabel) -> Result<Labels, LabelsError> {
    check(label).map_err(|message| LabelsError::Invalid {
        path: path.to_path_buf(),
        file: label.file.clone(),
        message,
    })?;
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(source) => {
            return Err(LabelsError::Read {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    let old = parse_labels(path, &text);
    if let Some(bad) = old.bad_lines.first() {
        return Err(LabelsError::NotOverwritten {
            path: path.to_path_buf(),
            line: bad.line,
            message: bad.message.clone(),
        });
    }
    let new_line = label_line(label).map_err(|e| LabelsError::Invalid {
        path: path.to_path_buf(),
        file: label.file.clone(),
        message: e.to_string(),
    })?;
    let mut lines: Vec<String> = Vec::new();
    let mut placed = false;
    // With no bad line, the non-blank lines are the labels, one each, in order.
    for ((_, line), old) in numbered_lines(&text).zip(&old.labels) {
        if !placed && old.file == label.file {
            lines.push(new_line.clone());
            placed = true;
            continue;
        }
        if !placed && old.file > label.file {
            lines.push(new_line.clone());
            placed = true;
        }
        lines.push(line.to_string());
    }
    if !placed {
        lines.push(new_line);
    }
    let mut bytes = lines.join("\n");
    bytes.push('\n');
    crate::atomic_file::write_atomic(path, bytes.as_bytes()).map_err(|source| {
        LabelsError::Write {
            path: path.to_path_buf(),
            source,
        }
    })?;
    Ok(parse_labels(path, &bytes))
}

/// One label as a line of the file, in the style of the shipped files (`", "` and `": "`
/// separators), without the newline.
pub fn label_line(label: &YolkLabel) -> Result<String, serde_json::Error> {
    let mut out = Vec::new();
    let mut serializer = serde_json::Serializer::with_formatter(&mut out, SpacedFormatter);
    label.serialize(&mut serializer)?;
    // serde_json writes UTF-8: the lossy conversion never replaces anything.
    Ok(String::from_utf8_lossy(&out).into_owned())
}

/// Hours post fertilisation from a leading `<n>hpf` in a file name (`24hpf__x.png` → 24,
/// `28.5hpf_a.png` → 28.5), if there is one.
pub fn hpf_from_file_name(name: &str) -> Option<f64> {
    let number_len = name
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(name.len());
    let (number, rest) = name.split_at(number_len);
    if number.is_empty() || !rest.get(..3)?.eq_ignore_ascii_case("hpf") {
        return None;
    }
    number.parse().ok()
}

/// What a label must hold to be a line of the file.
fn check(label: &YolkLabel) -> Result<(), String> {
    if label.file.trim().is_empty() {
        return Err("has no file name".into());
    }
    match &label.yolk {
        Some(c) => {
            if !(c.center_px.iter().all(|v| v.is_finite())
                && c.radius_px.is_finite()
                && c.radius_px > 0.0)
            {
                return Err(format!(
                    "yolk circle needs a finite centre and a positive radius, got centre {:?} radius {}",
                    c.center_px, c.radius_px
                ));
            }
        }
        None => {
            if label.reason.as_deref().is_none_or(|r| r.trim().is_empty()) {
                return Err("has neither a yolk circle nor a reason for `yolk: null`".into());
            }
        }
    }
    if label.hpf.is_some_and(|h| !h.is_finite() || h < 0.0) {
        return Err(format!("hpf must be a number ≥ 0, got {:?}", label.hpf));
    }
    Ok(())
}

/// serde_json's message without its "at line 1 column n" (each line is parsed alone).
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let message = text
        .rsplit_once(" at line ")
        .map_or(text.as_str(), |(m, _)| m);
    format!("not a label: {message} (column {})", e.column())
}

/// `hpf` as written by hand: `24`, not `24.0`.
fn hpf_number<S: Serializer>(hpf: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match hpf {
        Some(h) if h.fract() == 0.0 && h.abs() < 1e15 => s.serialize_i64(*h as i64),
        Some(h) => s.serialize_f64(*h),
        None => s.serialize_none(),
    }
}

/// JSON with `", "` between items and `": "` after keys, as Python's `json.dumps` writes it.
struct SpacedFormatter;

impl serde_json::ser::Formatter for SpacedFormatter {
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        writer: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first {
            Ok(())
        } else {
            writer.write_all(b", ")
        }
    }

    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        writer: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first {
            Ok(())
        } else {
            writer.write_all(b", ")
        }
    }

    fn begin_object_value<W: ?Sized + std::io::Write>(
        &mut self,
        writer: &mut W,
    ) -> std::io::Result<()> {
        writer.write_all(b": ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOLDEN: &str = r#"{"file": "10hpf_a.png", "hpf": 10, "yolk": {"center_px": [115.0, 146.5], "radius_px": 40.0}, "chorion": {"center_px": [116.4, 142.7], "radius_px": 63.5}, "ambiguous": true, "note": "oval"}
{"file": "31hpf_b.png", "hpf": 31, "yolk": null, "ambiguous": true, "reason": "opaque"}

{"file": "c.png", "yolk": {"center_px": [3, 4], "radius_px": 5}}
"#;

    fn path() -> PathBuf {
        PathBuf::from("/lab/labels.jsonl")
    }

    #[test]
    fn reads_the_shipped_format_and_a_minimal_lab_line() {
        let labels = parse_labels(&path(), GOLDEN);
        assert!(labels.bad_lines.is_empty(), "{:?}", labels.bad_lines);
        assert_eq!(labels.labels.len(), 3);
        let a = labels.get("10hpf_a.png").unwrap();
        assert_eq!(a.hpf, Some(10.0));
        assert_eq!(a.yolk.unwrap().center_px, [115.0, 146.5]);
        assert_eq!(a.chorion.unwrap().radius_px, 63.5);
        assert!(a.ambiguous);
        let b = labels.get("31hpf_b.png").unwrap();
        assert_eq!(b.yolk, None);
        assert_eq!(b.reason.as_deref(), Some("opaque"));
        let c = labels.get("c.png").unwrap();
        assert_eq!((c.hpf, c.ambiguous, c.note.as_deref()), (None, false, None));
        assert_eq!(c.yolk.unwrap().radius_px, 5.0);
        assert!(labels.get("d.png").is_none());
    }

    #[test]
    fn the_shipped_kimmelnet_labels_read_whole_and_round_trip() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/real-labels/kimmelnet.jsonl");
        let labels = read_labels(&path).unwrap();
        assert!(labels.bad_lines.is_empty(), "{:?}", labels.line_errors());
        assert_eq!(labels.labels.len(), 46);
        assert_eq!(labels.labels.iter().filter(|l| l.yolk.is_none()).count(), 3);
        assert_eq!(labels.labels.iter().filter(|l| l.ambiguous).count(), 13);
        for label in &labels.labels {
            let again: YolkLabel = serde_json::from_str(&label_line(label).unwrap()).unwrap();
            assert_eq!(&again, label);
            assert_eq!(label.hpf, hpf_from_file_name(&label.file));
        }
    }

    #[test]
    fn a_label_line_round_trips_in_the_shipped_style() {
        let first = GOLDEN.lines().next().unwrap();
        let label: YolkLabel = serde_json::from_str(first).unwrap();
        let line = label_line(&label).unwrap();
        assert_eq!(
            line,
            r#"{"file": "10hpf_a.png", "hpf": 10, "yolk": {"center_px": [115.0, 146.5], "radius_px": 40.0}, "chorion": {"center_px": [116.4, 142.7], "radius_px": 63.5}, "ambiguous": true, "note": "oval"}"#
        );
        let extra = r#"{"file": "x.png", "yolk": null, "reason": "dead", "stain": "GFP"}"#;
        let label: YolkLabel = serde_json::from_str(extra).unwrap();
        assert_eq!(
            label_line(&label).unwrap(),
            r#"{"file": "x.png", "yolk": null, "reason": "dead", "ambiguous": false, "stain": "GFP"}"#,
            "unknown fields are kept"
        );
    }

    #[test]
    fn bad_lines_are_named_by_number_and_the_rest_is_kept() {
        let text = "{\"file\": \"a.png\", \"yolk\": {\"center_px\": [1, 2], \"radius_px\": 3}}\n\
                    {\"file\": \"b.png\", \"yolk\": \n\
                    {\"file\": \"c.png\", \"yolk\": null}\n\
                    {\"file\": \"d.png\", \"yolk\": {\"center_px\": [1, 2], \"radius_px\": -3}}\n\
                    {\"yolk\": null, \"reason\": \"x\"}\n\
                    {\"file\": \"a.png\", \"yolk\": null, \"reason\": \"again\"}\n\
                    {\"file\": \"e.png\", \"yolk\": null, \"reason\": \"dead\"}\n";
        let labels = parse_labels(&path(), text);
        let good: Vec<&str> = labels.labels.iter().map(|l| l.file.as_str()).collect();
        assert_eq!(good, ["a.png", "e.png"]);
        let lines: Vec<usize> = labels.bad_lines.iter().map(|b| b.line).collect();
        assert_eq!(lines, [2, 3, 4, 5, 6]);
        let errors: Vec<String> = labels.line_errors().iter().map(|e| e.to_string()).collect();
        assert!(errors[0].starts_with("/lab/labels.jsonl line 2: not a label"));
        assert!(!errors[0].contains("line 1 column"), "{}", errors[0]);
        assert!(errors[1].contains("neither a yolk circle nor a reason"));
        assert!(errors[2].contains("positive radius"));
        assert!(errors[3].contains("missing field `file`"), "{}", errors[3]);
        assert!(errors[4].contains("labelled again (first on line 1)"));
    }

    #[test]
    fn hpf_comes_from_a_leading_number_before_hpf() {
        assert_eq!(hpf_from_file_name("24hpf__FishDev.png"), Some(24.0));
        assert_eq!(hpf_from_file_name("28.5HPF_a.png"), Some(28.5));
        assert_eq!(hpf_from_file_name("embryo_24hpf.png"), None);
        assert_eq!(hpf_from_file_name("24h.png"), None);
        assert_eq!(hpf_from_file_name("hpf.png"), None);
        assert_eq!(hpf_from_file_name("12"), None);
    }

    fn yolk_label(file: &str, x: f64) -> YolkLabel {
        YolkLabel {
            file: file.into(),
            hpf: None,
            yolk: Some(CirclePx {
                center_px: [x, 2.0],
                radius_px: 3.0,
            }),
            reason: None,
            chorion: None,
            ambiguous: false,
            note: None,
            extra: serde_json::Map::new(),
        }
    }

    #[test]
    fn save_replaces_or_inserts_one_line_and_keeps_the_others_verbatim() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LABELS_FILE);
        let saved = save_label(&path, &yolk_label("b.png", 1.0)).unwrap();
        assert_eq!(saved.labels.len(), 1, "a missing file is created");
        let hand_written = "{\"file\":\"a.png\",\"yolk\":null,\"reason\":\"dead\"}";
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{hand_written}\n{text}")).unwrap();
        save_label(&path, &yolk_label("c.png", 7.0)).unwrap();
        save_label(&path, &yolk_label("b.png", 9.5)).unwrap();
        let saved = save_label(&path, &yolk_label("a2.png", 4.0)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[0], hand_written, "other lines are kept as written");
        assert!(lines[1].contains("\"a2.png\""), "inserted in name order");
        assert!(lines[2].contains("\"b.png\"") && lines[2].contains("[9.5, 2.0]"));
        assert!(lines[3].contains("\"c.png\""));
        assert_eq!(
            saved.get("b.png").unwrap().yolk.unwrap().center_px,
            [9.5, 2.0]
        );
        assert_eq!(read_labels(&path).unwrap().labels.len(), 4);
    }

    #[test]
    fn save_refuses_a_file_with_a_bad_line_and_an_invalid_label() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LABELS_FILE);
        let broken = "{\"file\": \"a.png\", \"yolk\": null, \"reason\": \"x\"}\n{oops\n";
        std::fs::write(&path, broken).unwrap();
        let refused = save_label(&path, &yolk_label("b.png", 1.0)).unwrap_err();
        assert!(matches!(
            refused,
            LabelsError::NotOverwritten { line: 2, .. }
        ));
        assert!(
            refused
                .to_string()
                .contains("labels.jsonl is not overwritten")
        );
        assert_eq!(std::fs::read_to_string(&path).unwrap(), broken);
        let no_reason = YolkLabel {
            yolk: None,
            ..yolk_label("b.png", 1.0)
        };
        let other = dir.path().join("other.jsonl");
        let invalid = save_label(&other, &no_reason).unwrap_err();
        assert!(matches!(invalid, LabelsError::Invalid { .. }), "{invalid}");
        assert!(!other.exists());
    }

    #[test]
    fn a_folder_without_labels_has_none_and_an_unreadable_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let labels = read_folder_labels(dir.path()).unwrap();
        assert!(labels.labels.is_empty() && labels.bad_lines.is_empty());
        std::fs::write(dir.path().join(LABELS_FILE), [0xff, 0xfe, 0x00]).unwrap();
        let error = read_folder_labels(dir.path()).unwrap_err();
        assert!(matches!(error, LabelsError::Read { .. }));
        assert!(error.to_string().contains("labels.jsonl"), "{error}");
    }
}
