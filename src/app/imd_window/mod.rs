//! The IMD workflow window (seed 000 Fig. 1, issue 6 item 7): the three context views and the
//! stereoscope with marker overlays, the fused stage estimate, the alignment outcome (III-A), the
//! live focus curve (III-B), the centering's stitched mosaic (III-C), the trajectory experiment (IV-A, Fig. 6), the one-click IMD run's
//! phases (Table I), and the buttons that queue those tasks on the IMD rig's board. The rig starts when the window is first opened; the window
//! drains its events every frame and never waits on it.

use super::imd_mosaic::MosaicPanel;
use super::imd_plots::{FocusCurve, LastPnp, TrajectoryPlot, alignment_ui, estimate_ui};
use super::imd_views::ImdViews;
use crate::runtime::imd::{ImdRigHandle, ImdTask};
use crate::tasks::{LogLevel, TaskId, TaskLabel};
use crate::vision::pose::pipeline::PoseEstimate;
use crate::workflow::imd::autofocus::{AutofocusSettings, FocusMethod};
use crate::workflow::imd::fine_alignment::FineAlignmentOutcome;
use crate::workflow::imd::stage_alignment::AlignmentOutcome;
use egui::Ui;
use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

mod controls;
mod events;
mod run;

use controls::level_colour;
pub use run::RunProgress;

/// The window's title (the top bar's button is "IMD workflow").
pub const TITLE: &str = "IMD workflow (seed 000 Fig. 1)";
/// The autofocus methods offered, with their names in the selector.
const METHODS: [(FocusMethod, &str); 2] = [
    (FocusMethod::Ternary, "ternary search"),
    (FocusMethod::ScanParabola, "scan + parabola"),
];
/// Log lines kept.
const LOG_LINES: usize = 200;
/// Task statuses kept; past this the oldest ended ones are dropped.
const TASKS_KEPT: usize = 30;

/// Which of the window's tasks a status is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskKind {
    /// Stage alignment (III-A).
    StageAlignment,
    /// Autofocus (III-B).
    Autofocus,
    /// One frame from every camera.
    RefreshViews,
    /// The trajectory experiment (IV-A).
    Trajectory,
    /// The one-click IMD run.
    Run,
}

impl From<&ImdTask> for TaskKind {
    fn from(task: &ImdTask) -> Self {
        match task {
            ImdTask::StageAlignment(_) => TaskKind::StageAlignment,
            ImdTask::Autofocus(_) => TaskKind::Autofocus,
            ImdTask::RefreshViews => TaskKind::RefreshViews,
            ImdTask::Trajectory { .. } => TaskKind::Trajectory,
            ImdTask::Run(_) => TaskKind::Run,
        }
    }
}

/// Where a task is.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskState {
    /// Waiting in the queue.
    Queued,
    /// Running.
    Running,
    /// Completed.
    Finished,
    /// Failed, with the error text.
    Failed(String),
    /// Stop cancelled it.
    Cancelled,
}

/// One task submitted from the window.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskStatus {
    /// The board's id.
    pub id: TaskId,
    /// Which task.
    pub kind: TaskKind,
    /// The board's label.
    pub label: String,
    /// Where it is.
    pub state: TaskState,
    /// Its newest progress message.
    pub progress: Option<String>,
}

/// What a button asked for, run at the end of the frame.
enum Command {
    Submit(ImdTask),
    Stop,
}

/// The IMD workflow window's state.
pub struct ImdWindow {
    /// Whether the window is shown.
    pub open: bool,
    noise_seed: u64,
    rig: Option<ImdRigHandle>,
    starting: Option<crossbeam_channel::Receiver<Result<ImdRigHandle, String>>>,
    start_error: Option<String>,
    views: ImdViews,
    estimate: Option<PoseEstimate>,
    last_pnp: Option<LastPnp>,
    alignment: Option<AlignmentOutcome>,
    centred: Option<FineAlignmentOutcome>,
    mosaic: MosaicPanel,
    focus: FocusCurve,
    trajectory: TrajectoryPlot,
    run: RunProgress,
    method: FocusMethod,
    steps: u32,
    tasks: VecDeque<TaskStatus>,
    log: VecDeque<(LogLevel, String)>,
}

