//! `microinject bench soak` (issue 13 item 2, "long runs stay flat"): the night a lab leaves the
//! rig running. Set up once as on day one (visual calibration, B found in the image), then whole
//! MAMs one after the other (seed 001 Fig. 6 over every groove of Fig. 5), each a fresh dish on
//! the same rig file, in one process on one journal and in virtual rig time. The resident memory
//! of the process is read after every sample; at the end the journal is checked by SQLite
//! (`PRAGMA integrity_check`) and its outcome rows counted.

use crate::layout::MamLayout;
use crate::runtime::headless::{open_headless_rig, set_up_by_vision, stored_setup, yolk_params_at};
use crate::store::{Journal, Outcome};
use crate::tasks::Cancel;
use crate::workflow::DEFAULT_OBJECTIVE;
use crate::workflow::InjectionPoints;
use crate::workflow::batch::{
    AutoJudge, BatchEvent, BatchIo, BatchParams, RunLabels, run_batch, start_run,
};
use std::path::Path;
use std::time::Instant;

/// What a soak measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SoakReport {
    /// MAMs run.
    pub mams: usize,
    /// Grooves per MAM.
    pub samples_per_mam: usize,
    /// Resident memory after each sample, KiB, in the order they were done.
    pub rss_kib: Vec<u64>,
    /// Resident memory before the first run (after the set-up), KiB.
    pub rss_before_kib: u64,
    /// SQLite's words on the journal after the last run (`ok` when it is sound).
    pub integrity: String,
    /// Grooves of all runs with an outcome in the journal (neither missing nor still `intent`).
    pub outcomes: usize,
    /// Runs the journal marks complete.
    pub finished_runs: usize,
    /// Rig time of all runs, s.
    pub rig_time_s: f64,
    /// Wall time of all runs (set-up excluded), s.
    pub wall_s: f64,
}

impl SoakReport {
    /// Resident memory after sample `n` (1-based), KiB.
    pub fn rss_after_kib(&self, n: usize) -> Option<u64> {
        n.checked_sub(1).and_then(|i| self.rss_kib.get(i)).copied()
    }

    /// Growth of resident memory from the end of the first MAM to the last sample, KiB (the
    /// issue's figure: from sample 88 to 880 with the seed's layout).
    pub fn growth_kib(&self) -> Option<i64> {
        let first = self.rss_after_kib(self.samples_per_mam)?;
        let last = *self.rss_kib.last()?;
        Some(last as i64 - first as i64)
    }
}

impl std::fmt::Display for SoakReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mib = |kib: u64| kib as f64 / 1024.0;
        let n = self.rss_kib.len();
        writeln!(
            f,
            "{} MAMs x {} grooves = {n} samples on one journal, virtual rig time: {:.1} s of rig time in {:.1} s wall ({:.3} s wall per sample)",
            self.mams,
            self.samples_per_mam,
            self.rig_time_s,
            self.wall_s,
            self.wall_s / n.max(1) as f64
        )?;
        writeln!(
            f,
            "resident memory: {:.1} MiB after set-up",
            mib(self.rss_before_kib)
        )?;
        for mam in 1..=self.mams {
            let i = mam * self.samples_per_mam;
            if let Some(kib) = self.rss_after_kib(i) {
                writeln!(f, "  after sample {i:4} (MAM {mam:2}): {:.1} MiB", mib(kib))?;
            }
        }
        let peak = self.rss_kib.iter().copied().max().unwrap_or(0);
        writeln!(f, "  peak {:.1} MiB", mib(peak))?;
        if let Some(growth) = self.growth_kib() {
            writeln!(
                f,
                "growth from sample {} to {n}: {:+.1} MiB",
                self.samples_per_mam,
                growth as f64 / 1024.0
            )?;
        }
        writeln!(
            f,
            "journal: integrity_check = {}; {} grooves with an outcome; {} of {} runs complete",
            self.integrity, self.outcomes, self.finished_runs, self.mams
        )
    }
}

