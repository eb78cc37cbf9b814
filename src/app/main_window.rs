//! The main window: the six regions of seed 001 Fig. 3a laid out as in the paper (buttons top
//! left, running status top right, parameters / data / pictures in the middle, the image display
//! large). Event draining lives in [`super::drain`], command execution in [`super::execute`].

use super::command::Command;
use super::data_display::{DataDisplay, DataSnapshot};
use super::function_buttons::{ButtonState, FunctionButtons};
use super::image_display::{ImageDisplay, ViewSource};
use super::imd_window::ImdWindow;
use super::login_dialog::LoginDialog;
use super::parameters::Parameters;
use super::picture_list::PictureList;
use super::run_metrics::RunPanel;
use super::running_status::{RigState, RunningStatus};
use super::users_window::UsersWindow;
use super::vision_parameters::VisionParameters;
use crate::auth::{Session, UserStore};
use crate::devices::InjectorSettings;
use crate::runtime::vision::VisionWorker;
use crate::runtime::{RigHandle, RigStartOptions};
use crate::tasks::LogLevel;
use crate::vision::zebrafish::YolkParams;
use crate::workflow::InjectionPoints;
use crate::workflow::calibration::StageFromPixel;
use crossbeam_channel::{Receiver, Sender};
use egui::ColorImage;
use opencv::core::Mat;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

/// How the app starts.
#[derive(Clone, Debug)]
pub struct AppOptions {
    /// The rig to run (the simulated one by default).
    pub rig: RigStartOptions,
    /// The users file.
    pub users_path: PathBuf,
    /// Where Snap saves and the picture list starts.
    pub picture_folder: PathBuf,
    /// The yolk detector's parameter file (TOML); defaults when it does not exist yet.
    pub vision_config: PathBuf,
}

/// A result of background work (file dialogs, image loading, saving).
pub(super) enum Background {
    Folder(PathBuf),
    Picture(PathBuf, Result<(ColorImage, Mat), String>),
    Saved(Result<PathBuf, String>),
    /// A journal operation's result in the operator's words.
    Note(Result<String, String>),
    /// The yolk labels of a picture folder were read.
    YolkLabels {
        folder: PathBuf,
        read: Result<crate::replay::labels::Labels, String>,
    },
    /// A picture's yolk label was saved (the labels file now), or why not.
    YolkLabelSaved {
        folder: PathBuf,
        file: String,
        saved: Result<crate::replay::labels::Labels, String>,
    },
    /// The operator's inspection of an injected groove was recorded.
    Inspected {
        run: crate::store::RunId,
        well: (u32, u32),
        success: bool,
        metrics: crate::workflow::metrics::RunMetrics,
        words: String,
    },
}

/// The operator application.
pub struct MicroinjectApp {
    pub(super) rig: Option<RigHandle>,
    /// The rig being opened on a worker thread (ports, journal).
    pub(super) connecting: Option<Receiver<Result<RigHandle, String>>>,
    /// Pixel → stage µm of the newest visual calibration, if any.
    pub(super) stage_from_pixel: Option<StageFromPixel>,
    /// The recognition parameters came from the user's file (not rescaled on calibration).
    pub(super) vision_params_from_file: bool,
    pub(super) vision: VisionWorker,
    pub(super) users: Result<UserStore, String>,
    pub(super) session: Option<Session>,
    pub(super) login: LoginDialog,
    pub(super) users_window: UsersWindow,
    pub(super) audit_window: super::audit_window::AuditWindow,
    pub(super) parameter_audit: super::audit_params::ParameterAudit,
    pub(super) buttons: FunctionButtons,
    pub(super) params: Parameters,
    pub(super) vision_params: VisionParameters,
    pub(super) data: DataDisplay,
    pub(super) run_panel: RunPanel,
    pub(super) journal_path: PathBuf,
    pub(super) snapshot: DataSnapshot,
    pub(super) pictures: PictureList,
    pub(super) image: ImageDisplay,
    pub(super) status: RunningStatus,
    pub(super) help_open: bool,
    /// The IMD workflow window; its rig starts when it is first opened.
    pub(super) imd: ImdWindow,
    pub(super) repaint: Arc<OnceLock<egui::Context>>,
    pub(super) background: (Sender<Background>, Receiver<Background>),
    /// The BGR image in the large view (live frame, snap or picture), for recognition.
    pub(super) displayed_bgr: Option<Arc<Mat>>,
    /// Generation of the newest recognition asked for; older results are dropped.
    pub(super) recognition_generation: u64,
    pub(super) frame_times_ms: VecDeque<f64>,
    pub(super) live_frames: VecDeque<Instant>,
}