impl Default for ImdWindow {
    fn default() -> Self {
        Self {
            open: false,
            noise_seed: 1,
            rig: None,
            starting: None,
            start_error: None,
            views: ImdViews::new([]),
            estimate: None,
            last_pnp: None,
            alignment: None,
            centred: None,
            mosaic: MosaicPanel::default(),
            focus: FocusCurve::default(),
            trajectory: TrajectoryPlot::default(),
            run: RunProgress::default(),
            method: AutofocusSettings::default().method,
            steps: 1000,
            tasks: VecDeque::new(),
            log: VecDeque::new(),
        }
    }
}

impl ImdWindow {
    /// True once the IMD rig has started.
    pub fn rig_started(&self) -> bool {
        self.rig.is_some()
    }

    /// Why the IMD rig could not start, if it could not.
    pub fn start_error(&self) -> Option<&str> {
        self.start_error.as_deref()
    }

    /// The context and stereoscope views.
    pub fn views(&self) -> &ImdViews {
        &self.views
    }

    /// The newest fused stage estimate.
    pub fn estimate(&self) -> Option<&PoseEstimate> {
        self.estimate.as_ref()
    }

    /// The newest PnP value.
    pub fn last_pnp(&self) -> Option<&LastPnp> {
        self.last_pnp.as_ref()
    }

    /// The outcome of the last stage alignment (cleared when a new one starts).
    pub fn alignment(&self) -> Option<&AlignmentOutcome> {
        self.alignment.as_ref()
    }

    /// The outcome of fine alignment on the holder rim, when it followed the last one.
    pub fn centred(&self) -> Option<&FineAlignmentOutcome> {
        self.centred.as_ref()
    }

    /// The centering's newest stitched scan.
    pub fn mosaic(&self) -> &MosaicPanel {
        &self.mosaic
    }

    /// The focus curve of the newest autofocus.
    pub fn focus(&self) -> &FocusCurve {
        &self.focus
    }

    /// The trajectory experiment shown.
    pub fn trajectory(&self) -> &TrajectoryPlot {
        &self.trajectory
    }

    /// The one-click run's phases and its last result.
    pub fn run(&self) -> &RunProgress {
        &self.run
    }

    /// The tasks submitted, oldest first (the newest few are kept).
    pub fn tasks(&self) -> impl Iterator<Item = &TaskStatus> {
        self.tasks.iter()
    }

    /// The log lines, oldest first.
    pub fn log(&self) -> impl Iterator<Item = &(LogLevel, String)> {
        self.log.iter()
    }

    /// True while a task waits or runs.
    pub fn busy(&self) -> bool {
        self.tasks
            .iter()
            .any(|t| matches!(t.state, TaskState::Queued | TaskState::Running))
    }

    /// Drain the rig's events, then draw the window when open. Starts the rig on first open.
    /// `operator` (who is logged in) enables the tasks that move the stage; a run's trial goes
    /// into the journal at `journal_path`.
    pub fn ui(&mut self, ctx: &egui::Context, operator: Option<&str>, journal_path: &Path) {
        if self.open && self.rig.is_none() && self.starting.is_none() && self.start_error.is_none()
        {
            self.start_rig(ctx);
        }
        self.receive_rig();
        self.drain_events();
        if !self.open {
            return;
        }
        let mut open = true;
        let mut commands = Vec::new();
        egui::Window::new(TITLE)
            .open(&mut open)
            .default_size([1480.0, 900.0])
            .show(ctx, |ui| {
                self.contents_ui(ui, operator, journal_path, &mut commands);
            });
        self.open = open;
        for command in commands {
            self.execute(command);
        }
        if self.busy() {
            ctx.request_repaint_after(Duration::from_millis(50));
        }
    }

    /// Start the IMD rig on a worker thread; the window shows "connecting" until it is up.
    fn start_rig(&mut self, ctx: &egui::Context) {
        let wake = ctx.clone();
        let seed = self.noise_seed;
        let (tx, rx) = crossbeam_channel::bounded(1);
        self.starting = Some(rx);
        self.push_log(LogLevel::Info, "IMD rig connecting…".into());
        std::thread::spawn(move || {
            let repaint = wake.clone();
            let started = ImdRigHandle::start_simulated(
                seed,
                Some(Arc::new(move || repaint.request_repaint())),
            )
            .map_err(|e| e.to_string());
            let _ = tx.send(started);
            wake.request_repaint();
        });
    }

