//! The command line: `gui` (default), `user`, `audit`, `bench`.

use crate::app::{AppOptions, MicroinjectApp};
use crate::auth::{UserCommand, default_users_path, run_user_command};
use crate::devices::Illumination;
use crate::runtime::RigStartOptions;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

/// The default MAM layout shipped with the app (seed 001 Fig. 4–5).
pub const DEFAULT_LAYOUT: &str = "layouts/mam-seed001.toml";

/// The default rig file: every role simulated.
pub const DEFAULT_RIG: &str = "layouts/rig-sim.toml";

/// microinject: automated vision-guided microinjection, on a simulated rig by default.
#[derive(Parser, Debug)]
#[command(version, about)]
pub struct Cli {
    /// What to run; the operator app when omitted.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Options of the operator app (also accepted without `gui`).
    #[command(flatten)]
    pub gui: GuiArgs,
}

/// Options of the operator app.
#[derive(clap::Args, Debug, Clone)]
pub struct GuiArgs {
    /// MAM layout file for the simulated dish.
    #[arg(long, default_value = DEFAULT_LAYOUT)]
    pub layout: PathBuf,
    /// Rig file: which driver plays which role, on which port (`layouts/rig-*.toml`).
    #[arg(long, default_value = DEFAULT_RIG)]
    pub rig: PathBuf,
    /// Serve the MPC-200 and BBD103 simulators on ptys inside the app, linked into this folder
    /// (use with `--rig layouts/rig-sim-pty.toml --pty-simulators /tmp/microinject-sim`).
    #[arg(long)]
    pub pty_simulators: Option<PathBuf>,
    /// Seed of the simulated dish (specimen variation and impurities).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Illumination of the simulated microscope.
    #[arg(long, value_enum, default_value_t = IlluminationArg::BrightField)]
    pub illumination: IlluminationArg,
    /// Users file (argon2 hashes); default $MICROINJECT_USERS or ~/.config/microinject/users.toml.
    #[arg(long)]
    pub users: Option<PathBuf>,
    /// Picture folder (Snap saves here).
    #[arg(long)]
    pub pictures: Option<PathBuf>,
    /// Journal of Auto microinjection runs (SQLite); default ~/.local/share/microinject/journal.db.
    #[arg(long)]
    pub journal: Option<PathBuf>,
    /// Recognition parameters (TOML); default ~/.config/microinject/yolk.toml.
    #[arg(long)]
    pub vision_config: Option<PathBuf>,
}

/// Illumination choices on the command line.
#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum IlluminationArg {
    /// Transmitted light: specimen darker than the background.
    BrightField,
    /// Dark background: specimen brighter.
    Dark,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// The operator app (the default).
    Gui(GuiArgs),
    /// Manage the users file.
    User {
        /// Users file; default as for the app.
        #[arg(long)]
        users: Option<PathBuf>,
        /// Journal whose audit trail records each change; default as for the app.
        #[arg(long)]
        journal: Option<PathBuf>,
        #[command(subcommand)]
        command: UserCommand,
    },
    /// Run a vision pipeline over a folder of recorded images, one JSON line per image.
    Replay(ReplayArgs),
    /// Write labelled frames of the simulated microscope (images, truth.jsonl, labels.jsonl).
    SimFrames {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Number of frames (they cycle over the grooves).
        #[arg(long, default_value_t = 16)]
        count: usize,
        /// Seed of the dish and the frame offsets.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Image format: png or jpg.
        #[arg(long, default_value = "png")]
        format: String,
        /// MAM layout file.
        #[arg(long, default_value = DEFAULT_LAYOUT)]
        layout: PathBuf,
        /// Frame i shows well number i·stride (a stride coprime with the well count mixes zones).
        #[arg(long, default_value_t = 1)]
        stride: usize,
        /// Share of the embryo wells holding a dead (coagulated) embryo, 0–1.
        #[arg(long, default_value_t = 0.0)]
        dead_share: f64,
        /// Pixel size of the simulated camera, µm (the frame keeps its 1280 × 1024 px, so a
        /// finer scale shows a smaller field).
        #[arg(long)]
        um_per_px: Option<f64>,
    },
    /// Auto microinjection of a whole layout without a window (seed 001 Fig. 6), journalled
    /// and resumable; needs a user (password on stdin) and a calibrated rig with B taught.
    Batch(BatchArgs),
    /// Set a rig up without a window: visual calibration of the pixel scale, then injection
    /// point B found in the image; both stored in the journal for the rig and objective.
    Calibrate(RigArgs),
    /// The journal's audit trail (issue 13 item 4): who changed what, when, old and new value;
    /// printed, or written as CSV.
    Audit(crate::store::audit_cli::AuditArgs),
    /// Headless benchmarks.
    Bench {
        #[command(subcommand)]
        which: crate::bench::BenchCommand,
    },
    /// Serve simulated MPC-200 and BBD103 controllers on pseudo-terminals until interrupted.
    SimDevices {
        /// Also link DIR/mpc200 and DIR/bbd103 to the ptys (the paths layouts/rig-sim-pty.toml names).
        #[arg(long)]
        link_dir: Option<PathBuf>,
        /// A fault to queue at start, e.g. "mpc200 garble 3 0x20 after 10" (repeatable; more can
        /// be typed on standard input while it serves, one per line; see `sim::pty::fault_spec`).
        #[arg(long = "fault", value_parser = crate::sim::pty::fault_spec::parse_fault_request)]
        faults: Vec<crate::sim::pty::FaultRequest>,
    },
}

