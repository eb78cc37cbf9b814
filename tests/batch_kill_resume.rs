//! Resume proven against physical injections (issue 10 item 6). The simulated injector appends
//! and syncs every trigger pulse to a file before the injection time elapses, so the count of
//! physical injections lives outside the killed processes. The headless batch is killed with
//! SIGKILL at least 20 times at random points (seeded), on a small layout paced to span seconds
//! of real time, and resumed with `--resume last` until the run finishes. From the pulse file:
//! at most one injection per groove, every pulse's groove is `injected` or `uncertain` (a cut-off
//! injection is never skipped, failed or repeated), every `injected` row has its pulse, and
//! every groove has exactly one row. A resumed run goes on with the points and parameters it
//! started with, even after B is taught anew; a groove whose camera failed before the needle
//! went down is tried once more.

use microinject::devices::{DeviceError, Frame};
use microinject::layout::MamLayout;
use microinject::rig::file::RigFile;
use microinject::runtime::headless::{open_headless_rig, stored_setup, yolk_params_at};
use microinject::sim::devices::SimRigConfig;
use microinject::sim::devices::pulse_log::{Pulse, PulseLog};
use microinject::store::{Journal, Outcome, RunId, TaughtBy};
use microinject::tasks::Cancel;
use microinject::workflow::DEFAULT_OBJECTIVE;
use microinject::workflow::batch::{
    AutoJudge, BatchIo, BatchParams, RunLabels, run_batch, start_run,
};
use microinject::workflow::frames::FrameSource;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const KILLS: usize = 20;
/// Kills go on past [`KILLS`] until one has landed mid-injection, up to this many.
const MAX_KILLS: usize = 80;
/// Real time slept after each physical step: five per injected groove, so a groove takes about
/// 0.65 s of real time, a run of the 24-groove layout about 16 s, and kills 50–1500 ms after a
/// process started (about 0.5 s of it logging in and opening the rig) land in every step.
const PACE_MS: &str = "100";
const SEED: &str = "3";
const USER: &str = "kim";
const PASSWORD: &str = "two-days-post-fertilisation";
/// How far the re-taught B lies from the B the run started with (y, µm).
const RETAUGHT_DY_UM: f64 = 400.0;

/// Three rows of eight: embryos on the left, larvae head up and head down on the right.
const LAYOUT: &str = r#"
name = "kill-resume 3 x 8"
rows = 3
columns = 8
pitch_x_um = 4000.0
pitch_y_um = 4000.0

[[zones]]
kind = "embryo"
rows = [1, 3]
columns = [1, 4]
groove = { width_um = 1500.0, length_um = 1500.0 }

[[zones]]
kind = "larva-head-up"
rows = [1, 1]
columns = [5, 8]
groove = { width_um = 900.0, length_um = 3400.0 }

[[zones]]
kind = "larva-head-down"
rows = [2, 3]
columns = [5, 8]
groove = { width_um = 900.0, length_um = 3400.0 }
"#;

/// The files of one experiment, all in a temporary folder.
struct Bench {
    dir: tempfile::TempDir,
    users: PathBuf,
    journal: PathBuf,
    rig: PathBuf,
    layout: PathBuf,
    pulses: PathBuf,
}

