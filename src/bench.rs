//! Headless benchmarks behind `microinject bench`: numbers are medians over repeated runs on the
//! machine at hand; nothing here asserts on time.

use crate::app::{AppOptions, MicroinjectApp};
use crate::cli::{DEFAULT_LAYOUT, resolve_shipped};
use crate::devices::Illumination;
use crate::layout::MamLayout;
use crate::runtime::RigStartOptions;
use crate::runtime::grabber::mat_to_color_image;
use crate::workflow::frames::FrameSource;
use opencv::prelude::MatTraitConst;
use std::path::Path;
use std::time::{Duration, Instant};

pub mod batch;
pub mod camera;
pub mod focus;
pub mod holder;
pub mod imd;
pub mod pose;
pub mod soak;
pub mod stop;
pub mod tip;

/// Which benchmark to run.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum BenchCommand {
    /// Simulated camera render time and UI frame time at 1280×1024 with overlays.
    Ui {
        /// Frames to time for each figure.
        #[arg(long, default_value_t = 120)]
        frames: usize,
    },
    /// Auto microinjection of a whole layout on the simulated rig in virtual rig time, after
    /// visual calibration and B found in the image: T_suc, R_suc (as recorded, then judged by
    /// the simulator's truth) and the kinematic lower bound (seed 001 eq. 12, 14; Table 3).
    Batch {
        /// MAM layout file.
        #[arg(long, default_value = DEFAULT_LAYOUT)]
        layout: std::path::PathBuf,
        /// Seed of the simulated dish.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Rig file (every role simulated: virtual rig time).
        #[arg(long, default_value = crate::cli::DEFAULT_RIG)]
        rig: std::path::PathBuf,
    },
    /// The rig file's camera, opened as the app opens it and grabbed back to back: frames/s,
    /// the interval between frames on the rig clock and the grab call's time.
    Camera {
        /// Rig file (e.g. layouts/rig-aravis-fake.toml with the fake GigE camera running).
        #[arg(long)]
        rig: std::path::PathBuf,
        /// MAM layout file, for the simulated roles.
        #[arg(long, default_value = DEFAULT_LAYOUT)]
        layout: std::path::PathBuf,
        /// Frames to grab.
        #[arg(long, default_value_t = 500)]
        frames: usize,
    },
    /// Long runs stay flat (issue 13 item 2): whole MAMs one after the other in one process on
    /// one journal, set up once, in virtual rig time: resident memory after every sample, the
    /// journal's integrity check and its outcome count at the end.
    Soak {
        /// Whole MAMs to run, each a fresh dish (seed, seed + 1, ...).
        #[arg(long, default_value_t = 10)]
        mams: usize,
        /// MAM layout file.
        #[arg(long, default_value = DEFAULT_LAYOUT)]
        layout: std::path::PathBuf,
        /// Seed of the first simulated dish.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Rig file (every role simulated: virtual rig time).
        #[arg(long, default_value = crate::cli::DEFAULT_RIG)]
        rig: std::path::PathBuf,
    },
    /// Marker-aided centering of seed 000 III-C on scans of both holder generators: the centre
    /// found against the truth; `--record DIR` writes the scans for `replay --pipeline holder`.
    Holder {
        /// Scans per generator.
        #[arg(long, default_value_t = 20)]
        scans: usize,
        /// Seed of the first scan.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write every scan here (one folder each, with `truth.json`).
        #[arg(long)]
        record: Option<std::path::PathBuf>,
    },
    /// The trajectory experiment of seed 000 IV-A on the simulated IMD rig: per-axis error and
    /// cross-axis jitter of the PnP baseline and of KF + BA.
    Pose {
        /// Steps of 0.924 µm per axis.
        #[arg(long, default_value_t = 5000)]
        steps: u32,
        /// Seed of the cameras' sensor noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write every frame here, with `rig.toml`, for `replay --pipeline pose`.
        #[arg(long)]
        record: Option<std::path::PathBuf>,
    },
    /// Autofocus study of seed 000 III-B on the simulated stereoscope: both searches from random
    /// starts over a 2 mm range, images taken and error against the true focus.
    Focus {
        /// Random starts.
        #[arg(long, default_value_t = 50)]
        starts: usize,
        /// Seed of the starts.
        #[arg(long, default_value_t = 2024)]
        seed: u64,
    },
    /// Seed 000's one-click IMD run (Table I, IV-B's 30 trials) on the simulated IMD rig from
    /// random placements of the stage and the pipette: rig time per stage, the success rate
    /// and the true errors, judged after each run.
    Imd {
        /// Random placements (one full run each).
        #[arg(long, default_value_t = 30)]
        trials: usize,
        /// Seed of the placements.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also time stage alignment and autofocus with the ternary search as written.
        #[arg(long)]
        ternary: bool,
    },
    /// Stop latency of the real MPC-200 and BBD103 drivers against the pty simulators: Stop
    /// at a random moment of a move of a few mm, until the device is at rest (issue 10 item 2).
    Stop {
        /// Trials per driver.
        #[arg(long, default_value_t = 30)]
        trials: usize,
        /// Seed of the moves and of the moments of Stop.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Tip localisation on the simulated stereoscope (seed 000 III-D): the classical locator's
    /// error against the true tip, per band of the tip's defocus; `--write DIR` also writes
    /// the frames (and `truth.jsonl`) for `replay --pipeline tip`.
    Tip {
        /// Frames (1280 × 1024).
        #[arg(long, default_value_t = 200)]
        frames: usize,
        /// Seed of the frames.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Folder to write the frames and their true tips to.
        #[arg(long)]
        write: Option<std::path::PathBuf>,
    },
}

