//! How the yolk detector did against hand labels (issue 11): per set (input folder) and per
//! developmental stage, the hits (found, centre within half the labelled yolk radius, as in
//! issue 3), the median centre error, correct refusals on `yolk: null` images and false
//! refusals, with every miss named; `ambiguous` labels counted apart as well as in the total.

use super::labels::{CirclePx, Labels, YolkLabel, hpf_from_file_name};
use super::yolk::YolkRecord;
use serde::Serialize;
use std::path::Path;

/// Developmental stage bins, by hours post fertilisation (upper bounds inclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Stage {
    /// Before 5 hpf.
    #[serde(rename = "<5")]
    Before5,
    /// 5–10 hpf: epiboly to bud, the yolk cell is the whole embryo sphere.
    #[serde(rename = "5-10")]
    Hpf5To10,
    /// 11–24 hpf: somites, the round dark-rimmed yolk disc.
    #[serde(rename = "11-24")]
    Hpf11To24,
    /// 25–50 hpf: the yolk ball beside head and trunk.
    #[serde(rename = "25-50")]
    Hpf25To50,
    /// After 50 hpf: hatching and larvae.
    #[serde(rename = ">50")]
    After50,
    /// No hpf in the label or the file name.
    #[serde(rename = "unknown")]
    Unknown,
}

impl Stage {
    /// The bin of `hpf` hours post fertilisation.
    pub fn of(hpf: Option<f64>) -> Self {
        match hpf {
            None => Self::Unknown,
            Some(h) if h < 5.0 => Self::Before5,
            Some(h) if h <= 10.0 => Self::Hpf5To10,
            Some(h) if h <= 24.0 => Self::Hpf11To24,
            Some(h) if h <= 50.0 => Self::Hpf25To50,
            Some(_) => Self::After50,
        }
    }

    /// The bin's name in the table and the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            Self::Before5 => "<5",
            Self::Hpf5To10 => "5-10",
            Self::Hpf11To24 => "11-24",
            Self::Hpf25To50 => "25-50",
            Self::After50 => ">50",
            Self::Unknown => "unknown",
        }
    }
}

/// The detector's answer on one labelled image, judged against the label.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Found, centre within half the labelled yolk radius.
    Hit {
        /// Centre error, px.
        error_px: f64,
    },
    /// Found, but the centre is off by more than half the labelled radius.
    Off {
        /// Centre error, px.
        error_px: f64,
    },
    /// Found nothing although the image has a labelled yolk.
    FalseRefusal,
    /// Found nothing on a `yolk: null` image: the right answer.
    Refusal,
    /// Found a target on a `yolk: null` image.
    AimedAtNoYolk,
}

impl Verdict {
    /// Judge a detection (`Some(centre)` when something was found) against a labelled yolk
    /// (`None` for `yolk: null`).
    pub fn judge(yolk: Option<&CirclePx>, found_px: Option<[f64; 2]>) -> Self {
        match (yolk, found_px) {
            (Some(y), Some(c)) => {
                let error_px = (c[0] - y.center_px[0]).hypot(c[1] - y.center_px[1]);
                if error_px <= y.radius_px / 2.0 {
                    Self::Hit { error_px }
                } else {
                    Self::Off { error_px }
                }
            }
            (Some(_), None) => Self::FalseRefusal,
            (None, None) => Self::Refusal,
            (None, Some(_)) => Self::AimedAtNoYolk,
        }
    }

    /// The verdict in a few words, for the image view and the miss list.
    pub fn words(&self) -> String {
        match self {
            Self::Hit { error_px } => format!("hit ({error_px:.1} px off)"),
            Self::Off { error_px } => format!("miss: off by {error_px:.1} px"),
            Self::FalseRefusal => "miss: refused although there is a yolk".into(),
            Self::Refusal => "correct refusal (no yolk)".into(),
            Self::AimedAtNoYolk => "miss: aimed at an image with no yolk".into(),
        }
    }
}

