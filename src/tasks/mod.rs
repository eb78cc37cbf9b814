//! The producer-consumer task framework of seed 001 Fig. 3b: the UI produces tasks into a
//! [`TaskQueue`] (urgent ones at the head), a [`WorkerPool`] consumes them, [`Event`]s flow back,
//! and Stop is a shared [`StopSignal`] rather than a task. [`TaskBoard`] is the UI's handle.

pub mod board;
pub mod cancel;
pub mod context;
pub mod error;
pub mod events;
pub mod queue;
pub mod worker;

pub use board::TaskBoard;
pub use cancel::{Cancel, StopAware, StopSignal};
pub use context::{Repaint, TaskContext};
pub use error::{SpawnError, TaskError};
pub use events::{Event, LogLevel};
pub use queue::{Queued, TaskId, TaskLabel, TaskQueue};
pub use worker::{Handler, WorkerPool};
