//! Auto microinjection of a whole MAM (seed 001 Fig. 5–7): serpentine order, for each groove
//! image → recognise → move target C onto injection point B → needle A → B → inject → back to
//! A, with the journal written before and after each physical action, and the stage
//! pre-positioned and the next groove recognised while the needle rises to A.
//!
//! | module | what |
//! |---|---|
//! | [`path`] | the serpentine order of Fig. 5 |
//! | [`params`] | what a run needs: points, calibration, speeds, recognition, pacing |
//! | [`events`] | progress for the UI: M, N, A, B, C, phase |
//! | [`judge`] | success of an injection (N_suc): the run's own check, then the operator's |
//! | [`start`] | starting a run, finding and resuming an interrupted one |
//! | [`run`] | the cycle of Fig. 6 with its overlap |
//! | [`sample`] | one groove's steps |
//! | [`bound`] | the kinematic lower bound of a run's time, from first principles |

pub mod bound;
pub mod events;
pub mod judge;
pub mod params;
pub mod path;
pub mod run;
pub mod sample;
pub mod start;

pub use events::{BatchEvent, Phase, SampleStatus};
pub use judge::{AutoJudge, InjectionCheck, OperatorConfirms, SuccessJudge};
pub use params::BatchParams;
pub use path::serpentine;
pub use run::{BatchError, BatchIo, BatchSummary, run_batch};
pub use start::{BatchJob, RunLabels, resume_run, start_run};