    /// Take the started rig (or why it did not start) once the worker is done.
    fn receive_rig(&mut self) {
        let Some(started) = self.starting.as_ref().and_then(|rx| rx.try_recv().ok()) else {
            return;
        };
        self.starting = None;
        match started {
            Ok(rig) => {
                self.views = ImdViews::new(rig.pose_rig.cameras.iter().map(|c| c.name.clone()));
                self.push_log(
                    LogLevel::Info,
                    "IMD rig started (simulated, wall clock)".into(),
                );
                self.rig = Some(rig);
            }
            Err(e) => {
                let e = format!("The IMD rig could not start: {e}");
                self.push_log(LogLevel::Error, e.clone());
                self.start_error = Some(e);
            }
        }
    }

    /// The main window's Stop: cancel whatever the IMD rig runs and clear its queue.
    pub fn stop(&mut self) {
        if let Some(rig) = &self.rig {
            rig.board.stop();
            self.push_log(LogLevel::Info, "Stop pressed (main window)".into());
        }
    }

    /// The rig is still starting on its worker.
    pub fn connecting(&self) -> bool {
        self.starting.is_some()
    }

    fn execute(&mut self, command: Command) {
        let Some(rig) = &self.rig else { return };
        match command {
            Command::Submit(task) => {
                let kind = TaskKind::from(&task);
                let label = task.label();
                let id = rig.board.submit(task);
                self.tasks.push_back(TaskStatus {
                    id,
                    kind,
                    label,
                    state: TaskState::Queued,
                    progress: None,
                });
                let ended =
                    |t: &TaskStatus| !matches!(t.state, TaskState::Queued | TaskState::Running);
                while self.tasks.len() > TASKS_KEPT
                    && let Some(oldest) = self.tasks.iter().position(ended)
                {
                    self.tasks.remove(oldest);
                }
            }
            Command::Stop => {
                rig.board.stop();
                self.push_log(LogLevel::Info, "Stop pressed".into());
            }
        }
    }

    fn contents_ui(
        &mut self,
        ui: &mut Ui,
        operator: Option<&str>,
        journal_path: &Path,
        commands: &mut Vec<Command>,
    ) {
        self.buttons_ui(ui, operator, journal_path, commands);
        self.status_ui(ui);
        self.run.ui(ui);
        ui.separator();
        let left_w = (ui.available_width() * 0.55).max(320.0);
        let Self {
            views,
            estimate,
            last_pnp,
            alignment,
            centred,
            mosaic,
            focus,
            trajectory,
            log,
            ..
        } = self;
        let camera_name = |i: usize| {
            views
                .context
                .get(i)
                .map_or(format!("camera {i}"), |v| v.title().to_string())
        };
        let names: Vec<String> = (0..views.context.len()).map(camera_name).collect();
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(left_w);
                views.ui(ui, left_w);
            });
            ui.separator();
            ui.vertical(|ui| {
                egui::ScrollArea::vertical()
                    .id_salt("imd_right")
                    .show(ui, |ui| {
                        ui.strong("Stage estimate");
                        estimate_ui(ui, estimate.as_ref(), last_pnp.as_ref(), &names);
                        alignment_ui(ui, alignment.as_ref(), centred.as_ref());
                        ui.separator();
                        ui.strong("Holder mosaic (eq. 5–10)");
                        mosaic.ui(ui, ui.available_width().min(480.0));
                        ui.separator();
                        ui.strong("Focus curve S(z)");
                        focus.ui(ui);
                        ui.separator();
                        ui.strong("Trajectory experiment (Fig. 6)");
                        trajectory.ui(ui, &names);
                        ui.separator();
                        egui::CollapsingHeader::new("IMD log")
                            .default_open(false)
                            .show(ui, |ui| {
                                for (level, line) in log.iter().rev().take(40) {
                                    ui.colored_label(level_colour(ui, *level), line);
                                }
                            });
                    });
            });
        });
    }
}