impl Bench {
    /// Layout, a simulated rig whose injector logs its pulses, an operator, and the rig
    /// calibrated with B found in the image (`microinject calibrate`).
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let layout = dir.path().join("layout.toml");
        std::fs::write(&layout, LAYOUT).unwrap();
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/rig-sim.toml");
        let rig_text = std::fs::read_to_string(shipped).unwrap().replace(
            "[injector]\ndriver = \"sim\"\n",
            "[injector]\ndriver = \"sim\"\npulse_log = \"pulses.jsonl\"\n",
        );
        assert!(
            rig_text.contains("pulse_log"),
            "the rig file has an injector table"
        );
        let rig = dir.path().join("rig.toml");
        std::fs::write(&rig, rig_text).unwrap();
        let bench = Bench {
            users: dir.path().join("users.toml"),
            journal: dir.path().join("journal.db"),
            pulses: dir.path().join("pulses.jsonl"),
            rig,
            layout,
            dir,
        };
        let mut add = bench.command(&["user", "--users"]);
        add.arg(&bench.users)
            .args(["add", USER, "--role", "operator", "--password-stdin"]);
        bench.expect_success(add, "user add");
        let mut calibrate = bench.command(&["calibrate"]);
        bench.rig_args(&mut calibrate);
        bench.expect_success(calibrate, "calibrate");
        bench
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_microinject"));
        c.args(args)
            .current_dir(self.dir.path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null());
        c
    }

    fn rig_args(&self, c: &mut Command) {
        c.args(["--user", USER, "--seed", SEED])
            .arg("--users")
            .arg(&self.users)
            .arg("--journal")
            .arg(&self.journal)
            .arg("--rig")
            .arg(&self.rig)
            .arg("--layout")
            .arg(&self.layout);
    }

    /// Start `c` with its stderr in `log` and the password on its stdin.
    fn spawn(&self, mut c: Command, log: &Path) -> Child {
        c.stderr(std::fs::File::create(log).unwrap());
        let mut child = c.spawn().unwrap();
        if let Some(mut stdin) = child.stdin.take() {
            // A process killed before it read the password closes the pipe: not an error here.
            let _ = writeln!(stdin, "{PASSWORD}");
        }
        child
    }

    fn expect_success(&self, c: Command, what: &str) {
        let log = self
            .dir
            .path()
            .join(format!("{}.stderr", what.replace(' ', "-")));
        let status = self.spawn(c, &log).wait().unwrap();
        let stderr = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(status.success(), "{what}: {status}\n{stderr}");
    }

    /// `microinject batch`, resuming the newest interrupted run when `resume`.
    fn batch(&self, resume: bool) -> Command {
        let mut c = self.command(&["batch", "--pace-ms", PACE_MS]);
        self.rig_args(&mut c);
        if resume {
            c.args(["--resume", "last"]);
        }
        c
    }

    fn journal(&self) -> Journal {
        Journal::open(&self.journal).unwrap()
    }

    fn pulses(&self) -> Vec<Pulse> {
        PulseLog::read(&self.pulses).unwrap()
    }

    /// The journal's label of the rig (its file), under which B is taught.
    fn rig_label(&self) -> String {
        RigFile::load(&self.rig).unwrap().path.display().to_string()
    }
}

/// The microscope camera with one frame lost: grab number `fail_on` of the session fails, as an
/// unplugged camera would.
struct CameraFailsOnce<'a> {
    inner: &'a mut dyn FrameSource,
    grabs: usize,
    fail_on: usize,
}

impl FrameSource for CameraFailsOnce<'_> {
    fn frame_after(&mut self, t: Duration, cancel: &Cancel) -> Result<Frame, DeviceError> {
        self.grabs += 1;
        if self.grabs == self.fail_on {
            return Err(DeviceError::Failed {
                device: "microscope camera (test)".into(),
                operation: "grab",
                reason: "cable pulled by the test".into(),
            });
        }
        self.inner.frame_after(t, cancel)
    }
}

/// Start the run in this process, as `microinject batch` does, with a camera that fails on the
/// first frame: groove (1, 1) fails before the needle went down and the run is interrupted.
fn first_session_with_a_camera_failure(b: &Bench) -> RunId {
    let mut journal = b.journal();
    let (scale, points) = stored_setup(&journal, &b.rig_label(), DEFAULT_OBJECTIVE).unwrap();
    let layout = MamLayout::load(&b.layout).unwrap();
    let seed = SEED.parse().unwrap();
    let mut opened = open_headless_rig(&b.rig, &layout, seed, points).unwrap();
    let params = BatchParams::new(
        points,
        scale,
        yolk_params_at(&scale),
        b.journal.with_extension("images"),
    );
    let layout_path = std::fs::canonicalize(&b.layout).unwrap();
    let label = opened.label.clone();
    let labels = RunLabels {
        layout_path: &layout_path,
        rig: &label,
        seed,
        operator: USER,
    };
    let job = start_run(&mut journal, layout, &labels, &mut opened.rig, &params).unwrap();
    let mut frames = CameraFailsOnce {
        inner: &mut opened.frames,
        grabs: 0,
        fail_on: 1,
    };
    let io = BatchIo {
        rig: &mut opened.rig,
        frames: &mut frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |_| {},
    };
    let e = run_batch(&job, &params, io, &Cancel::never()).expect_err("the camera failed");
    assert!(e.to_string().contains("cable pulled"), "{e}");
    let rows = journal.attempts(job.run).unwrap();
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(
        (rows[0].m, rows[0].n, rows[0].outcome),
        (1, 1, Outcome::Failed)
    );
    job.run
}

