//! End-of-frame command execution: tasks go to the queue, Stop trips the cancel signal, file work
//! and recognition run off the UI thread.

use super::command::Command;
use super::data_display::DataSnapshot;
use super::image_display::ViewSource;
use super::main_window::{Background, MicroinjectApp};
use super::parameters::illumination_name;
use crate::auth::{Permission, may};
use crate::runtime::grabber::mat_to_color_image;
use crate::runtime::vision::RecognizeTask;
use crate::tasks::LogLevel;
use crate::workflow::task::AutoRequest;
use crate::workflow::{ManualTask, Task};
use opencv::core::Mat;
use opencv::prelude::MatTraitConst;
use std::path::{Path, PathBuf};

impl MicroinjectApp {
    pub(super) fn execute(&mut self, command: Command, ctx: &egui::Context) {
        let logged_in = self.session.is_some();
        match command {
            Command::Submit(task) | Command::SubmitUrgent(task) if !logged_in => {
                self.status.push(
                    LogLevel::Warn,
                    format!("Log in first: {task:?} not started"),
                );
            }
            Command::Submit(task) => self.submit(task, false),
            Command::SubmitUrgent(task) => self.submit(task, true),
            Command::Stop => {
                if let Some(r) = &self.rig {
                    r.board.stop();
                }
                self.imd.stop();
                self.vision.cancel_waiting();
                self.status.push(
                    LogLevel::Warn,
                    "Stop pressed: all motion halted, queue cleared",
                );
            }
            Command::OpenLogin => self.login.open = true,
            Command::Logout => {
                if let Some(s) = self.session.take() {
                    self.status
                        .push(LogLevel::Info, format!("{} logged out", s.user));
                    let what = format!("user {}", s.user);
                    let event = crate::store::AuditEvent::new(
                        &s.user,
                        crate::store::AuditKind::Logout,
                        what,
                    );
                    self.record_audit(event);
                }
            }
            Command::ToggleHelp => self.help_open = !self.help_open,
            Command::Exit => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            Command::SetVideo(on) => {
                if let Some(r) = &self.rig {
                    r.grabber.set_video(on);
                }
                if on {
                    self.image.go_live();
                }
            }
            Command::Snap => self.snap(ctx),
            Command::ShowPicture(path) => self.load_picture(path),
            Command::ShowLive => self.image.go_live(),
            Command::BrowseFolder => self.browse_folder(),
            Command::ReadYolkLabels(folder) => self.read_yolk_labels(folder, ctx),
            Command::SaveYolkLabel(path, label) => self.save_yolk_label(path, *label, ctx),
            Command::SetFocus(z) if logged_in => {
                if let Some(m) = self.rig.as_ref().and_then(|r| r.microscope.as_ref()) {
                    m.set_focus_um(z);
                }
            }
            Command::SetIllumination(i) if logged_in => {
                let microscope = self.rig.as_ref().and_then(|r| r.microscope.as_ref());
                if let Some(m) = microscope {
                    m.set_illumination(i);
                    let words = format!("Illumination: {}", illumination_name(i));
                    self.status.push(LogLevel::Info, words);
                } else {
                    let words =
                        "Illumination is set on the microscope: the camera is not simulated";
                    self.status.push(LogLevel::Warn, words);
                }
            }
            Command::SetFocus(_) | Command::SetIllumination(_) => {}
            Command::ApplyInjector(s) => {
                self.submit(Task::Manual(ManualTask::SetInjector(s)), false)
            }
            Command::Recognize => self.recognize(),
            Command::VisionParamsChanged => {
                if !matches!(self.image.source, ViewSource::Live | ViewSource::Empty) {
                    self.recognize();
                }
            }
            Command::SaveVisionParams => self.save_vision_params(),
            Command::AutoMicroinjection => self.auto_microinjection(None),
            Command::VisualCalibration => {
                if let Some(session) = &self.session {
                    let operator = session.user.clone();
                    self.submit(Task::VisualCalibration { operator }, false);
                }
            }
            Command::TeachInjectionPoint => {
                if let Some(session) = &self.session {
                    let operator = session.user.clone();
                    self.submit(Task::TeachInjectionPoint { operator }, false);
                }
            }
            Command::FindInjectionPoint => {
                if let Some(session) = &self.session {
                    let operator = session.user.clone();
                    self.submit(Task::FindInjectionPoint { operator }, false);
                }
            }
            Command::ConfirmSuccess(run, well, success) => self.confirm_success(run, well, success),
            Command::ResumeRun(run) => self.auto_microinjection(Some(run)),
            Command::ExportRunCsv(run) => self.export_run_csv(run),
            Command::SaveSurvivors(run, n_sur) => self.save_survivors(run, n_sur),
        }
    }