/// Counts over a group of labelled images.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    /// Labelled images replayed.
    pub images: usize,
    /// Of these, images with a yolk circle.
    pub labelled_yolks: usize,
    /// Yolks found with the centre within half the labelled radius.
    pub hits: usize,
    /// `hits / labelled_yolks`; `None` without labelled yolks.
    pub hit_rate: Option<f64>,
    /// Median centre error over the labelled yolks where something was found, px.
    pub median_error_px: Option<f64>,
    /// The same in µm, when the pixel scale is known.
    pub median_error_um: Option<f64>,
    /// Labelled yolks where the detector found nothing.
    pub false_refusals: usize,
    /// `yolk: null` images.
    pub no_yolk: usize,
    /// `yolk: null` images where the detector found nothing (correct).
    pub refusals: usize,
    /// `yolk: null` images where the detector found a target.
    pub aimed_at_no_yolk: usize,
    /// Labelled images the replay could not read or process.
    pub unreadable: usize,
    #[serde(skip)]
    errors_px: Vec<f64>,
}

impl Tally {
    fn add(&mut self, label: &YolkLabel, verdict: Option<&Verdict>) {
        self.images += 1;
        if label.yolk.is_some() {
            self.labelled_yolks += 1;
        } else {
            self.no_yolk += 1;
        }
        match verdict {
            None => self.unreadable += 1,
            Some(Verdict::Hit { error_px }) => {
                self.hits += 1;
                self.errors_px.push(*error_px);
            }
            Some(Verdict::Off { error_px }) => self.errors_px.push(*error_px),
            Some(Verdict::FalseRefusal) => self.false_refusals += 1,
            Some(Verdict::Refusal) => self.refusals += 1,
            Some(Verdict::AimedAtNoYolk) => self.aimed_at_no_yolk += 1,
        }
    }

    fn finish(&mut self, um_per_px: Option<f64>) {
        self.hit_rate =
            (self.labelled_yolks > 0).then(|| self.hits as f64 / self.labelled_yolks as f64);
        self.errors_px.sort_by(f64::total_cmp);
        self.median_error_px = median(&self.errors_px);
        self.median_error_um = self.median_error_px.zip(um_per_px).map(|(e, s)| e * s);
    }
}

/// One stage of one set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageTally {
    /// The stage bin.
    pub stage: Stage,
    /// Its counts.
    #[serde(flatten)]
    pub tally: Tally,
}

/// A labelled image the detector got wrong (or could not read).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Miss {
    /// The set (input folder name).
    pub set: String,
    /// The image's file name.
    pub file: String,
    /// Its stage bin.
    pub stage: Stage,
    /// The label is marked ambiguous.
    pub ambiguous: bool,
    /// What went wrong, in words.
    pub what: String,
    /// Centre error when something was found on a labelled yolk, px.
    pub error_px: Option<f64>,
}

/// The report of one set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetReport {
    /// The set's name (its input folder's name).
    pub set: String,
    /// The labels file used.
    pub labels: String,
    /// Every labelled image.
    pub all: Tally,
    /// Labels not marked ambiguous.
    pub clear: Tally,
    /// Labels marked ambiguous.
    pub ambiguous: Tally,
    /// Per stage bin, in stage order (bins without images left out).
    pub stages: Vec<StageTally>,
    /// Images replayed that have no label line.
    pub unlabelled: Vec<String>,
    /// Label lines whose image was not replayed.
    pub labels_without_image: Vec<String>,
    /// Lines of the labels file that could not be read (and were left out).
    pub bad_label_lines: Vec<String>,
}

/// The whole report: per set, the totals over all sets, and the misses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct YolkReport {
    /// Pixel scale for the µm columns, when known.
    pub um_per_px: Option<f64>,
    /// One entry per set.
    pub sets: Vec<SetReport>,
    /// Every labelled image of every set.
    pub total: Tally,
    /// Labels not marked ambiguous, all sets.
    pub clear: Tally,
    /// Labels marked ambiguous, all sets.
    pub ambiguous: Tally,
    /// Every miss, by set and file name.
    pub misses: Vec<Miss>,
}

