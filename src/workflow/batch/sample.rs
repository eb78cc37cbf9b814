//! One groove's pass through seed 001 Fig. 6 (Fig. 7a-i … vi): recognise, centre target C on
//! injection point B, intent row, needle A → B, inject, confirmed row, back out to the safe
//! point, then the rest of the way to A while the stage already moves on.

use super::events::{BatchEvent, Phase, SampleStatus};
use super::judge::InjectionCheck;
use super::params::BatchParams;
use super::run::{BatchError, BatchIo};
use super::start::BatchJob;
use crate::layout::Well;
use crate::store::{Attempt, Completion, Outcome};
use crate::tasks::{Cancel, StopAware};
use crate::vision::zebrafish::{Outcome as Detection, detect_yolk_fast};
use crate::workflow::metrics::run_metrics;
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use std::time::{Duration, Instant};

/// The running cycle: the run, its parameters and devices, and the rig time the current
/// groove's cycle began (its share of T_total).
pub(super) struct Cycle<'a, 'b> {
    job: &'a BatchJob,
    params: &'a BatchParams,
    io: BatchIo<'b>,
    cancel: &'a Cancel,
    total: usize,
    cycle_start: Duration,
    t0: Duration,
}

/// A recognised target C.
struct Target {
    c_px: [f64; 2],
    centre_px: [f64; 2],
    radius_px: f64,
    detection: String,
    real_ms: f64,
}

impl<'a, 'b> Cycle<'a, 'b> {
    pub(super) fn new(
        job: &'a BatchJob,
        params: &'a BatchParams,
        io: BatchIo<'b>,
        cancel: &'a Cancel,
        total: usize,
    ) -> Self {
        let now = io.rig.clock().now();
        Self {
            job,
            params,
            io,
            cancel,
            total,
            cycle_start: now,
            t0: now,
        }
    }