/// The groove under the needle tip when `p` started (the simulator's geometry: the stage names
/// the dish point on the optical axis, the tip is given relative to the axis).
fn groove_of(p: &Pulse, layout: &MamLayout) -> (u32, u32) {
    let origin = SimRigConfig::default().dish_origin_um;
    let tip = p.needle_tip_rel_axis_um;
    let dish = [
        p.stage_um[0] - origin[0] + tip[0],
        p.stage_um[1] - origin[1] + tip[1],
    ];
    layout
        .well_under_axis(dish)
        .unwrap_or_else(|| panic!("a pulse outside every groove: {p:?}"))
}

/// Where a kill landed, as the journal and the pulse file show it afterwards.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum KillPhase {
    /// Nothing recorded by this process yet: login, rig start, needle to A, the stage to the
    /// next groove, its recognition and centring.
    StartUp,
    /// After this process recorded an outcome, no injection open: needle rising to A, stage
    /// moving on, the next recognition and centring.
    BetweenInjections,
    /// The intent was recorded, the needle on its way down or at B, no trigger pulse yet.
    NeedleDown,
    /// The trigger pulse was sent and the injection not confirmed in the journal.
    MidInjection,
}

impl KillPhase {
    fn words(self) -> &'static str {
        match self {
            KillPhase::StartUp => {
                "before the process recorded anything (login, rig start, needle to A, stage to \
                 the next groove, recognition, centring)"
            }
            KillPhase::BetweenInjections => {
                "after an outcome, no injection open (needle rising to A, stage moving on, \
                 recognition, centring)"
            }
            KillPhase::NeedleDown => "needle going down to B, intent recorded, no pulse yet",
            KillPhase::MidInjection => "mid-injection: pulse sent, not confirmed",
        }
    }
}

/// The grooves' rows as a resume will see them (an open intent counts as uncertain).
fn settled_rows(journal: &Journal, run: Option<RunId>) -> Vec<Row> {
    let Some(run) = run else { return Vec::new() };
    journal
        .attempts(run)
        .unwrap()
        .iter()
        .map(|a| {
            let outcome = match a.outcome {
                Outcome::Intent => Outcome::Uncertain,
                o => o,
            };
            (a.m, a.n, outcome.as_str(), a.tries)
        })
        .collect()
}

/// The newest interrupted run, if any.
fn interrupted(journal: &Journal) -> Option<RunId> {
    journal.interrupted_runs().unwrap().first().map(|r| r.id)
}

/// The grooves whose intent is open (no outcome yet).
fn open_intents(journal: &Journal, run: Option<RunId>) -> HashSet<(u32, u32)> {
    let rows = run
        .map(|r| journal.attempts(r).unwrap())
        .unwrap_or_default();
    rows.iter()
        .filter(|a| a.outcome == Outcome::Intent)
        .map(|a| (a.m, a.n))
        .collect()
}