/// The rig, layout, journal and user of a headless command.
#[derive(clap::Args, Debug, Clone)]
pub struct RigArgs {
    /// MAM layout file.
    #[arg(long, default_value = DEFAULT_LAYOUT)]
    pub layout: PathBuf,
    /// Rig file (`layouts/rig-*.toml`; every role simulated: virtual rig time).
    #[arg(long, default_value = DEFAULT_RIG)]
    pub rig: PathBuf,
    /// Journal (SQLite); default $XDG_DATA_HOME/microinject/journal.db.
    #[arg(long)]
    pub journal: Option<PathBuf>,
    /// Seed of the simulated dish.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The objective whose calibration and point B are used.
    #[arg(long, default_value = crate::workflow::DEFAULT_OBJECTIVE)]
    pub objective: String,
    /// Who runs it; the password is read from standard input.
    #[arg(long)]
    pub user: String,
    /// Users file; default as for the app.
    #[arg(long)]
    pub users: Option<PathBuf>,
}

impl RigArgs {
    /// The headless rig these arguments name.
    pub fn headless_rig(&self) -> crate::runtime::headless::HeadlessRig {
        crate::runtime::headless::HeadlessRig {
            rig_file: resolve_shipped(&self.rig),
            layout: resolve_shipped(&self.layout),
            seed: self.seed,
            journal: self.journal.clone().unwrap_or_else(default_journal),
            objective: self.objective.clone(),
        }
    }

    /// Log `--user` in with the password on the first line of standard input, counted in the
    /// lock file beside the users file and recorded in the journal's audit trail (a journal
    /// that cannot record it stops the command); empty input is refused without counting an
    /// attempt.
    pub fn log_in(&self) -> anyhow::Result<crate::auth::Session> {
        let users = self.users.clone().unwrap_or_else(default_users_path);
        let mut password = String::new();
        if std::io::stdin().read_line(&mut password)? == 0 {
            anyhow::bail!("{}: no password on standard input", self.user);
        }
        let password = password.trim_end_matches(['\n', '\r']);
        let outcome = crate::auth::log_in_headless(&users, &self.user, password);
        let journal = self.journal.clone().unwrap_or_else(default_journal);
        let event = crate::store::audit::headless_login_event(&self.user, &outcome);
        crate::store::audit::record_in(&journal, &event)?;
        let logged_in = outcome?;
        if let Some(corrupt) = &logged_in.corrupt_lock_file {
            tracing::warn!("{corrupt}");
        }
        Ok(logged_in.session)
    }
}

/// Options of `batch`.
#[derive(clap::Args, Debug, Clone)]
pub struct BatchArgs {
    /// Rig, layout, journal, user.
    #[command(flatten)]
    pub rig: RigArgs,
    /// Resume an interrupted run: its id, or `last`.
    #[arg(long)]
    pub resume: Option<String>,
    /// Real milliseconds slept after each physical step (stretches a virtual-time run).
    #[arg(long, default_value_t = 0)]
    pub pace_ms: u64,
    /// Write the run's CSV (attempts and Table 3 lines) here when it completes.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// The vision pipelines `replay` can run.
#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Pipeline {
    /// Zebrafish yolk / embryo centre (seed 001 Fig. 1).
    Yolk,
    /// Stage pose from context cameras: PnP, bundle adjustment, Kalman filter (seed 000 III-A).
    Pose,
    /// Holder centre from a 5 × 5 grid search's tiles and `manifest.json` (seed 000 III-C).
    Holder,
    /// Glass pipette tip in stereoscope frames (seed 000 III-D), one frame at a time.
    Tip,
}

