//! Starting a batch run and resuming an interrupted one (issue 5 item 5): a new run records
//! where groove M = 1, N = 1 is on the stage (seed 001 Fig. 6: brought into view with the
//! joystick beforehand); a resumed run first resolves every unconfirmed injection intent to
//! "uncertain — check by eye", so no sample is injected twice and none silently skipped.

use super::params::BatchParams;
use super::run::BatchError;
use crate::layout::MamLayout;
use crate::store::{AuditEvent, AuditKind, Journal, NewRun, RunId, RunInfo};
use crate::workflow::RigDevices;
use std::path::Path;

/// A run ready to go: its journal id, its layout and the stage position of groove (1, 1).
#[derive(Clone, Debug)]
pub struct BatchJob {
    /// The journal's run id.
    pub run: RunId,
    /// The MAM layout.
    pub layout: MamLayout,
    /// Stage position in µm with groove (1, 1) under the optical axis.
    pub origin_stage_um: [f64; 2],
    /// The parameters the run was started with (for a resumed run, as stored).
    pub stored_parameters: Vec<(String, String)>,
    /// A resumed run tries the grooves that failed before the needle went down once more.
    pub retry_failed: bool,
    /// Who started (or resumed) it in this session, for the audit trail.
    pub operator: String,
}

impl BatchJob {
    /// Nominal stage position of groove (m, n): the origin plus the layout's well centre
    /// (seed 001 Fig. 5 Δx, Δy).
    pub fn groove_stage_um(&self, m: u32, n: u32) -> [f64; 2] {
        let [x, y] = self.layout.well_center_um(m, n);
        [self.origin_stage_um[0] + x, self.origin_stage_um[1] + y]
    }
}

/// Who and what a new run is recorded with.
#[derive(Clone, Debug)]
pub struct RunLabels<'a> {
    /// The layout file.
    pub layout_path: &'a Path,
    /// The rig file or `sim`.
    pub rig: &'a str,
    /// Seed of the simulated dish (0 on a real rig).
    pub seed: u64,
    /// The user logged in.
    pub operator: &'a str,
}

/// Record a new run in `journal`, with the stage's current position as groove (1, 1).
pub fn start_run(
    journal: &mut Journal,
    layout: MamLayout,
    labels: &RunLabels,
    rig: &mut RigDevices,
    params: &BatchParams,
) -> Result<BatchJob, BatchError> {
    let origin_stage_um = rig
        .stage_um()
        .map_err(crate::workflow::rig::WorkflowError::from)?;
    let parameters = params.as_pairs();
    let run = journal.start_run(&NewRun {
        layout_path: labels.layout_path.display().to_string(),
        layout_name: layout.name.clone(),
        rig: labels.rig.to_string(),
        seed: labels.seed,
        operator: labels.operator.to_string(),
        origin_stage_um,
        parameters: parameters.clone(),
    })?;
    Ok(BatchJob {
        run,
        layout,
        origin_stage_um,
        stored_parameters: parameters,
        retry_failed: false,
        operator: labels.operator.to_string(),
    })
}

/// Reopen interrupted run `run`: reload its layout, resolve unconfirmed intents to uncertain;
/// the job carries the run's stored parameters (points, calibration) and retries the grooves
/// that failed before the needle went down once; `operator` resuming it is in the audit trail.
/// Returns the job and the run as stored.
pub fn resume_run(
    journal: &mut Journal,
    run: RunId,
    operator: &str,
) -> Result<(BatchJob, RunInfo), BatchError> {
    let info = journal.run(run)?;
    if info.finished_unix_s.is_some() {
        return Err(BatchError::AlreadyFinished { run });
    }
    let layout = MamLayout::load(&info.run.layout_path)?;
    let uncertain = journal.resolve_intents(run)?;
    let done = journal.attempts(run)?.len();
    journal.record(
        &AuditEvent::new(operator, AuditKind::RunResumed, format!("run {run}"))
            .old(format!("started by {}", info.run.operator))
            .new_value(format!(
                "{done} grooves already done, {uncertain} unconfirmed now uncertain"
            )),
    )?;
    let job = BatchJob {
        run,
        layout,
        origin_stage_um: info.run.origin_stage_um,
        stored_parameters: info.run.parameters.clone(),
        retry_failed: true,
        operator: operator.to_string(),
    };
    Ok((job, info))
}