impl MicroinjectApp {
    /// Start opening the rig on a worker thread and load the users and parameter files. Any
    /// may fail: the app still starts and shows why.
    pub fn new(options: &AppOptions) -> Self {
        let repaint = Arc::new(OnceLock::new());
        let mut status = RunningStatus {
            state: RigState::Connecting,
            ..RunningStatus::default()
        };
        let connecting = Some(start_rig(&options.rig, Arc::clone(&repaint)));
        let users = UserStore::load(&options.users_path).map_err(|e| e.to_string());
        if let Err(e) = &users {
            status.push(LogLevel::Error, format!("Login unavailable: {e}"));
        }
        let vision_params_from_file = options.vision_config.exists();
        let yolk = if vision_params_from_file {
            YolkParams::load(&options.vision_config).unwrap_or_else(|e| {
                status.push(
                    LogLevel::Error,
                    format!("Recognition parameters not loaded, using defaults: {e}"),
                );
                YolkParams::default()
            })
        } else {
            YolkParams::default()
        };
        let run_panel = RunPanel::default();
        let no_injector = InjectorSettings {
            volume_nl: 0.0,
            rate_nl_per_s: 0.0,
        };
        let mut params = Parameters::new(InjectionPoints::holding([0.0; 3]), no_injector);
        params.illumination = options.rig.illumination;
        let image = ImageDisplay::default();
        let wake = Arc::clone(&repaint);
        let vision = VisionWorker::start(Some(Arc::new(move || {
            if let Some(ctx) = wake.get() {
                ctx.request_repaint();
            }
        })));
        Self {
            rig: None,
            connecting,
            stage_from_pixel: None,
            vision_params_from_file,
            vision,
            users,
            session: None,
            login: LoginDialog::recording_in(options.rig.journal_path.clone()),
            users_window: UsersWindow::recording_in(options.rig.journal_path.clone()),
            audit_window: Default::default(),
            parameter_audit: Default::default(),
            buttons: FunctionButtons,
            params,
            vision_params: VisionParameters {
                params: yolk,
                path: options.vision_config.clone(),
            },
            data: DataDisplay,
            run_panel,
            journal_path: options.rig.journal_path.clone(),
            snapshot: DataSnapshot::default(),
            pictures: PictureList::new(options.picture_folder.clone()),
            image,
            status,
            help_open: false,
            imd: ImdWindow::default(),
            repaint,
            background: crossbeam_channel::unbounded(),
            displayed_bgr: None,
            recognition_generation: 0,
            frame_times_ms: VecDeque::new(),
            live_frames: VecDeque::new(),
        }
    }

    /// The logged-in session, if any.
    pub fn session(&self) -> Option<&Session> {
        self.session.as_ref()
    }

    /// The running-status region (state, log, last error).
    pub fn status(&self) -> &RunningStatus {
        &self.status
    }

    /// The data-display snapshot of the last frame.
    pub fn data(&self) -> &DataSnapshot {
        &self.snapshot
    }

    /// The rig, once it started.
    pub fn rig(&self) -> Option<&RigHandle> {
        self.rig.as_ref()
    }

