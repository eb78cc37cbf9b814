//! The cycle of seed 001 Fig. 6 over every groove still to do, in the serpentine order of
//! Fig. 5, with the overlap that is safe: while the needle rises from the diagonal's safe point
//! to standby A, the stage carries the next groove into view and it is recognised and centred.
//! On Stop or a device error the rig halts and the needle retracts to A on a fresh token.

use super::events::BatchEvent;
use super::judge::SuccessJudge;
use super::params::BatchParams;
use super::path::serpentine;
use super::sample::Cycle;
use super::start::BatchJob;
use crate::devices::DeviceError;
use crate::layout::LayoutError;
use crate::store::{AuditEvent, AuditKind, Journal, JournalError, RunId};
use crate::tasks::{Cancel, StopAware};
use crate::workflow::RigDevices;
use crate::workflow::frames::FrameSource;
use crate::workflow::metrics::{RunMetrics, run_metrics};
use crate::workflow::rig::WorkflowError;
use std::collections::HashSet;

/// Why a batch run stopped before every groove had an outcome.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A device failed, an interlock refused, or Stop was pressed.
    #[error(transparent)]
    Workflow(#[from] WorkflowError),
    /// The journal could not be written or read; the run stops before the next action.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// The run's layout file is unreadable.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The frame of a skipped groove could not be kept.
    #[error("cannot write the image of a skipped groove to {file}: {reason}")]
    Image {
        /// The image file.
        file: String,
        /// What failed.
        reason: String,
    },
    /// The run is already complete.
    #[error("run {run} is already complete; nothing to resume")]
    AlreadyFinished {
        /// The run.
        run: RunId,
    },
}

impl From<DeviceError> for BatchError {
    fn from(e: DeviceError) -> Self {
        BatchError::Workflow(WorkflowError::Device(e))
    }
}

impl StopAware for BatchError {
    fn is_stop(&self) -> bool {
        matches!(self, BatchError::Workflow(e) if e.is_stop())
    }
}

/// What a batch run works with, all driven from the calling (motion worker) thread.
pub struct BatchIo<'a> {
    /// The interlocked rig.
    pub rig: &'a mut RigDevices,
    /// Where frames come from.
    pub frames: &'a mut dyn FrameSource,
    /// The journal.
    pub journal: &'a mut Journal,
    /// Judges each injection.
    pub judge: &'a mut dyn SuccessJudge,
    /// Receives progress (the UI's event channel or a progress bar).
    pub report: &'a mut dyn FnMut(BatchEvent),
}

/// How a completed run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchSummary {
    /// The run.
    pub run: RunId,
    /// Metrics over every groove of the run (all sessions).
    pub metrics: RunMetrics,
    /// Rig time of this session, s.
    pub session_rig_time_s: f64,
    /// Samples per Table 3 line (the layout's row length).
    pub group: usize,
}

/// Run (or continue) `job` until every groove has an outcome, then mark the run finished.
pub fn run_batch(
    job: &BatchJob,
    params: &BatchParams,
    io: BatchIo,
    cancel: &Cancel,
) -> Result<BatchSummary, BatchError> {
    let params = &params.with_stored(&job.stored_parameters);
    let order = serpentine(&job.layout);
    let retry = |a: &crate::store::Attempt| {
        job.retry_failed && a.outcome == crate::store::Outcome::Failed && a.tries < 2
    };
    let done: HashSet<(u32, u32)> = io
        .journal
        .attempts(job.run)?
        .iter()
        .filter(|a| !retry(a))
        .map(|a| (a.m, a.n))
        .collect();
    let todo: Vec<_> = order
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, w)| !done.contains(&(w.m, w.n)))
        .collect();
    (io.report)(BatchEvent::Started {
        run: job.run,
        total: order.len(),
        done: done.len(),
    });
    io.rig.set_points(params.points);
    io.rig.watch(cancel);
    let t0 = io.rig.clock().now();
    let mut cycle = Cycle::new(job, params, io, cancel, order.len());
    let result = cycle.run_all(&todo);
    let io = cycle.into_io();
    if let Err(e) = result {
        record_stop(io.journal, job, &e);
        io.rig.stop_and_retract(&e.to_string())?;
        return Err(e);
    }
    io.rig.wait_needle(cancel)?;
    io.journal.finish_run(job.run)?;
    let done = io.journal.attempts(job.run)?.len();
    io.journal.record(
        &AuditEvent::new(
            &job.operator,
            AuditKind::RunFinished,
            format!("run {}", job.run),
        )
        .new_value(format!("{done} grooves with an outcome")),
    )?;
    let info = io.journal.run(job.run)?;
    let attempts = io.journal.attempts(job.run)?;
    let metrics = run_metrics(&attempts, job.layout.columns as usize, info.n_sur);
    Ok(BatchSummary {
        run: job.run,
        metrics,
        session_rig_time_s: (io.rig.clock().now() - t0).as_secs_f64(),
        group: job.layout.columns as usize,
    })
}

/// The audit row of a run that stopped early, with why. The run's own error is what the caller
/// gets; a journal that cannot take this row either is only logged, as a second error.
fn record_stop(journal: &mut Journal, job: &BatchJob, why: &BatchError) {
    let how = if why.is_stop() { "Stop" } else { "error" };
    let event = AuditEvent::new(
        &job.operator,
        AuditKind::RunStopped,
        format!("run {}", job.run),
    )
    .new_value(format!("{how}: {why}"));
    if let Err(e) = journal.record(&event) {
        tracing::warn!(
            "run {} stopped ({why}); its audit row was not written: {e}",
            job.run
        );
    }
}