    /// Auto microinjection (seed 001 Fig. 6) as one task on the motion worker; live video is
    /// switched on because the workflow takes its images from it.
    fn auto_microinjection(&mut self, resume: Option<crate::store::RunId>) {
        let Some(session) = &self.session else { return };
        if let Some(r) = &self.rig {
            r.grabber.set_video(true);
        }
        self.image.go_live();
        let request = AutoRequest {
            points: self.params.points,
            yolk: self.vision_params.params.clone(),
            operator: session.user.clone(),
            resume,
        };
        self.submit(Task::AutoMicroinjection(Box::new(request)), false);
    }

    /// Write run `run` as CSV next to the journal (`run-<id>.csv`), in the background.
    fn export_run_csv(&mut self, run: crate::store::RunId) {
        let journal = self.journal_path.clone();
        let group = self.rig.as_ref().map_or(11, |r| r.layout.columns as usize);
        let tx = self.background.0.clone();
        std::thread::spawn(move || {
            let path = journal.with_file_name(format!("run-{run}.csv"));
            let outcome = crate::store::Journal::open(&journal)
                .map_err(|e| e.to_string())
                .and_then(|j| {
                    crate::store::export::write_run_csv(&j, run, group, &path)
                        .map_err(|e| e.to_string())
                })
                .map(|()| format!("Run {run} exported to {}", path.display()));
            let _ = tx.send(Background::Note(outcome));
        });
    }

    /// Record the operator's inspection of groove `well` of run `run`, in the background; the
    /// run panel's metrics follow from the journal.
    fn confirm_success(&mut self, run: crate::store::RunId, well: (u32, u32), success: bool) {
        let Some(session) = &self.session else { return };
        let (journal, by) = (self.journal_path.clone(), session.user.clone());
        let group = self.rig.as_ref().map_or(11, |r| r.layout.columns as usize);
        let tx = self.background.0.clone();
        std::thread::spawn(move || {
            let outcome = crate::store::Journal::open(&journal)
                .and_then(|mut j| {
                    j.set_success(run, well, success, &by)?;
                    let attempts = j.attempts(run)?;
                    let n_sur = j.run(run)?.n_sur;
                    Ok(crate::workflow::metrics::run_metrics(
                        &attempts, group, n_sur,
                    ))
                })
                .map_err(|e| e.to_string());
            let word = if success { "injected" } else { "failed" };
            let _ = tx.send(match outcome {
                Ok(metrics) => Background::Inspected {
                    run,
                    well,
                    success,
                    metrics,
                    words: format!("Run {run} M = {}, N = {}: {word} (by {by})", well.0, well.1),
                },
                Err(e) => Background::Note(Err(e)),
            });
        });
    }

    /// Record the survivors of run `run` (N_sur), in the background.
    fn save_survivors(&mut self, run: crate::store::RunId, n_sur: u32) {
        let Some(session) = &self.session else { return };
        let (journal, by) = (self.journal_path.clone(), session.user.clone());
        let tx = self.background.0.clone();
        std::thread::spawn(move || {
            let outcome = crate::store::Journal::open(&journal)
                .and_then(|mut j| j.set_survivors(run, n_sur, &by))
                .map_err(|e| e.to_string())
                .map(|()| format!("Run {run}: N_sur = {n_sur} recorded by {by}"));
            let _ = tx.send(Background::Note(outcome));
        });
    }

    fn submit(&mut self, task: Task, urgent: bool) {
        if self.session.is_none() {
            return;
        }
        if matches!(task, Task::Manual(ManualTask::Start { .. })) {
            self.snapshot = DataSnapshot::default();
        }
        if let Some(r) = &self.rig {
            if urgent {
                r.board.submit_urgent(task);
            } else {
                r.board.submit(task);
            }
        }
    }

    /// Visual recognition of seed 001 Fig. 1 on the image in the large view; a live frame is held
    /// still so the marks stay on the frame they were found in.
    fn recognize(&mut self) {
        let Some(frame) = self.displayed_bgr.clone() else {
            self.status
                .push(LogLevel::Warn, "Visual recognition: no image yet");
            return;
        };
        if self.image.source == ViewSource::Live {
            self.image.source = ViewSource::Frozen;
        }
        self.recognition_generation += 1;
        self.vision.submit(RecognizeTask {
            frame,
            params: self.vision_params.params.clone(),
            generation: self.recognition_generation,
        });
    }