/// Options of `replay`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// Which pipeline to run.
    #[arg(long, value_enum)]
    pub pipeline: Pipeline,
    /// Folder of images (png, jpg, tif, bmp); for `pose`, one folder per camera name.
    #[arg(long)]
    pub input: PathBuf,
    /// Pose rig file (TOML; cameras, dictionary, markers); required for `pose`.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Output file, one JSON object per line.
    #[arg(long)]
    pub out: PathBuf,
    /// Folder for the result overlay of each image.
    #[arg(long)]
    pub overlays: Option<PathBuf>,
    /// Pipeline parameters (TOML); the defaults when omitted. For `yolk` with labels, its
    /// `um_per_px` also gives the report's centre errors in µm.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Hand labels of the yolks (JSON lines, `assets/real-labels/README.md`) for `yolk`: prints
    /// a report and writes it as JSON next to `--out`; default `labels.jsonl` in the input
    /// folder when there is one.
    #[arg(long)]
    pub labels: Option<PathBuf>,
}

/// Run the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => run_gui(&cli.gui),
        Some(Command::Gui(args)) => run_gui(&args),
        Some(Command::User {
            users,
            journal,
            command,
        }) => run_user_command(
            command,
            &users.unwrap_or_else(default_users_path),
            &journal.unwrap_or_else(default_journal),
        ),
        Some(Command::Replay(args)) => run_replay(&args),
        Some(Command::SimFrames {
            out,
            count,
            seed,
            format,
            layout,
            stride,
            dead_share,
            um_per_px,
        }) => {
            use crate::sim::dataset::{DatasetOptions, labelled_frames, write_frames};
            anyhow::ensure!(
                format == "png" || format == "jpg",
                "--format must be png or jpg"
            );
            anyhow::ensure!(
                (0.0..=1.0).contains(&dead_share),
                "--dead-share must lie between 0 and 1, not {dead_share}"
            );
            let layout = crate::layout::MamLayout::load(resolve_shipped(&layout))?;
            let mut camera = crate::sim::CameraModel::default();
            if let Some(um_per_px) = um_per_px {
                anyhow::ensure!(
                    um_per_px.is_finite() && (0.5..=50.0).contains(&um_per_px),
                    "--um-per-px must lie between 0.5 and 50, not {um_per_px}"
                );
                camera.um_per_px = um_per_px;
            }
            let mut options = DatasetOptions {
                seed,
                well_stride: stride,
                ..DatasetOptions::default()
            };
            options.scene.embryo_mix = options.scene.embryo_mix.with_dead_share(dead_share);
            let frames = labelled_frames(&layout, &camera, &options, count)?;
            write_frames(&frames, &camera, &out, &format)?;
            println!(
                "wrote {count} frames, truth.jsonl and labels.jsonl to {}",
                out.display()
            );
            Ok(())
        }
        Some(Command::Batch(args)) => run_batch_command(&args),
        Some(Command::Calibrate(args)) => {
            let session = args.log_in()?;
            let set_up =
                crate::runtime::headless::calibrate_headless(&args.headless_rig(), &session.user)?;
            let [[a, b], [c, d]] = set_up.calibration.stage_from_pixel.0;
            let [x, y, z] = set_up.injection_point_um;
            println!(
                "stage from pixel [[{a:.4}, {b:.4}], [{c:.4}, {d:.4}]] µm/px (residual {:.3} px); injection point B ({x:.1}, {y:.1}, {z:.1}) µm; stored by {}",
                set_up.calibration.residual_px, session.user
            );
            Ok(())
        }
        Some(Command::Audit(args)) => crate::store::audit_cli::run(&args, &default_journal()),
        Some(Command::Bench { which }) => crate::bench::run(which),
        Some(Command::SimDevices { link_dir, faults }) => {
            crate::sim::pty::run_sim_devices(link_dir.as_deref(), &faults)
        }
    }
}

