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
use super::vision_parameters::VisionParameters;
use crate::auth::{Session, UserStore};
use crate::runtime::vision::VisionWorker;
use crate::runtime::{SimRigHandle, SimRigOptions};
use crate::sim::CameraModel;
use crate::tasks::LogLevel;
use crate::vision::zebrafish::YolkParams;
use crate::workflow::InjectionPoints;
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
    /// The simulated rig to run.
    pub rig: SimRigOptions,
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
}

/// The operator application.
pub struct MicroinjectApp {
    pub(super) rig: Option<SimRigHandle>,
    pub(super) vision: VisionWorker,
    pub(super) users: Result<UserStore, String>,
    pub(super) session: Option<Session>,
    pub(super) login: LoginDialog,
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
    pub(super) displayed_bgr: Option<Mat>,
    /// Generation of the newest recognition asked for; older results are dropped.
    pub(super) recognition_generation: u64,
    pub(super) frame_times_ms: VecDeque<f64>,
    pub(super) live_frames: VecDeque<Instant>,
}

impl MicroinjectApp {
    /// Start the rig and load the users and parameter files. Any may fail: the app still starts
    /// and shows why.
    pub fn new(options: &AppOptions) -> Self {
        let repaint = Arc::new(OnceLock::new());
        let mut status = RunningStatus::default();
        let rig = match SimRigHandle::start(&options.rig, Arc::clone(&repaint)) {
            Ok(rig) => {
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
                Some(rig)
            }
            Err(e) => {
                status.state = RigState::Unavailable;
                status.push(LogLevel::Error, format!("The rig could not start: {e}"));
                None
            }
        };
        let users = UserStore::load(&options.users_path).map_err(|e| e.to_string());
        if let Err(e) = &users {
            status.push(LogLevel::Error, format!("Login unavailable: {e}"));
        }
        let camera = CameraModel::default();
        let sim_defaults = || YolkParams {
            um_per_px: camera.um_per_px,
            ..YolkParams::default()
        };
        let yolk = if options.vision_config.exists() {
            YolkParams::load(&options.vision_config).unwrap_or_else(|e| {
                status.push(
                    LogLevel::Error,
                    format!("Recognition parameters not loaded, using defaults: {e}"),
                );
                sim_defaults()
            })
        } else {
            sim_defaults()
        };
        let mut run_panel = RunPanel::default();
        match crate::store::Journal::open(&options.rig.journal_path)
            .and_then(|j| j.interrupted_runs())
        {
            Ok(runs) => {
                for r in &runs {
                    status.push(
                        LogLevel::Warn,
                        format!(
                            "Run {} was interrupted: Resume run {} continues it",
                            r.id, r.id
                        ),
                    );
                }
                run_panel.interrupted = runs.iter().map(|r| r.id).collect();
            }
            Err(e) => status.push(LogLevel::Error, format!("Journal unavailable: {e}")),
        }
        let defaults = crate::devices::sim::SimRigConfig::default();
        let mut params = match &rig {
            Some(r) => Parameters::new(r.initial_points, r.initial_injector),
            None => Parameters::new(
                InjectionPoints::from_injection_point(defaults.needle_tip_at_axis_um),
                defaults.injector_settings(),
            ),
        };
        params.illumination = options.rig.illumination;
        let mut image = ImageDisplay::default();
        image.um_per_px = Some(camera.um_per_px);
        let wake = Arc::clone(&repaint);
        let vision = VisionWorker::start(Some(Arc::new(move || {
            if let Some(ctx) = wake.get() {
                ctx.request_repaint();
            }
        })));
        Self {
            rig,
            vision,
            users,
            session: None,
            login: LoginDialog::default(),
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

    /// The simulated rig, when it started.
    pub fn rig(&self) -> Option<&SimRigHandle> {
        self.rig.as_ref()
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

    /// The IMD workflow window.
    pub fn imd(&self) -> &ImdWindow {
        &self.imd
    }

    /// Draw one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let started = Instant::now();
        let ctx = ui.ctx().clone();
        let _ = self.repaint.set(ctx.clone());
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
        egui::Window::new("Help")
            .open(&mut self.help_open)
            .show(&ctx, super::help::help_ui);
        self.imd.ui(&ctx, self.session.is_some());
        for command in commands {
            self.execute(command, &ctx);
        }
        self.record_frame_time(started);
        if matches!(self.status.state, RigState::Running(_)) {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
    }

    fn regions_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        let logged_in = self.session.is_some();
        let state = ButtonState {
            logged_in,
            video_on: self.rig.as_ref().is_some_and(|r| r.grabber.video_on()),
            rig_ready: self.rig.is_some(),
            has_image: self.displayed_bgr.is_some(),
            interrupted_run: self.run_panel.interrupted.first().copied(),
            points: self.params.points,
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
                        .show(ui, |ui| vision_params.ui(ui, logged_in, commands));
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
        egui::CentralPanel::default().show(ui, |ui| image.ui(ui, commands));
    }
}

impl eframe::App for MicroinjectApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        MicroinjectApp::ui(self, ui);
    }
}