/// Resident memory of this process (VmRSS of `/proc/self/status`), KiB.
pub fn resident_kib() -> std::io::Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status")?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
        .ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "/proc/self/status: no VmRSS line in kB",
            )
        })
}

/// Soak `mams` whole MAMs of `layout_path` on `rig_file` into the journal at `journal_path`
/// (dish `seed` for the set-up and the first MAM, `seed + i` for the i-th after), keeping the
/// images of skipped grooves under `images`.
pub fn soak(
    rig_file: &Path,
    layout_path: &Path,
    mams: usize,
    seed: u64,
    journal_path: &Path,
    images: &Path,
) -> anyhow::Result<SoakReport> {
    let layout = MamLayout::load(layout_path)?;
    let mut journal = Journal::open(journal_path)?;
    let start = InjectionPoints::from_injection_point([0.0; 3]);
    let mut opened = open_headless_rig(rig_file, &layout, seed, start)?;
    set_up_by_vision(
        &mut opened,
        &layout,
        &mut journal,
        DEFAULT_OBJECTIVE,
        "soak",
    )?;
    let label = opened.label.clone();
    drop(opened);
    let (scale, points) = stored_setup(&journal, &label, DEFAULT_OBJECTIVE)?;
    let params = BatchParams::new(points, scale, yolk_params_at(&scale), images.to_path_buf());
    let rss_before_kib = resident_kib()?;
    let mut rss_kib = Vec::with_capacity(mams * layout.wells().count());
    let mut rss_error = None;
    let mut runs = Vec::with_capacity(mams);
    let mut rig_time_s = 0.0;
    let wall = Instant::now();
    for i in 0..mams {
        let dish = seed + i as u64;
        let mut opened = open_headless_rig(rig_file, &layout, dish, points)?;
        let labels = RunLabels {
            layout_path,
            rig: &opened.label,
            seed: dish,
            operator: "soak",
        };
        let job = start_run(
            &mut journal,
            layout.clone(),
            &labels,
            &mut opened.rig,
            &params,
        )?;
        let mut report = |event: BatchEvent| {
            if let BatchEvent::Outcome { .. } = event {
                match resident_kib() {
                    Ok(kib) => rss_kib.push(kib),
                    Err(e) => rss_error = Some(e),
                }
            }
        };
        let io = BatchIo {
            rig: &mut opened.rig,
            frames: &mut opened.frames,
            journal: &mut journal,
            judge: &mut AutoJudge,
            report: &mut report,
        };
        let summary = run_batch(&job, &params, io, &Cancel::never())?;
        rig_time_s += summary.session_rig_time_s;
        runs.push(job.run);
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some(e) = rss_error {
        return Err(e.into());
    }
    let mut outcomes = 0;
    let mut finished_runs = 0;
    for run in &runs {
        outcomes += journal
            .attempts(*run)?
            .iter()
            .filter(|a| a.outcome != Outcome::Intent)
            .count();
        finished_runs += usize::from(journal.run(*run)?.finished_unix_s.is_some());
    }
    Ok(SoakReport {
        mams,
        samples_per_mam: layout.wells().count(),
        rss_kib,
        rss_before_kib,
        integrity: journal.integrity_check()?,
        outcomes,
        finished_runs,
        rig_time_s,
        wall_s,
    })
}

/// `microinject bench soak`: [`soak`] in a fresh temporary folder, figures printed.
pub fn run(rig_file: &Path, layout_path: &Path, mams: usize, seed: u64) -> anyhow::Result<()> {
    let dir = super::tempfile_dir()?;
    let report = soak(
        rig_file,
        layout_path,
        mams,
        seed,
        &dir.join("soak.db"),
        &dir.join("images"),
    );
    let _ = std::fs::remove_dir_all(&dir);
    print!("{}", report?);
    Ok(())
}