impl GuiArgs {
    /// The app's start options.
    pub fn app_options(&self) -> AppOptions {
        AppOptions {
            rig: RigStartOptions {
                layout_path: resolve_shipped(&self.layout),
                rig_file: resolve_shipped(&self.rig),
                pty_simulators: self.pty_simulators.clone(),
                journal_path: self.journal.clone().unwrap_or_else(default_journal),
                run_images: xdg_dir("XDG_DATA_HOME", ".local/share").join("runs"),
                seed: self.seed,
                illumination: match self.illumination {
                    IlluminationArg::BrightField => Illumination::BrightField,
                    IlluminationArg::Dark => Illumination::DarkBackground,
                },
                virtual_clock: false,
                max_fps: 30.0,
                objective: crate::workflow::DEFAULT_OBJECTIVE.into(),
            },
            users_path: self.users.clone().unwrap_or_else(default_users_path),
            picture_folder: self.pictures.clone().unwrap_or_else(default_picture_folder),
            vision_config: self
                .vision_config
                .clone()
                .unwrap_or_else(default_vision_config),
        }
    }
}

fn run_replay(args: &ReplayArgs) -> anyhow::Result<()> {
    if let Pipeline::Pose = args.pipeline {
        return run_replay_pose(args);
    }
    if let Pipeline::Holder = args.pipeline {
        return run_replay_holder(args);
    }
    if let Pipeline::Tip = args.pipeline {
        return run_replay_tip(args);
    }
    let params = match &args.config {
        Some(path) => crate::vision::zebrafish::YolkParams::load(path)?,
        None => crate::vision::zebrafish::YolkParams::default(),
    };
    let labels_path = args.labels.clone().or_else(|| {
        let beside = args.input.join(crate::replay::labels::LABELS_FILE);
        beside.is_file().then_some(beside)
    });
    let labels = labels_path
        .map(|p| crate::replay::labels::read_labels(&p))
        .transpose()?;
    let bar = indicatif::ProgressBar::new(0).with_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} images, {eta} left",
    )?);
    let replay = crate::replay::replay_yolk(
        &args.input,
        &args.out,
        args.overlays.as_deref(),
        &params,
        |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    let records = replay.records;
    println!("{}", crate::replay::yolk::summarize(&records));
    println!("{}", crate::replay::yolk::step_medians(&replay.times));
    if let Some(labels) = &labels {
        use crate::replay::report::{LabelledRun, report_path, yolk_report};
        let set = std::fs::canonicalize(&args.input)
            .ok()
            .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| args.input.display().to_string());
        let run = LabelledRun {
            set: &set,
            records: &records,
            labels,
        };
        let um_per_px = args.config.as_ref().map(|_| params.um_per_px);
        let report = yolk_report(&[run], um_per_px);
        print!("{report}");
        let path = report_path(&args.out);
        report.write_json(&path)?;
        println!("report written to {}", path.display());
    }
    Ok(())
}

fn run_replay_tip(args: &ReplayArgs) -> anyhow::Result<()> {
    let params = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
            toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("tip parameters {}: {e}", path.display()))?
        }
        None => crate::vision::pipette_tip::GlassTipParams::default(),
    };
    let mut locator = crate::vision::pipette_tip::GlassTipLocator { params };
    let bar = indicatif::ProgressBar::new(0).with_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} images, {eta} left",
    )?);
    let records =
        crate::replay::tip::replay_tip(&args.input, &args.out, &mut locator, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })?;
    bar.finish_and_clear();
    println!("{}", crate::replay::tip::summarize(&records));
    Ok(())
}

fn run_replay_holder(args: &ReplayArgs) -> anyhow::Result<()> {
    let params = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
            toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("holder parameters {}: {e}", path.display()))?
        }
        None => crate::vision::holder::HolderParams::default(),
    };
    let bar = indicatif::ProgressBar::new(0).with_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} scans, {eta} left",
    )?);
    let records =
        crate::replay::holder::replay_holder(&args.input, &args.out, &params, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })?;
    bar.finish_and_clear();
    println!("{}", crate::replay::holder::summarize(&records));
    Ok(())
}

fn run_replay_pose(args: &ReplayArgs) -> anyhow::Result<()> {
    let Some(rig) = &args.rig else {
        anyhow::bail!("replay --pipeline pose needs --rig FILE (the pose rig file)");
    };
    let bar = indicatif::ProgressBar::new(0).with_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} frames, {eta} left",
    )?);
    let summary = crate::replay::pose::replay_pose(rig, &args.input, &args.out, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    print!("{summary}");
    Ok(())
}