    pub(super) fn into_io(self) -> BatchIo<'b> {
        self.io
    }

    /// Every groove of `todo` (serpentine index, well), starting with the needle to A.
    pub(super) fn run_all(&mut self, todo: &[(usize, Well)]) -> Result<(), BatchError> {
        self.io.rig.retract_to_standby(self.cancel)?;
        if let Some((_, first)) = todo.first() {
            let at = self.job.groove_stage_um(first.m, first.n);
            self.io.rig.start_stage_move(at)?;
        }
        self.cycle_start = self.io.rig.clock().now();
        for (i, (seq, well)) in todo.iter().enumerate() {
            self.groove(*seq, well)?;
            if let Some((_, next)) = todo.get(i + 1) {
                let at = self.job.groove_stage_um(next.m, next.n);
                self.io.rig.start_stage_move(at)?;
            }
        }
        Ok(())
    }

    fn pace(&self) {
        if !self.params.pace.is_zero() {
            std::thread::sleep(self.params.pace);
        }
    }

    fn status(&mut self, seq: usize, well: &Well, phase: Phase, c: Option<[f64; 2]>) {
        let p = self.params.points;
        let rig_time_s = (self.io.rig.clock().now() - self.t0).as_secs_f64();
        (self.io.report)(BatchEvent::Sample(SampleStatus {
            seq,
            total: self.total,
            m: well.m,
            n: well.n,
            phase,
            standby_point_um: p.standby_point_um,
            injection_point_um: p.injection_point_um,
            target_c_px: c,
            rig_time_s,
        }));
    }

    /// The rig time of this groove's cycle, and the next cycle starts now.
    fn close_cycle(&mut self) -> f64 {
        let now = self.io.rig.clock().now();
        let cycle_s = (now - self.cycle_start).as_secs_f64();
        self.cycle_start = now;
        cycle_s
    }

    fn attempt(&self, seq: usize, well: &Well, outcome: Outcome) -> Attempt {
        Attempt {
            seq: seq as u32,
            m: well.m,
            n: well.n,
            kind: well.kind.to_string(),
            outcome,
            target_px: None,
            detection: String::new(),
            image_path: None,
            stage_um: None,
            volume_nl: None,
            success: None,
            success_by: None,
            tries: 1,
            cycle_s: 0.0,
            detect_real_ms: None,
            note: String::new(),
        }
    }

    fn outcome(
        &mut self,
        well: &Well,
        outcome: Outcome,
        success: Option<bool>,
    ) -> Result<(), BatchError> {
        (self.io.report)(BatchEvent::Outcome {
            m: well.m,
            n: well.n,
            outcome,
            success,
        });
        let attempts = self.io.journal.attempts(self.job.run)?;
        let metrics = run_metrics(&attempts, self.job.layout.columns as usize, None);
        (self.io.report)(BatchEvent::Metrics(metrics));
        Ok(())
    }

    /// One groove; a device failure before the needle went down is recorded as failed.
    fn groove(&mut self, seq: usize, well: &Well) -> Result<(), BatchError> {
        let recognised = self.recognise(seq, well);
        let (frame, target) = match recognised {
            Ok(r) => r,
            Err(e) if e.is_stop() => return Err(e),
            Err(e) => return self.failed_before_the_needle_went_down(seq, well, e),
        };
        match target {
            Err(why) => self.skip(seq, well, &frame, why),
            Ok(target) => self.inject(seq, well, target),
        }
    }

    /// A device failed before the needle went down: the groove's row says failed (a resumed
    /// run tries it once more) and the run stops with the error.
    fn failed_before_the_needle_went_down(
        &mut self,
        seq: usize,
        well: &Well,
        e: BatchError,
    ) -> Result<(), BatchError> {
        let mut a = self.attempt(seq, well, Outcome::Failed);
        a.note = e.to_string();
        a.cycle_s = self.close_cycle();
        self.io.journal.insert_attempt(self.job.run, &a)?;
        self.outcome(well, Outcome::Failed, None)?;
        Err(e)
    }

    /// Wait for the stage, take a frame, recognise (seed 001 Fig. 6 "visual processing").
    fn recognise(
        &mut self,
        seq: usize,
        well: &Well,
    ) -> Result<(Mat, Result<Target, String>), BatchError> {
        self.io.rig.wait_stage(self.cancel)?;
        self.pace();
        self.status(seq, well, Phase::Recognising, None);
        let t = self.io.rig.clock().now();
        let frame = self.io.frames.frame_after(t, self.cancel)?;
        let target = self.detect(&frame.image);
        Ok((frame.image, target))
    }

    /// Recognise the yolk in `image`; on a virtual clock the measured recognition time is
    /// charged to the rig clock, as a real rig would spend it.
    fn detect(&mut self, image: &Mat) -> Result<Target, String> {
        let started = Instant::now();
        let detection = detect_yolk_fast(image, &self.params.yolk);
        let real_ms = started.elapsed().as_secs_f64() * 1e3;
        let clock = self.io.rig.clock();
        if clock.is_virtual() {
            clock.sleep(Duration::from_secs_f64(real_ms / 1e3));
        }
        match detection {
            Ok(d) => match d.outcome {
                Detection::Found {
                    center_px,
                    radius_px,
                    ..
                } => Ok(Target {
                    c_px: center_px,
                    centre_px: [f64::from(image.cols()) / 2.0, f64::from(image.rows()) / 2.0],
                    radius_px,
                    detection: format!("found r = {radius_px:.1} px, {real_ms:.1} ms"),
                    real_ms,
                }),
                Detection::NotFound { reason } => Err(format!("not recognised: {reason}")),
            },
            Err(e) => Err(format!("recognition failed: {e}")),
        }
    }

    /// Bring target C onto B: move the stage by C's offset, then look again and correct once
    /// more when C is still off by more than a quarter of the yolk radius. Returns the stage
    /// position and C's remaining offset from B in px (the run's own check of the centring).
    fn centre_on_b(&mut self, target: &Target) -> Result<([f64; 2], f64), BatchError> {
        let mut c = target.c_px;
        let mut stage = self.io.rig.stage_um()?;
        let mut residual = f64::INFINITY;
        for _ in 0..2 {
            let centre = target.centre_px;
            let offset = self
                .params
                .stage_from_pixel
                .stage_offset_um([c[0] - centre[0], c[1] - centre[1]]);
            stage = [stage[0] + offset[0], stage[1] + offset[1]];
            self.io.rig.start_stage_move(stage)?;
            self.io.rig.wait_stage(self.cancel)?;
            self.io.rig.wait_needle(self.cancel)?;
            let t = self.io.rig.clock().now();
            let frame = self.io.frames.frame_after(t, self.cancel)?;
            match self.detect(&frame.image) {
                Ok(seen) => {
                    c = seen.c_px;
                    residual = (c[0] - centre[0]).hypot(c[1] - centre[1]);
                    if residual <= target.radius_px / 4.0 {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
        Ok((stage, residual))
    }

    /// Nothing recognised: keep the frame and move on (seed 001 Fig. 6).
    fn skip(
        &mut self,
        seq: usize,
        well: &Well,
        image: &Mat,
        why: String,
    ) -> Result<(), BatchError> {
        let dir = self.params.image_dir.join(format!("run-{}", self.job.run));
        let file = dir.join(format!("M{}-N{}.png", well.m, well.n));
        let image_error = |reason: String| BatchError::Image {
            file: file.display().to_string(),
            reason,
        };
        std::fs::create_dir_all(&dir).map_err(|e| image_error(e.to_string()))?;
        let written =
            opencv::imgcodecs::imwrite(file.to_string_lossy().as_ref(), image, &Vector::new())
                .map_err(|e| image_error(e.to_string()))?;
        if !written {
            return Err(image_error("OpenCV wrote nothing".into()));
        }
        let mut a = self.attempt(seq, well, Outcome::Skipped);
        a.detection = why;
        a.image_path = Some(file.display().to_string());
        a.cycle_s = self.close_cycle();
        self.io.journal.insert_attempt(self.job.run, &a)?;
        self.outcome(well, Outcome::Skipped, None)
    }

    /// Centre C on B, intent row, puncture and inject, confirmed row, back out.
    fn inject(&mut self, seq: usize, well: &Well, target: Target) -> Result<(), BatchError> {
        let c = target.c_px;
        self.status(seq, well, Phase::Centring, Some(c));
        let (on_b, residual_px) = match self.centre_on_b(&target) {
            Ok(centred) => centred,
            Err(e) if e.is_stop() => return Err(e),
            Err(e) => return self.failed_before_the_needle_went_down(seq, well, e),
        };
        self.pace();
        let mut a = self.attempt(seq, well, Outcome::Intent);
        a.target_px = Some(c);
        a.detection = target.detection;
        a.stage_um = Some(on_b);
        a.detect_real_ms = Some(target.real_ms);
        self.io.journal.insert_attempt(self.job.run, &a)?;
        match self.puncture(seq, well, c) {
            Ok(volume) => {
                let check = InjectionCheck {
                    residual_px,
                    yolk_radius_px: target.radius_px,
                    confirmed: volume > 0.0,
                };
                let success = self.io.judge.judge(&check);
                let cycle_s = self.close_cycle();
                let run = self.job.run;
                let done = Completion {
                    outcome: Outcome::Injected,
                    volume_nl: Some(volume),
                    success,
                    success_by: success.map(|_| "auto".to_string()),
                    cycle_s,
                    note: format!("C off B by {residual_px:.1} px after centring"),
                };
                self.io
                    .journal
                    .complete_attempt(run, (well.m, well.n), &done)?;
                self.outcome(well, Outcome::Injected, success)?;
                self.status(seq, well, Phase::Retracting, Some(c));
                let p = self.params.points;
                let (rise, clear) = (self.params.puncture_speed, self.params.clear_speed);
                self.io
                    .rig
                    .move_needle_to(p.safe_waypoint_um(), rise, self.cancel)?;
                self.pace();
                self.io.rig.start_needle_move(p.standby_point_um, clear)?;
                Ok(())
            }
            Err(e) => {
                let cycle_s = self.close_cycle();
                let note = format!("interrupted before the injector confirmed: {e}");
                let run = self.job.run;
                let done = Completion {
                    outcome: Outcome::Uncertain,
                    volume_nl: None,
                    success: None,
                    success_by: None,
                    cycle_s,
                    note,
                };
                self.io
                    .journal
                    .complete_attempt(run, (well.m, well.n), &done)?;
                self.outcome(well, Outcome::Uncertain, None)?;
                Err(e)
            }
        }
    }

    /// Needle A → safe point (clear speed) → B (puncture speed), inject; the confirmed volume.
    fn puncture(&mut self, seq: usize, well: &Well, c: [f64; 2]) -> Result<f64, BatchError> {
        self.status(seq, well, Phase::Puncture, Some(c));
        let p = self.params.points;
        let rig = &mut self.io.rig;
        rig.move_needle_to(p.safe_waypoint_um(), self.params.clear_speed, self.cancel)?;
        rig.move_needle_to(
            p.injection_point_um,
            self.params.puncture_speed,
            self.cancel,
        )?;
        self.pace();
        self.status(seq, well, Phase::Injecting, Some(c));
        let volume = self.io.rig.inject(self.cancel)?;
        self.pace();
        Ok(volume)
    }
}