/// A journal row as the kill classification compares it: (M, N, outcome, tries).
type Row = (u32, u32, &'static str, u32);

/// Where the kill of a process landed: `before` is what the journal held when it started and
/// `open_before` the intents the previous kill left open; `new_pulses` what it triggered.
/// With the groove whose intent it left open, if any.
fn classify(
    journal: &Journal,
    run: Option<RunId>,
    (before, open_before): (&[Row], &HashSet<(u32, u32)>),
    new_pulses: &[Pulse],
    layout: &MamLayout,
) -> (KillPhase, Option<(u32, u32)>) {
    if let Some(&open) = open_intents(journal, run).difference(open_before).next() {
        let pulsed = new_pulses.iter().any(|p| groove_of(p, layout) == open);
        let phase = if pulsed {
            KillPhase::MidInjection
        } else {
            KillPhase::NeedleDown
        };
        return (phase, Some(open));
    }
    if new_pulses.is_empty() && settled_rows(journal, run) == before {
        (KillPhase::StartUp, None)
    } else {
        (KillPhase::BetweenInjections, None)
    }
}

/// At least [`KILLS`], and on until one landed mid-injection (at most [`MAX_KILLS`]).
fn more_kills_needed(kills: &[(u64, KillPhase)]) -> bool {
    let mid = kills.iter().any(|k| k.1 == KillPhase::MidInjection);
    kills.len() < KILLS || (kills.len() < MAX_KILLS && !mid)
}

/// The injection point B a run was started with (its journal parameter).
fn stored_b(journal: &Journal, run: RunId) -> [f64; 3] {
    let info = journal.run(run).unwrap();
    let (_, value) = info
        .run
        .parameters
        .iter()
        .find(|(name, _)| name == "injection_point_um")
        .expect("the run stored B");
    serde_json::from_str(value).unwrap()
}

#[test]
fn killed_batches_resume_without_a_second_or_a_lost_injection() {
    let started = Instant::now();
    let b = Bench::new();
    let layout = MamLayout::load(&b.layout).unwrap();
    let wells: HashSet<(u32, u32)> = layout.wells().map(|w| (w.m, w.n)).collect();
    let first_run = first_session_with_a_camera_failure(&b);
    // Each run with the index of its first pulse in the file and its parameters at start.
    let mut runs: BTreeMap<RunId, (usize, Vec<(String, String)>)> = BTreeMap::new();
    runs.insert(
        first_run,
        (0, b.journal().run(first_run).unwrap().run.parameters),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
    let mut kills: Vec<(u64, KillPhase)> = Vec::new();
    // The grooves whose injection a kill cut off after the pulse.
    let mut cut_off_by_kill: Vec<(RunId, (u32, u32))> = Vec::new();
    let mut retaught = false;
    let mut sessions = 0;
    loop {
        let journal = b.journal();
        let resume = interrupted(&journal);
        let before = settled_rows(&journal, resume);
        let open_before = open_intents(&journal, resume);
        drop(journal);
        let pulses_before = b.pulses().len();
        let killing = more_kills_needed(&kills);
        sessions += 1;
        let log = b.dir.path().join(format!("session-{sessions}.stderr"));
        let mut child = b.spawn(b.batch(resume.is_some()), &log);
        let mut killed_after = None;
        if killing {
            let ms = rng.random_range(50..=1500);
            std::thread::sleep(Duration::from_millis(ms));
            if child.try_wait().unwrap().is_none() {
                child.kill().unwrap();
                killed_after = Some(ms);
            }
        }
        let status = child.wait().unwrap();
        // A process that ended on its own just before the kill finished the run.
        let killed_after = killed_after.filter(|_| !status.success());
        let journal = b.journal();
        let pulses = b.pulses();
        let run = resume.or_else(|| {
            let next = runs.keys().last().map_or(1, |r| r + 1);
            journal.run(next).is_ok().then_some(next)
        });
        if let Some(run) = run {
            let start = runs.get(&run).map_or(pulses_before, |r| r.0);
            let parameters = journal.run(run).unwrap().run.parameters;
            let at_start = &runs.entry(run).or_insert((start, parameters.clone())).1;
            assert_eq!(
                &parameters, at_start,
                "run {run}: a resume changed its parameters"
            );
        }
        match killed_after {
            Some(ms) => {
                let (phase, open) = classify(
                    &journal,
                    run,
                    (&before, &open_before),
                    &pulses[pulses_before..],
                    &layout,
                );
                kills.push((ms, phase));
                if let (KillPhase::MidInjection, Some(run), Some(groove)) = (phase, run, open) {
                    cut_off_by_kill.push((run, groove));
                }
            }
            None => {
                let stderr = std::fs::read_to_string(&log).unwrap_or_default();
                assert!(status.success(), "session {sessions}: {status}\n{stderr}");
                assert!(
                    interrupted(&journal).is_none(),
                    "an exit 0 finishes the run"
                );
            }
        }
        if !retaught && !pulses.is_empty() {
            // Teach B anew 400 µm off: the interrupted run must go on with the B it started with.
            let [x, y, z] = stored_b(&journal, first_run);
            let mut j = b.journal();
            let moved = [x, y + RETAUGHT_DY_UM, z];
            j.save_injection_point(
                &b.rig_label(),
                DEFAULT_OBJECTIVE,
                USER,
                TaughtBy::Hand,
                moved,
            )
            .unwrap();
            retaught = true;
        }
        if !more_kills_needed(&kills) && interrupted(&journal).is_none() {
            break;
        }
        assert!(sessions < MAX_KILLS + 10, "the runs never completed");
    }

    let journal = b.journal();
    let pulses = b.pulses();
    let starts: Vec<(RunId, usize)> = runs.iter().map(|(r, (s, _))| (*r, *s)).collect();
    let first_tip = pulses
        .first()
        .expect("at least one pulse")
        .needle_tip_rel_axis_um;
    let b_first = stored_b(&journal, first_run);
    let mut cut_off = 0;
    let mut never_triggered = 0;
    for (i, &(run, start)) in starts.iter().enumerate() {
        let end = starts.get(i + 1).map_or(pulses.len(), |s| s.1);
        let info = journal.run(run).unwrap();
        assert!(info.finished_unix_s.is_some(), "run {run} finished");
        let rows = journal.attempts(run).unwrap();
        let by_groove: HashMap<(u32, u32), _> = rows.iter().map(|a| ((a.m, a.n), a)).collect();
        assert_eq!(
            rows.len(),
            by_groove.len(),
            "run {run}: a groove has two rows"
        );
        assert_eq!(rows.len(), wells.len(), "run {run}: nothing lost");
        assert_eq!(by_groove.keys().copied().collect::<HashSet<_>>(), wells);
        let mut pulsed: HashMap<(u32, u32), usize> = HashMap::new();
        let shift = {
            let b_run = stored_b(&journal, run);
            [
                b_run[0] - b_first[0],
                b_run[1] - b_first[1],
                b_run[2] - b_first[2],
            ]
        };
        for p in &pulses[start..end] {
            let groove = groove_of(p, &layout);
            *pulsed.entry(groove).or_default() += 1;
            let row = by_groove[&groove];
            assert!(
                matches!(row.outcome, Outcome::Injected | Outcome::Uncertain),
                "run {run} M{} N{}: pulsed but {:?}",
                groove.0,
                groove.1,
                row.outcome
            );
            for axis in 0..3 {
                let want = first_tip[axis] + shift[axis];
                assert!(
                    (p.needle_tip_rel_axis_um[axis] - want).abs() < 1.0,
                    "run {run} M{} N{}: tip {:?} not at the run's stored B (tip {want} on axis {axis})",
                    groove.0,
                    groove.1,
                    p.needle_tip_rel_axis_um
                );
            }
        }
        for (groove, count) in &pulsed {
            assert_eq!(
                *count, 1,
                "run {run} {groove:?}: {count} physical injections"
            );
        }
        for a in &rows {
            assert_ne!(a.outcome, Outcome::Intent, "run {run} M{} N{}", a.m, a.n);
            assert_ne!(
                a.outcome,
                Outcome::Failed,
                "run {run} M{} N{}: failed twice",
                a.m,
                a.n
            );
            let has_pulse = pulsed.contains_key(&(a.m, a.n));
            match a.outcome {
                Outcome::Injected => {
                    assert!(
                        has_pulse,
                        "run {run} M{} N{}: injected without a pulse",
                        a.m, a.n
                    )
                }
                Outcome::Uncertain if has_pulse => cut_off += 1,
                Outcome::Uncertain => never_triggered += 1,
                _ => assert!(!has_pulse),
            }
        }
    }
    for &(run, (m, n)) in &cut_off_by_kill {
        let rows = journal.attempts(run).unwrap();
        let row = rows.iter().find(|a| (a.m, a.n) == (m, n)).unwrap();
        assert_eq!(
            row.outcome,
            Outcome::Uncertain,
            "run {run} M{m} N{n}: {}",
            row.note
        );
    }
    let retried = journal.attempts(first_run).unwrap();
    let retried = retried.iter().find(|a| (a.m, a.n) == (1, 1)).unwrap();
    assert_eq!(
        retried.tries, 2,
        "the groove the camera failed on was tried once more"
    );
    let mid = kills
        .iter()
        .filter(|k| k.1 == KillPhase::MidInjection)
        .count();
    assert!(kills.len() >= KILLS, "{} kills", kills.len());
    assert!(
        mid >= 1,
        "no kill landed mid-injection in {} kills",
        kills.len()
    );
    assert!(cut_off >= 1, "a cut-off injection is recorded as uncertain");
    let mut phases: BTreeMap<KillPhase, usize> = BTreeMap::new();
    for (_, phase) in &kills {
        *phases.entry(*phase).or_default() += 1;
    }
    println!(
        "{} kills over {sessions} processes and {} run(s) in {:.1} s; {} pulses",
        kills.len(),
        runs.len(),
        started.elapsed().as_secs_f64(),
        pulses.len()
    );
    for (phase, n) in &phases {
        println!("  {n:2} × {}", phase.words());
    }
    println!(
        "uncertain rows: {cut_off} with a pulse (cut off mid-injection), {never_triggered} \
         without (killed before the trigger); groove (1, 1): {:?} after {} tries",
        retried.outcome, retried.tries
    );
    println!("kills (ms after start, phase): {kills:?}");
}