    /// Take the rig from its worker once it is open, and show what the journal held for it.
    fn receive_rig(&mut self) {
        let Some(opened) = self.connecting.as_ref().and_then(|rx| rx.try_recv().ok()) else {
            return;
        };
        self.connecting = None;
        let rig = match opened {
            Ok(rig) => rig,
            Err(e) => {
                self.status.state = RigState::Unavailable;
                self.status
                    .push(LogLevel::Error, format!("The rig could not start: {e}"));
                return;
            }
        };
        let status = &mut self.status;
        status.state = RigState::Idle;
        status.push(LogLevel::Info, format!("Rig started: {}", rig.layout.name));
        for w in &rig.warnings {
            status.push(LogLevel::Warn, w.clone());
        }
        let n = &rig.names;
        status.devices = vec![
            ("stage", n.stage.clone()),
            ("manipulator", n.manipulator.clone()),
            ("injector", n.injector.clone()),
            ("camera", n.camera.clone()),
        ];
        for r in &rig.stored.interrupted {
            status.push(
                LogLevel::Warn,
                format!(
                    "Run {} was interrupted: Resume run {} continues it",
                    r.id, r.id
                ),
            );
        }
        self.run_panel.interrupted = rig.stored.interrupted.iter().map(|r| r.id).collect();
        self.params.injector = rig.initial_injector;
        match &rig.stored.taught {
            Some(t) => {
                self.params.points = InjectionPoints::from_injection_point(t.injection_point_um);
                self.params.taught_b = true;
            }
            None => self.status.push(
                LogLevel::Warn,
                "Injection point B is not taught for this rig: Teach B or Find needle tip",
            ),
        }
        match rig.stored.calibration {
            Some(s) => self.calibrated(s),
            None => self.status.push(
                LogLevel::Warn,
                "No visual calibration for this objective yet: run Visual calibration",
            ),
        }
        let read = (&self.params, &self.vision_params.params);
        self.parameter_audit.baseline(read);
        self.rig = Some(rig);
    }

    /// A calibration is in force: the image scale and (unless the recognition parameters came
    /// from the user's file) the recognition's size limits follow it.
    pub(super) fn calibrated(&mut self, s: StageFromPixel) {
        let [[a, b], [c, d]] = s.0;
        let um_per_px = (a * d - b * c).abs().sqrt();
        self.stage_from_pixel = Some(s);
        self.image.um_per_px = Some(um_per_px);
        if !self.vision_params_from_file {
            self.vision_params.params.um_per_px = um_per_px;
        }
    }

    /// The image display region (view source, recognition overlay).
    pub fn image_display(&self) -> &ImageDisplay {
        &self.image
    }

    /// What the large view shows.
    pub fn view_source(&self) -> &ViewSource {
        &self.image.source
    }

    /// The run results region (run, metrics, interrupted runs).
    pub fn run_panel(&self) -> &RunPanel {
        &self.run_panel
    }

    /// The picture list region.
    pub fn pictures(&self) -> &PictureList {
        &self.pictures
    }

    /// The yolk detector's parameters in force.
    pub fn vision_params(&self) -> &YolkParams {
        &self.vision_params.params
    }

    /// The Audit window.
    pub fn audit_window(&self) -> &super::audit_window::AuditWindow {
        &self.audit_window
    }

    /// The IMD workflow window.
    pub fn imd(&self) -> &ImdWindow {
        &self.imd
    }

    /// Draw one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let started = Instant::now();
        let ctx = ui.ctx().clone();
        let _ = self.repaint.set(ctx.clone());
        self.receive_rig();
        self.drain_events();
        self.drain_vision(&ctx);
        self.receive_frame(&ctx);
        self.receive_background(&ctx);
        self.update_snapshot();
        let mut commands = Vec::new();
        self.regions_ui(ui, &mut commands);
        if let Some(session) = self
            .login
            .show(&ctx, self.users.as_mut().map_err(|e| e.as_str()))
        {
            self.status.push(
                LogLevel::Info,
                format!("{} logged in ({:?})", session.user, session.role),
            );
            self.session = Some(session);
        }
        for note in self.login.take_notes() {
            self.status.push(LogLevel::Warn, note);
        }
        self.users_window
            .ui(&ctx, self.session.as_ref(), &mut self.users);
        self.audit_window
            .ui(&ctx, self.session.as_ref(), &self.journal_path);
        egui::Window::new("Help")
            .open(&mut self.help_open)
            .show(&ctx, super::help::help_ui);
        let operator = self.session.as_ref().map(|s| s.user.as_str());
        self.imd.ui(&ctx, operator, &self.journal_path);
        for command in commands {
            self.execute(command, &ctx);
        }
        self.audit_parameters(&ctx);
        self.record_frame_time(started);
        if matches!(
            self.status.state,
            RigState::Running(_) | RigState::Connecting
        ) {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
    }

