//! The one-click IMD run as the IMD rig's task (issue 12 item 10): the workflow of
//! [`crate::workflow::imd::run`] over the rig's devices, recorded in the journal named by the
//! request, with what it sees sent to the window as it goes.

use super::mosaic::MosaicView;
use super::shown::{Shown, send_stereo_image};
use super::{ImdEvent, device_error};
use crate::devices::Camera;
use crate::devices::context_cameras::{ContextCameras, ContextFrame};
use crate::sim::imd::rig::SimImdRig;
use crate::store::{Journal, TrialId};
use crate::tasks::{LogLevel, StopAware, TaskContext, TaskError};
use crate::vision::holder::HolderScan;
use crate::vision::pose::PoseRig;
use crate::vision::pose::pipeline::FrameReport;
use crate::workflow::imd::run::{
    ImdDevices, ImdPhase, ImdRunSettings, RunWatch, TrialLabel, run_imd,
};
use opencv::core::Mat;
use std::path::PathBuf;
use std::sync::Arc;

/// A one-click run as the window asks for it, with the values at press time.
#[derive(Clone, Debug, PartialEq)]
pub struct ImdRunRequest {
    /// Who is logged in.
    pub operator: String,
    /// The journal the trial is recorded in.
    pub journal_path: PathBuf,
}

/// A completed run, as the window shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct ImdRunSummary {
    /// The journal's trial.
    pub trial: TrialId,
    /// Rig time of each phase, s.
    pub phase_s: Vec<(ImdPhase, f64)>,
    /// Stage µm that put the holder centre on the axis.
    pub holder_stage_um: [f64; 2],
    /// Markers the holder centre was found from.
    pub markers: usize,
    /// The injection target, px.
    pub target_px: [f64; 2],
    /// The volume the injector confirmed, nL.
    pub volume_nl: f64,
}

impl std::fmt::Display for ImdRunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total: f64 = self.phase_s.iter().map(|(_, s)| s).sum();
        write!(
            f,
            "IMD trial {}: {:.1} nL delivered; holder centre from {} markers; ",
            self.trial, self.volume_nl, self.markers
        )?;
        for (phase, s) in &self.phase_s {
            write!(f, "{phase} {s:.1} s, ")?;
        }
        write!(f, "total {total:.1} s of rig time")
    }
}

/// Sends what the run sees to the window.
struct Relay<'a> {
    ctx: &'a TaskContext<ImdEvent>,
    rig: PoseRig,
    shown: Shown,
}

impl RunWatch for Relay<'_> {
    fn phase(&mut self, phase: ImdPhase) {
        self.ctx.progress(phase.name().to_string());
        self.ctx.send(ImdEvent::RunPhase(phase));
    }

    fn phase_done(&mut self, phase: ImdPhase, rig_s: f64) {
        self.ctx.send(ImdEvent::RunPhaseDone(phase, rig_s));
    }

    fn context_frame(&mut self, frame: &ContextFrame, report: &FrameReport) {
        self.shown.send(self.ctx, &self.rig, frame, report);
    }

    fn stereo_frame(&mut self, image: &Mat) {
        send_stereo_image(image, self.ctx);
    }

    fn focus_sample(&mut self, z_um: f64, score: f64) {
        self.ctx.send(ImdEvent::FocusSample { z_um, score });
    }

    fn stitched(&mut self, scan: &HolderScan) {
        match MosaicView::of(scan) {
            Ok(view) => self.ctx.send(ImdEvent::Mosaic(Arc::new(view))),
            Err(e) => self
                .ctx
                .log(LogLevel::Warn, format!("the mosaic cannot be shown: {e}")),
        }
    }
}

/// Run the one-click IMD injection on `rig` (the simulated rig: its label is `sim`).
pub(super) fn run(
    rig: &mut SimImdRig,
    request: &ImdRunRequest,
    ctx: &TaskContext<ImdEvent>,
) -> Result<(), TaskError> {
    let mut journal = Journal::open(&request.journal_path).map_err(TaskError::failed)?;
    let pose_rig = rig.context.pose_rig().clone();
    let mut relay = Relay {
        ctx,
        shown: Shown::new(pose_rig.cameras.len()),
        rig: pose_rig,
    };
    let clock = rig.world.clock().clone();
    let SimImdRig {
        stage,
        context,
        stereoscope,
        injector_manipulator,
        injector,
        ..
    } = rig;
    let mut devices = ImdDevices {
        clock: clock.as_ref(),
        stage,
        context,
        stereoscope,
        pipette: injector_manipulator,
        injector,
    };
    let label = TrialLabel {
        rig: "sim".into(),
        operator: request.operator.clone(),
        seed: 0,
    };
    let result = run_imd(
        &mut devices,
        &ImdRunSettings::default(),
        &mut journal,
        &label,
        ctx.cancel(),
        &mut relay,
    );
    let outcome = match result {
        Ok(o) => o,
        Err(e) if e.is_stop() => return Err(TaskError::Cancelled),
        Err(e) => return Err(TaskError::failed(e)),
    };
    ctx.send(ImdEvent::RunDone(ImdRunSummary {
        trial: outcome.trial,
        phase_s: outcome.phase_s.clone(),
        holder_stage_um: [outcome.centering.stage_um[0], outcome.centering.stage_um[1]],
        markers: outcome
            .centering
            .search
            .centre()
            .map_or(0, |c| c.markers_used),
        target_px: outcome.pipette.target_px,
        volume_nl: outcome.volume_nl,
    }));
    // The simulated lab hand loads the next device into the pipette (seed 000 IV-B).
    rig.injector.reload();
    let frame = rig.stereoscope.grab().map_err(device_error)?;
    send_stereo_image(&frame.image, ctx);
    Ok(())
}