/// One replayed folder and its labels.
#[derive(Debug, Clone, Copy)]
pub struct LabelledRun<'a> {
    /// The set's name (the input folder's name).
    pub set: &'a str,
    /// The replay's records.
    pub records: &'a [YolkRecord],
    /// The labels of that folder.
    pub labels: &'a Labels,
}

/// Compare each run's records with its labels; `um_per_px` adds µm to the centre errors.
pub fn yolk_report(runs: &[LabelledRun<'_>], um_per_px: Option<f64>) -> YolkReport {
    let mut report = YolkReport {
        um_per_px,
        sets: Vec::new(),
        total: Tally::default(),
        clear: Tally::default(),
        ambiguous: Tally::default(),
        misses: Vec::new(),
    };
    for run in runs {
        let mut set = SetReport {
            set: run.set.to_string(),
            labels: run.labels.path.display().to_string(),
            all: Tally::default(),
            clear: Tally::default(),
            ambiguous: Tally::default(),
            stages: Vec::new(),
            unlabelled: Vec::new(),
            labels_without_image: Vec::new(),
            bad_label_lines: run
                .labels
                .line_errors()
                .iter()
                .map(|e| e.to_string())
                .collect(),
        };
        let mut stages: Vec<StageTally> = Vec::new();
        for record in run.records {
            let file = record_file(record);
            let Some(label) = run.labels.get(file) else {
                set.unlabelled.push(file.to_string());
                continue;
            };
            let stage = Stage::of(label.hpf.or_else(|| hpf_from_file_name(file)));
            let (verdict, what) = match record {
                YolkRecord::Found { center_px, .. } => {
                    let v = Verdict::judge(label.yolk.as_ref(), Some(*center_px));
                    let what = v.words();
                    (Some(v), what)
                }
                YolkRecord::NotFound { reason, .. } => {
                    let v = Verdict::judge(label.yolk.as_ref(), None);
                    let what = format!("{} ({reason})", v.words());
                    (Some(v), what)
                }
                YolkRecord::Error { error, .. } => (None, format!("unreadable: {error}")),
            };
            let index = match stages.iter().position(|s| s.stage == stage) {
                Some(i) => i,
                None => {
                    stages.push(StageTally {
                        stage,
                        tally: Tally::default(),
                    });
                    stages.len() - 1
                }
            };
            let subset = if label.ambiguous {
                [&mut set.ambiguous, &mut report.ambiguous]
            } else {
                [&mut set.clear, &mut report.clear]
            };
            let tallies = [&mut set.all, &mut report.total, &mut stages[index].tally];
            for tally in tallies.into_iter().chain(subset) {
                tally.add(label, verdict.as_ref());
            }
            if !matches!(verdict, Some(Verdict::Hit { .. } | Verdict::Refusal)) {
                let error_px = match verdict {
                    Some(Verdict::Off { error_px }) => Some(error_px),
                    _ => None,
                };
                report.misses.push(Miss {
                    set: set.set.clone(),
                    file: file.to_string(),
                    stage,
                    ambiguous: label.ambiguous,
                    what,
                    error_px,
                });
            }
        }
        let replayed: std::collections::HashSet<&str> =
            run.records.iter().map(record_file).collect();
        set.labels_without_image = run
            .labels
            .labels
            .iter()
            .filter(|l| !replayed.contains(l.file.as_str()))
            .map(|l| l.file.clone())
            .collect();
        stages.sort_by_key(|s| s.stage);
        for s in &mut stages {
            s.tally.finish(um_per_px);
        }
        for t in [&mut set.all, &mut set.clear, &mut set.ambiguous] {
            t.finish(um_per_px);
        }
        set.stages = stages;
        report.sets.push(set);
    }
    for t in [&mut report.total, &mut report.clear, &mut report.ambiguous] {
        t.finish(um_per_px);
    }
    report
}

/// The report as a table for the terminal: per set one row per stage, then clear, ambiguous and
/// all labels; the totals over all sets when there are several; the misses.
impl std::fmt::Display for YolkReport {
    fn fmt(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let header = format!(
            "{:<12} {:>6} {:>6} {:>5} {:>8} {:>8} {:>8} {:>7} {:>7} {:>8} {:>7} {:>6}",
            "",
            "images",
            "yolks",
            "hits",
            "hit rate",
            "med. px",
            "med. µm",
            "false",
            "no yolk",
            "refused",
            "aimed",
            "unread"
        );
        let note = "false = refused with a yolk labelled; refused = correct refusals on \
                    `yolk: null`; aimed = a target found on `yolk: null`";
        for set in &self.sets {
            writeln!(out, "set {} (labels {})", set.set, set.labels)?;
            writeln!(out, "{header}")?;
            for s in &set.stages {
                writeln!(out, "{}", row(&format!("{} hpf", s.stage.name()), &s.tally))?;
            }
            writeln!(out, "{}", row("clear", &set.clear))?;
            writeln!(out, "{}", row("ambiguous", &set.ambiguous))?;
            writeln!(out, "{}", row("all", &set.all))?;
            if !set.unlabelled.is_empty() {
                writeln!(
                    out,
                    "{} images without a label line: {}",
                    set.unlabelled.len(),
                    set.unlabelled.join(", ")
                )?;
            }
            if !set.labels_without_image.is_empty() {
                writeln!(
                    out,
                    "{} label lines without an image: {}",
                    set.labels_without_image.len(),
                    set.labels_without_image.join(", ")
                )?;
            }
            for bad in &set.bad_label_lines {
                writeln!(out, "left out: {bad}")?;
            }
        }
        if self.sets.len() > 1 {
            writeln!(out, "all sets")?;
            writeln!(out, "{header}")?;
            writeln!(out, "{}", row("clear", &self.clear))?;
            writeln!(out, "{}", row("ambiguous", &self.ambiguous))?;
            writeln!(out, "{}", row("all", &self.total))?;
        }
        writeln!(out, "({note})")?;
        if self.misses.is_empty() {
            writeln!(out, "no misses")?;
        } else {
            writeln!(out, "{} misses:", self.misses.len())?;
        }
        for m in &self.misses {
            let ambiguous = if m.ambiguous { ", ambiguous" } else { "" };
            writeln!(
                out,
                "  {}/{} ({} hpf{ambiguous}): {}",
                m.set,
                m.file,
                m.stage.name(),
                m.what
            )?;
        }
        Ok(())
    }
}

impl YolkReport {
    /// Write the report as pretty JSON to `path` (atomically).
    pub fn write_json(&self, path: &Path) -> Result<(), super::ReplayError> {
        let output = |source| super::ReplayError::Output {
            path: path.to_path_buf(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| output(e.into()))?;
        crate::atomic_file::write_atomic(path, format!("{text}\n").as_bytes()).map_err(output)
    }
}

/// Where the JSON report of a replay written to `out` goes: `results.jsonl` →
/// `results.report.json`, next to it.
pub fn report_path(out: &Path) -> std::path::PathBuf {
    out.with_extension("report.json")
}

fn row(name: &str, t: &Tally) -> String {
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or_else(|| "-".into(), f);
    format!(
        "{:<12} {:>6} {:>6} {:>5} {:>8} {:>8} {:>8} {:>7} {:>7} {:>8} {:>7} {:>6}",
        name,
        t.images,
        t.labelled_yolks,
        t.hits,
        opt(t.hit_rate, &|r| format!("{:.1} %", r * 100.0)),
        opt(t.median_error_px, &|e| format!("{e:.1}")),
        opt(t.median_error_um, &|e| format!("{e:.0}")),
        t.false_refusals,
        t.no_yolk,
        t.refusals,
        t.aimed_at_no_yolk,
        t.unreadable
    )
}

fn record_file(record: &YolkRecord) -> &str {
    match record {
        YolkRecord::Found { file, .. }
        | YolkRecord::NotFound { file, .. }
        | YolkRecord::Error { file, .. } => file,
    }
}

/// The median of sorted values (the mean of the middle two for an even count).
fn median(sorted: &[f64]) -> Option<f64> {
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some((sorted[n / 2 - 1] + sorted[n / 2]) / 2.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::labels::parse_labels;

    const LABELS: &str = r#"{"file": "6hpf_a.png", "hpf": 6, "yolk": {"center_px": [100.0, 100.0], "radius_px": 40.0}}
{"file": "8hpf_b.png", "yolk": {"center_px": [50.0, 50.0], "radius_px": 40.0}}
{"file": "20hpf_c.png", "yolk": {"center_px": [30.0, 30.0], "radius_px": 30.0}, "ambiguous": true}
{"file": "22hpf_d.png", "yolk": {"center_px": [60.0, 60.0], "radius_px": 30.0}}
{"file": "31hpf_e.png", "yolk": null, "reason": "opaque", "ambiguous": true}
{"file": "33hpf_f.png", "yolk": null, "reason": "dead"}
{"file": "x.png", "hpf": 60, "yolk": {"center_px": [10.0, 10.0], "radius_px": 10.0}}
{"file": "y.png", "yolk": {"center_px": [10.0, 10.0], "radius_px": 10.0}}
{"file": "gone.png", "yolk": {"center_px": [1.0, 1.0], "radius_px": 1.0}}
not json
"#;

    fn found(file: &str, x: f64, y: f64) -> YolkRecord {
        YolkRecord::Found {
            file: file.into(),
            found: true,
            center_px: [x, y],
            radius_px: 30.0,
            roi: [0, 0, 10, 10],
            ms: 1.0,
        }
    }

    fn not_found(file: &str) -> YolkRecord {
        YolkRecord::NotFound {
            file: file.into(),
            found: false,
            reason: "no region".into(),
            ms: 1.0,
        }
    }

    fn records() -> Vec<YolkRecord> {
        vec![
            found("6hpf_a.png", 103.0, 104.0), // 5 px: hit
            found("8hpf_b.png", 80.0, 50.0),   // 30 px > 20: off
            not_found("20hpf_c.png"),          // false refusal, ambiguous
            found("22hpf_d.png", 60.0, 61.0),  // 1 px: hit
            not_found("31hpf_e.png"),          // correct refusal, ambiguous
            found("33hpf_f.png", 5.0, 5.0),    // aimed at no yolk
            found("x.png", 10.0, 15.0),        // 5 px = r/2: hit (bound inclusive)
            YolkRecord::Error {
                file: "y.png".into(),
                error: "corrupt".into(),
            },
            found("z.png", 1.0, 1.0), // unlabelled
        ]
    }

    #[test]
    fn golden_report_counts_per_stage_and_apart_for_ambiguous_labels() {
        let labels = parse_labels(Path::new("lab/labels.jsonl"), LABELS);
        let records = records();
        let run = LabelledRun {
            set: "lab",
            records: &records,
            labels: &labels,
        };
        let report = yolk_report(&[run], Some(9.0));
        let set = &report.sets[0];
        let t = &set.all;
        assert_eq!(
            (t.images, t.labelled_yolks, t.hits, t.false_refusals),
            (8, 6, 3, 1)
        );
        assert_eq!(
            (t.no_yolk, t.refusals, t.aimed_at_no_yolk, t.unreadable),
            (2, 1, 1, 1)
        );
        assert_eq!(t.hit_rate, Some(0.5));
        // Errors over found labelled yolks: 5, 30, 1, 5 → median 5.
        assert_eq!(t.median_error_px, Some(5.0));
        assert_eq!(t.median_error_um, Some(45.0));
        assert_eq!(report.total, set.all);
        let a = &set.ambiguous;
        assert_eq!(
            (
                a.images,
                a.labelled_yolks,
                a.hits,
                a.false_refusals,
                a.refusals
            ),
            (2, 1, 0, 1, 1)
        );
        let c = &set.clear;
        assert_eq!(
            (c.images, c.hits, c.aimed_at_no_yolk, c.unreadable),
            (6, 3, 1, 1)
        );
        let stages: Vec<(&str, usize, usize)> = set
            .stages
            .iter()
            .map(|s| (s.stage.name(), s.tally.images, s.tally.hits))
            .collect();
        assert_eq!(
            stages,
            [
                ("5-10", 2, 1),
                ("11-24", 2, 1),
                ("25-50", 2, 0),
                (">50", 1, 1),
                ("unknown", 1, 0)
            ]
        );
        assert_eq!(set.unlabelled, ["z.png"]);
        assert_eq!(set.labels_without_image, ["gone.png"]);
        assert_eq!(set.bad_label_lines.len(), 1);
        assert!(set.bad_label_lines[0].contains("line 10"));
        let missed: Vec<&str> = report.misses.iter().map(|m| m.file.as_str()).collect();
        assert_eq!(
            missed,
            ["8hpf_b.png", "20hpf_c.png", "33hpf_f.png", "y.png"]
        );
        assert_eq!(report.misses[0].error_px, Some(30.0));
        assert!(report.misses[1].what.contains("(no region)"));
        let table = report.to_string();
        assert!(
            table.contains("set lab (labels lab/labels.jsonl)"),
            "{table}"
        );
        assert!(table.contains("50.0 %"), "{table}");
        assert!(
            table.contains("lab/33hpf_f.png (25-50 hpf): miss: aimed at"),
            "{table}"
        );
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["sets"][0]["stages"][0]["stage"], "5-10");
        assert_eq!(json["sets"][0]["stages"][0]["hits"], 1);
        assert_eq!(json["total"]["median_error_um"], 45.0);
    }

    #[test]
    fn without_a_scale_there_are_no_micrometres_and_empty_groups_have_no_rate() {
        let labels = parse_labels(Path::new("l.jsonl"), LABELS);
        let records = [not_found("31hpf_e.png")];
        let run = LabelledRun {
            set: "s",
            records: &records,
            labels: &labels,
        };
        let report = yolk_report(&[run, run], None);
        assert_eq!(report.total.images, 2, "two sets add up");
        assert_eq!(report.total.hit_rate, None);
        assert_eq!(report.total.median_error_um, None);
        assert!(report.misses.is_empty());
        assert!(report.to_string().contains("all sets"));
    }

    #[test]
    fn stage_bins_and_verdicts() {
        let bins: Vec<Stage> = [
            None,
            Some(4.0),
            Some(5.0),
            Some(10.0),
            Some(10.5),
            Some(24.0),
            Some(50.0),
            Some(51.0),
        ]
        .into_iter()
        .map(Stage::of)
        .collect();
        use Stage::*;
        assert_eq!(
            bins,
            [
                Unknown, Before5, Hpf5To10, Hpf5To10, Hpf11To24, Hpf11To24, Hpf25To50, After50
            ]
        );
        let yolk = CirclePx {
            center_px: [0.0, 0.0],
            radius_px: 10.0,
        };
        assert_eq!(
            Verdict::judge(Some(&yolk), Some([3.0, 4.0])),
            Verdict::Hit { error_px: 5.0 }
        );
        assert_eq!(
            Verdict::judge(Some(&yolk), Some([6.0, 0.0])),
            Verdict::Off { error_px: 6.0 }
        );
        assert_eq!(Verdict::judge(Some(&yolk), None), Verdict::FalseRefusal);
        assert_eq!(Verdict::judge(None, None), Verdict::Refusal);
        assert_eq!(
            Verdict::judge(None, Some([0.0, 0.0])),
            Verdict::AimedAtNoYolk
        );
        assert_eq!(median(&[1.0, 2.0, 3.0, 10.0]), Some(2.5));
        assert_eq!(
            report_path(Path::new("/t/results.jsonl")),
            Path::new("/t/results.report.json")
        );
    }
}
