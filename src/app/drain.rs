//! What the main window takes in each frame before drawing: worker events, recognition results,
//! the newest live frame, background file work, and the data-display snapshot.

use super::data_display::DataSnapshot;
use super::image_display::{DetectionOverlay, ViewSource};
use super::main_window::{Background, MicroinjectApp};
use super::run_metrics::RunPanel;
use super::running_status::RigState;
use super::running_status::RunningStatus;
use crate::runtime::vision::VisionEvent;
use crate::store::Outcome;
use crate::tasks::{Event, LogLevel};
use crate::vision::zebrafish::Outcome as Recognised;
use crate::workflow::RigEvent;
use crate::workflow::batch::BatchEvent;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

impl MicroinjectApp {
    pub(super) fn drain_events(&mut self) {
        let Some(rig) = &self.rig else { return };
        let mut calibrated = None;
        for event in rig.events.try_iter() {
            if matches!(
                event,
                Event::Finished { .. } | Event::Failed { .. } | Event::Cancelled { .. }
            ) {
                self.image.run_target_px = None;
            }
            let s = &mut self.status;
            let d = &mut self.snapshot;
            match event {
                Event::Queued { .. } => {}
                Event::Started { label, .. } => {
                    s.push(LogLevel::Info, format!("started: {label}"));
                    s.state = RigState::Running(label);
                }
                Event::Progress { message, .. } => s.push(LogLevel::Info, format!("  {message}")),
                Event::Finished { label, .. } => {
                    d.tasks_done += 1;
                    s.push(LogLevel::Info, format!("done: {label}"));
                    s.state = RigState::Idle;
                }
                Event::Failed { label, error, .. } => {
                    d.tasks_failed += 1;
                    s.push(LogLevel::Error, format!("{label} failed: {error}"));
                    s.state = RigState::Idle;
                }
                Event::Cancelled { label, .. } => {
                    d.tasks_cancelled += 1;
                    s.push(LogLevel::Warn, format!("stopped: {label}"));
                    s.state = RigState::Idle;
                }
                Event::Log { level, message } => s.push(level, message),
                Event::Data(RigEvent::Injected { volume_nl }) => {
                    d.injections += 1;
                    s.push(LogLevel::Info, format!("Injected {volume_nl:.1} nL"));
                }
                Event::Data(RigEvent::Batch(e)) => {
                    if let BatchEvent::Sample(st) = &e {
                        self.image.run_target_px = st.target_c_px;
                    }
                    batch_event(e, s, d, &mut self.run_panel);
                }
                Event::Data(RigEvent::InjectorProgrammed(p)) => s.push(
                    LogLevel::Info,
                    format!(
                        "Injector set to {:.1} nL at {:.1} nL/s",
                        p.volume_nl, p.rate_nl_per_s
                    ),
                ),
                Event::Data(RigEvent::Taught(points)) => {
                    let [x, y, z] = points.injection_point_um;
                    s.push(
                        LogLevel::Info,
                        format!("Injection point B taught: ({x:.1}, {y:.1}, {z:.1}) µm"),
                    );
                    self.params.points = points;
                    self.params.taught_b = true;
                }
                Event::Data(RigEvent::Calibrated(scale)) => calibrated = Some(scale),
            }
        }
        if let Some(scale) = calibrated {
            self.calibrated(scale);
        }
    }

    pub(super) fn drain_vision(&mut self, ctx: &egui::Context) {
        for event in self.vision.events.try_iter().collect::<Vec<_>>() {
            match event {
                VisionEvent::Done(r) if r.generation == self.recognition_generation => {
                    self.image.set_steps(ctx, r.steps);
                    let (overlay, line) = match &r.outcome {
                        Recognised::Found {
                            center_px,
                            radius_px,
                            roi,
                        } => {
                            self.snapshot.target_px = Some(*center_px);
                            (
                                DetectionOverlay {
                                    roi: Some(*roi),
                                    circles: r.circles,
                                    target: Some((*center_px, *radius_px)),
                                    reason: None,
                                },
                                format!(
                                    "Visual recognition: target C at ({:.0}, {:.0}) px, r = {:.0} px, K = {}",
                                    center_px[0], center_px[1], radius_px, r.threshold
                                ),
                            )
                        }
                        Recognised::NotFound { reason } => {
                            self.snapshot.target_px = None;
                            (
                                DetectionOverlay {
                                    circles: r.circles,
                                    reason: Some(reason.to_string()),
                                    ..DetectionOverlay::default()
                                },
                                format!("Visual recognition: nothing found ({reason})"),
                            )
                        }
                    };
                    self.image.overlay = Some(overlay);
                    self.status.push(LogLevel::Info, line);
                }
                VisionEvent::Failed { generation, error }
                    if generation == self.recognition_generation =>
                {
                    self.status.push(
                        LogLevel::Error,
                        format!("Visual recognition failed: {error}"),
                    );
                }
                VisionEvent::Done(_) | VisionEvent::Failed { .. } => {}
            }
        }
    }