    /// Save the recognition parameters to the file the app loads them from at start: the
    /// defaults of every later session, so an admin action ([`Permission::EditDefaults`]).
    fn save_vision_params(&mut self) {
        let path = self.vision_params.path.clone();
        let Some(session) = self.session.as_ref() else {
            let words = "Log in first: recognition parameters not saved";
            self.status.push(LogLevel::Warn, words);
            return;
        };
        if !may(session.role, Permission::EditDefaults) {
            let words = format!(
                "Not saved: only an admin may change the default recognition parameters in {}; \
                 {} ({}) can use the changed values in this session only",
                path.display(),
                session.user,
                session.role
            );
            self.status.push(LogLevel::Warn, words);
            return;
        }
        let outcome = toml::to_string_pretty(&self.vision_params.params)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                crate::atomic_file::write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string())
            });
        match outcome {
            Ok(()) => self.status.push(
                LogLevel::Info,
                format!("Recognition parameters saved to {}", path.display()),
            ),
            Err(e) => self.status.push(
                LogLevel::Error,
                format!("Cannot save {}: {e}", path.display()),
            ),
        }
    }

    /// Hold the current live frame still and save it to the picture folder in the background.
    fn snap(&mut self, ctx: &egui::Context) {
        let Some(bgr) = self.displayed_bgr.clone() else {
            self.status.push(LogLevel::Warn, "Snap: no live frame yet");
            return;
        };
        if self.image.source == ViewSource::Live {
            match mat_to_color_image(&bgr) {
                Ok(rgb) => self.image.show(ctx, rgb, ViewSource::Frozen),
                Err(e) => self.status.push(LogLevel::Error, format!("Snap: {e}")),
            }
        }
        let folder = self.pictures.folder.clone();
        let tx = self.background.0.clone();
        std::thread::spawn(move || {
            let _ = tx.send(Background::Saved(save_snapshot(&folder, &bgr)));
        });
    }

    fn load_picture(&mut self, path: PathBuf) {
        let tx = self.background.0.clone();
        std::thread::spawn(move || {
            let image = load_image(&path);
            let _ = tx.send(Background::Picture(path, image));
        });
    }

    /// Read a picture folder's `labels.jsonl` in the background.
    fn read_yolk_labels(&mut self, folder: PathBuf, ctx: &egui::Context) {
        let (tx, ctx) = (self.background.0.clone(), ctx.clone());
        std::thread::spawn(move || {
            let read =
                crate::replay::labels::read_folder_labels(&folder).map_err(|e| e.to_string());
            let _ = tx.send(Background::YolkLabels { folder, read });
            ctx.request_repaint();
        });
    }

    /// Write one picture's yolk label into the labels file at `path` in the background (the
    /// file is refused, untouched, when it has a line that cannot be read).
    fn save_yolk_label(
        &mut self,
        path: PathBuf,
        label: crate::replay::labels::YolkLabel,
        ctx: &egui::Context,
    ) {
        let (tx, ctx) = (self.background.0.clone(), ctx.clone());
        std::thread::spawn(move || {
            let saved = crate::replay::labels::save_label(&path, &label).map_err(|e| e.to_string());
            let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let file = label.file;
            let _ = tx.send(Background::YolkLabelSaved {
                folder,
                file,
                saved,
            });
            ctx.request_repaint();
        });
    }

    fn browse_folder(&mut self) {
        let tx = self.background.0.clone();
        let start = self.pictures.folder.clone();
        std::thread::spawn(move || {
            if let Some(folder) = rfd::FileDialog::new().set_directory(start).pick_folder() {
                let _ = tx.send(Background::Folder(folder));
            }
        });
    }
}

/// Save a frame as `snap-<unix ms>.png` in `folder` (created if missing).
fn save_snapshot(folder: &Path, bgr: &Mat) -> Result<PathBuf, String> {
    std::fs::create_dir_all(folder)
        .map_err(|e| format!("cannot create {}: {e}", folder.display()))?;
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    let path = folder.join(format!("snap-{ms}.png"));
    match opencv::imgcodecs::imwrite_def(&path, bgr) {
        Ok(true) => Ok(path),
        Ok(false) => Err(format!("cannot write {}", path.display())),
        Err(e) => Err(format!("cannot write {}: {e}", path.display())),
    }
}

/// Read an image file for display and recognition; a corrupt or unreadable file is an error
/// naming it.
fn load_image(path: &Path) -> Result<(egui::ColorImage, Mat), String> {
    let bgr = opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_COLOR)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if bgr.empty() {
        return Err(format!("{} is not a readable image", path.display()));
    }
    let rgb = mat_to_color_image(&bgr).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((rgb, bgr))
}