fn run_batch_command(args: &BatchArgs) -> anyhow::Result<()> {
    use crate::runtime::headless::{HeadlessOptions, Resume, run_headless};
    use crate::workflow::batch::BatchEvent;
    let resume = match args.resume.as_deref() {
        None => None,
        Some("last") => Some(Resume::Last),
        Some(id) => Some(Resume::Run(id.parse().map_err(|_| {
            anyhow::anyhow!("--resume {id}: expected a run id or `last`")
        })?)),
    };
    let session = args.rig.log_in()?;
    let rig = args.rig.headless_rig();
    let options = HeadlessOptions {
        resume,
        images: rig.journal.with_extension("images"),
        rig,
        pace: std::time::Duration::from_millis(args.pace_ms),
        operator: session.user,
    };
    let bar = indicatif::ProgressBar::new(0).with_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} grooves {msg}",
    )?);
    let mut report = |event: BatchEvent| match event {
        BatchEvent::Started { run, total, done } => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.println(format!("run {run}: {done} of {total} grooves already done"));
        }
        BatchEvent::Sample(s) => {
            bar.set_message(format!("M = {}, N = {}: {:?}", s.m, s.n, s.phase))
        }
        BatchEvent::Outcome { .. } => bar.inc(1),
        BatchEvent::Metrics(_) => {}
    };
    let summary = run_headless(&options, &mut report)?;
    bar.finish_and_clear();
    let m = &summary.metrics;
    if let Some(t) = m.total() {
        println!(
            "run {}: N_total = {}, N_suc = {}, R_suc = {:.2} %, T_total = {:.2} s, T_suc = {:.2} s, uncertain = {}",
            summary.run,
            t.n_total,
            t.n_suc,
            t.r_suc * 100.0,
            t.t_total_s,
            t.t_suc_s,
            m.uncertain
        );
    }
    if let Some(csv) = &args.csv {
        let journal = crate::store::Journal::open(&options.rig.journal)?;
        crate::store::export::write_run_csv(&journal, summary.run, summary.group, csv)?;
    }
    Ok(())
}

fn run_gui(args: &GuiArgs) -> anyhow::Result<()> {
    let options = args.app_options();
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("microinject")
            .with_inner_size([1600.0, 1000.0]),
        wgpu_options: eframe::egui_wgpu::WgpuConfiguration {
            surface: eframe::egui_wgpu::SurfaceConfig {
                present_mode: eframe::wgpu::PresentMode::AutoNoVsync,
                desired_maximum_frame_latency: Some(1),
            },
            ..Default::default()
        },
        ..Default::default()
    };
    eframe::run_native(
        "microinject",
        native,
        Box::new(move |_cc| Ok(Box::new(MicroinjectApp::new(&options)))),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

/// A path as given if it exists, else the same path inside the source tree (so the shipped
/// layouts are found from any working directory).
pub fn resolve_shipped(path: &Path) -> PathBuf {
    if path.exists() || path.is_absolute() {
        return path.to_path_buf();
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    if shipped.exists() {
        shipped
    } else {
        path.to_path_buf()
    }
}

/// `yolk.toml` next to the users file: `$XDG_CONFIG_HOME/microinject/`, else `~/.config/microinject/`.
pub fn default_vision_config() -> PathBuf {
    xdg_dir("XDG_CONFIG_HOME", ".config").join("yolk.toml")
}

/// `$XDG_DATA_HOME/microinject/journal.db`, else `~/.local/share/microinject/journal.db`.
pub fn default_journal() -> PathBuf {
    xdg_dir("XDG_DATA_HOME", ".local/share").join("journal.db")
}

/// `$XDG_DATA_HOME/microinject/pictures`, else `~/.local/share/microinject/pictures`.
pub fn default_picture_folder() -> PathBuf {
    xdg_dir("XDG_DATA_HOME", ".local/share").join("pictures")
}

/// `$<var>/microinject`, else `~/<home_fallback>/microinject`, else `./microinject`.
fn xdg_dir(var: &str, home_fallback: &str) -> PathBuf {
    std::env::var_os(var)
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(home_fallback)))
        .unwrap_or_else(|| PathBuf::from("."))
        .join("microinject")
}