/// Run a benchmark and print its figures.
pub fn run(which: BenchCommand) -> anyhow::Result<()> {
    match which {
        BenchCommand::Ui { frames } => bench_ui(frames),
        BenchCommand::Batch { layout, seed, rig } => {
            batch::run(&resolve_shipped(&rig), &resolve_shipped(&layout), seed)
        }
        BenchCommand::Camera {
            rig,
            layout,
            frames,
        } => camera::run(&resolve_shipped(&rig), &resolve_shipped(&layout), frames),
        BenchCommand::Soak {
            mams,
            layout,
            seed,
            rig,
        } => soak::run(
            &resolve_shipped(&rig),
            &resolve_shipped(&layout),
            mams,
            seed,
        ),
        BenchCommand::Pose {
            steps,
            seed,
            record,
        } => pose::run(steps, seed, record.as_deref()),
        BenchCommand::Imd {
            trials,
            seed,
            ternary,
        } => imd::run(trials, seed, ternary),
        BenchCommand::Holder {
            scans,
            seed,
            record,
        } => holder::run(scans, seed, record.as_deref()),
        BenchCommand::Stop { trials, seed } => stop::run(trials, seed),
        BenchCommand::Tip {
            frames,
            seed,
            write,
        } => tip::run(frames, seed, write.as_deref()),
        BenchCommand::Focus { starts, seed } => {
            let model = crate::sim::imd::stereoscope::StereoscopeModel::default();
            let study = focus::focus_study(starts, seed, &model)?;
            print!("{study}");
            Ok(())
        }
    }
}

/// Median and 90th percentile of `samples`, in ms.
pub fn median_p90_ms(samples: &mut [Duration]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    samples.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    (
        ms(samples[samples.len() / 2]),
        ms(samples[samples.len() * 9 / 10]),
    )
}

fn bench_ui(frames: usize) -> anyhow::Result<()> {
    let layout_path = resolve_shipped(Path::new(DEFAULT_LAYOUT));
    let rig_file = resolve_shipped(Path::new(crate::cli::DEFAULT_RIG));
    let layout = MamLayout::load(&layout_path)?;
    let mut opened = crate::runtime::headless::open_headless_rig(
        &rig_file,
        &layout,
        1,
        crate::workflow::InjectionPoints::holding([0.0; 3]),
    )?;
    let here = opened.rig.needle_um()?;
    opened
        .rig
        .set_points(crate::workflow::InjectionPoints::holding(here));
    let origin = opened.rig.stage_um()?;
    let wells: Vec<[f64; 2]> = layout.wells().map(|well| well.center_um).collect();
    let mut render = Vec::with_capacity(frames);
    let mut convert = Vec::with_capacity(frames);
    let (mut w, mut h) = (0, 0);
    for i in 0..frames {
        let [x, y] = wells[i % wells.len()];
        opened.rig.move_stage_to(
            [origin[0] + x, origin[1] + y],
            &crate::tasks::Cancel::never(),
        )?;
        let t = Instant::now();
        let frame = opened
            .frames
            .frame_after(opened.rig.clock().now(), &crate::tasks::Cancel::never())?;
        render.push(t.elapsed());
        (w, h) = (frame.image.cols(), frame.image.rows());
        let t = Instant::now();
        mat_to_color_image(&frame.image).map_err(anyhow::Error::msg)?;
        convert.push(t.elapsed());
    }
    let (r50, r90) = median_p90_ms(&mut render);
    let (c50, c90) = median_p90_ms(&mut convert);
    println!(
        "simulated microscope camera {w}x{h}, {frames} frames over the {} grooves",
        wells.len()
    );
    println!("sim camera render: median {r50:.2} ms, p90 {r90:.2} ms per frame");
    println!("frame conversion BGR to egui image: median {c50:.2} ms, p90 {c90:.2} ms per frame");

    let dir = tempfile_dir()?;
    let options = AppOptions {
        rig: RigStartOptions {
            layout_path,
            rig_file,
            seed: 1,
            illumination: Illumination::BrightField,
            virtual_clock: false,
            max_fps: 60.0,
            pty_simulators: None,
            journal_path: dir.join("journal.db"),
            run_images: dir.join("runs"),
            objective: crate::workflow::DEFAULT_OBJECTIVE.into(),
        },
        users_path: dir.join("users.toml"),
        picture_folder: dir.join("pictures"),
        vision_config: dir.join("yolk.toml"),
    };
    let mut app = MicroinjectApp::new(&options);
    let ctx = egui::Context::default();
    let mut ui_times = Vec::with_capacity(frames);
    for i in 0..frames + 10 {
        std::thread::sleep(Duration::from_millis(17));
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(1600.0, 1000.0),
            )),
            ..Default::default()
        };
        let t = Instant::now();
        let mut output = ctx.run_ui(input, |ui| app.ui(ui));
        ctx.tessellate(output.shapes, output.pixels_per_point);
        output.textures_delta.clear();
        if i >= 10 {
            ui_times.push(t.elapsed());
        }
    }
    let (u50, u90) = median_p90_ms(&mut ui_times);
    let fps = app.data().live_fps;
    println!(
        "UI frame at 1600x1000 with a new 1280x1024 live frame and overlays (layout + tessellation, CPU side; GPU upload and raster not included): median {u50:.2} ms, p90 {u90:.2} ms"
    );
    println!("live frames reaching the UI during the run: {fps:.0} frames/s");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// A fresh folder under the system's temporary folder for one benchmark process.
pub(crate) fn tempfile_dir() -> std::io::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("microinject-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