    fn regions_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        let logged_in = self.session.is_some();
        let may_save = self
            .session
            .as_ref()
            .is_some_and(|s| crate::auth::may(s.role, crate::auth::Permission::EditDefaults));
        let state = ButtonState {
            logged_in,
            video_on: self.rig.as_ref().is_some_and(|r| r.grabber.video_on()),
            rig_ready: self.rig.is_some(),
            has_image: self.displayed_bgr.is_some(),
            interrupted_run: self.run_panel.interrupted.first().copied(),
            points: self.params.points,
            taught_b: self.params.taught_b,
            calibrated: self.stage_from_pixel.is_some(),
            stage_step_um: self.params.stage_step_um,
            needle_step_um: self.params.needle_step_um,
        };
        let queue: Vec<String> = self
            .rig
            .as_ref()
            .map(|r| {
                r.board
                    .queued()
                    .into_iter()
                    .map(|(_, label, _)| label)
                    .collect()
            })
            .unwrap_or_default();
        let Self {
            buttons,
            params,
            vision_params,
            data,
            run_panel,
            snapshot,
            pictures,
            image,
            status,
            session,
            imd,
            users_window,
            audit_window,
            ..
        } = self;
        egui::Panel::top("region1_function_buttons").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.heading("microinject");
                match session {
                    Some(s) => ui.label(format!("logged in: {}", s.user)),
                    None => ui.weak("not logged in"),
                };
                ui.toggle_value(&mut imd.open, "IMD workflow");
                users_window.toggle_ui(ui, session.as_ref());
                audit_window.toggle_ui(ui, session.as_ref());
            });
            buttons.ui(ui, &state, commands);
        });
        egui::Panel::right("region6_running_status")
            .default_size(330.0)
            .show(ui, |ui| {
                ui.strong("Running status");
                status.ui(ui, &queue);
            });
        egui::Panel::left("regions_2_3_4")
            .default_size(340.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    egui::CollapsingHeader::new("Parameter settings")
                        .default_open(true)
                        .show(ui, |ui| params.ui(ui, logged_in, commands));
                    egui::CollapsingHeader::new("Recognition parameters")
                        .default_open(false)
                        .show(ui, |ui| vision_params.ui(ui, logged_in, may_save, commands));
                    egui::CollapsingHeader::new("Data display")
                        .default_open(true)
                        .show(ui, |ui| data.ui(ui, snapshot));
                    egui::CollapsingHeader::new("Run results")
                        .default_open(true)
                        .show(ui, |ui| run_panel.ui(ui, logged_in, commands));
                    egui::CollapsingHeader::new("Picture list")
                        .default_open(true)
                        .show(ui, |ui| pictures.ui(ui, commands));
                });
            });
        egui::CentralPanel::default()
            .show(ui, |ui| image.ui(ui, &mut pictures.labelling, commands));
    }
}

impl eframe::App for MicroinjectApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        MicroinjectApp::ui(self, ui);
    }
}

/// Open the rig on a worker thread; its result arrives on the returned channel.
fn start_rig(
    options: &RigStartOptions,
    repaint: Arc<OnceLock<egui::Context>>,
) -> Receiver<Result<RigHandle, String>> {
    let (tx, rx) = crossbeam_channel::bounded(1);
    let options = options.clone();
    std::thread::spawn(move || {
        let started = RigHandle::start(&options, Arc::clone(&repaint)).map_err(|e| e.to_string());
        let _ = tx.send(started);
        if let Some(ctx) = repaint.get() {
            ctx.request_repaint();
        }
    });
    rx
}