    pub(super) fn receive_frame(&mut self, ctx: &egui::Context) {
        let Some(rig) = &self.rig else { return };
        if let Some(e) = rig.grabber.last_error()
            && self.status.last_error.as_deref() != Some(e.as_str())
        {
            self.status.push(LogLevel::Error, e);
        }
        let Some(frame) = rig.grabber.take_latest() else {
            return;
        };
        let now = Instant::now();
        self.live_frames.push_back(now);
        while self
            .live_frames
            .front()
            .is_some_and(|t| now.duration_since(*t).as_secs_f64() > 1.0)
        {
            self.live_frames.pop_front();
        }
        if matches!(self.image.source, ViewSource::Live | ViewSource::Empty) {
            self.displayed_bgr = Some(frame.bgr);
            self.image.show(ctx, frame.rgb, ViewSource::Live);
        }
    }

    pub(super) fn receive_background(&mut self, ctx: &egui::Context) {
        for result in self.background.1.try_iter().collect::<Vec<_>>() {
            match result {
                Background::Folder(folder) => self.pictures.set_folder(folder),
                Background::Picture(path, Ok((rgb, bgr))) => {
                    self.pictures.selected = Some(path.clone());
                    self.displayed_bgr = Some(Arc::new(bgr));
                    self.image.show(ctx, rgb, ViewSource::Picture(path));
                }
                Background::Picture(path, Err(e)) => {
                    self.status.push(
                        LogLevel::Error,
                        format!("Cannot show {}: {e}", path.display()),
                    );
                }
                Background::Saved(Ok(path)) => {
                    self.status
                        .push(LogLevel::Info, format!("Snapped {}", path.display()));
                    self.pictures.refresh();
                    self.image.source = ViewSource::Snapped(path);
                }
                Background::YolkLabels { folder, read } => {
                    self.pictures.labelling.read_done(&folder, read)
                }
                Background::YolkLabelSaved {
                    folder,
                    file,
                    saved,
                } => {
                    match &saved {
                        Ok(labels) => self.status.push(
                            LogLevel::Info,
                            format!("Yolk label of {file} saved to {}", labels.path.display()),
                        ),
                        Err(e) => self
                            .status
                            .push(LogLevel::Error, format!("Yolk label of {file}: {e}")),
                    }
                    self.pictures.labelling.save_done(&folder, &file, saved);
                }
                Background::Note(Ok(words)) => self.status.push(LogLevel::Info, words),
                Background::Note(Err(e)) => self.status.push(LogLevel::Error, e),
                Background::Inspected {
                    run,
                    well,
                    success,
                    metrics,
                    words,
                } => {
                    self.status.push(LogLevel::Info, words);
                    self.run_panel.inspected(run, well, success, metrics);
                }
                Background::Saved(Err(e)) => self
                    .status
                    .push(LogLevel::Error, format!("Snap failed: {e}")),
            }
        }
    }

    pub(super) fn update_snapshot(&mut self) {
        let d = &mut self.snapshot;
        if d.run_progress.is_none() {
            d.standby_um = Some(self.params.points.standby_point_um);
            d.injection_um = Some(self.params.points.injection_point_um);
        }
        d.live_fps = self.live_frames.len() as f64;
        d.ui_frame_ms = median(&self.frame_times_ms);
        let Some(rig) = &self.rig else { return };
        let reports = rig.reports();
        d.stage_um = reports.stage.map(|s| s.position_um);
        d.stage_target_um = reports.stage.and_then(|s| s.moving_to_um);
        d.needle_um = reports.needle.map(|n| n.position_um);
        d.needle_target_um = reports.needle.and_then(|n| n.moving_to_um);
        d.device_error = reports.last_error;
        d.rig_time_s = rig.clock.now().as_secs_f64();
    }

    pub(super) fn record_frame_time(&mut self, started: Instant) {
        self.frame_times_ms
            .push_back(started.elapsed().as_secs_f64() * 1e3);
        while self.frame_times_ms.len() > 60 {
            self.frame_times_ms.pop_front();
        }
    }
}

/// Auto microinjection progress into the running status, the data display and the run panel.
fn batch_event(e: BatchEvent, s: &mut RunningStatus, d: &mut DataSnapshot, run: &mut RunPanel) {
    match e {
        BatchEvent::Started {
            run: id,
            total,
            done,
        } => {
            if run.run != Some(id) {
                run.samples.clear();
            }
            run.run = Some(id);
            run.interrupted.retain(|r| *r != id);
            s.push(
                LogLevel::Info,
                format!("Run {id}: {total} grooves, {done} already done"),
            );
        }
        BatchEvent::Sample(st) => {
            d.well = Some((st.m, st.n, format!("{:?}", st.phase)));
            d.target_px = st.target_c_px;
            d.run_progress = Some((st.seq, st.total));
            d.standby_um = Some(st.standby_point_um);
            d.injection_um = Some(st.injection_point_um);
        }
        BatchEvent::Outcome {
            m,
            n,
            outcome,
            success,
        } => {
            if outcome == Outcome::Injected {
                d.injections += 1;
                run.injected((m, n), success);
            }
            let judged = match success {
                Some(true) => ", success",
                Some(false) => ", missed",
                None => "",
            };
            s.push(
                LogLevel::Info,
                format!("M = {m}, N = {n}: {outcome:?}{judged}"),
            );
        }
        BatchEvent::Metrics(m) => run.metrics = Some(m),
    }
}

fn median(values: &VecDeque<f64>) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
