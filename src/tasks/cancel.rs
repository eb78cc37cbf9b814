//! The Stop signal of seed 001's task framework: not a queued task, but a shared flag that every
//! motion loop checks (DESIGN.md "Producer-consumer").

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Shared Stop signal. Pressing Stop bumps a generation counter; every [`Cancel`] taken before
/// the press then reports cancelled, while tasks started afterwards run normally. No reset step,
/// so no race between "Stop" and "next task".
#[derive(Clone, Debug, Default)]
pub struct StopSignal {
    generation: Arc<AtomicU64>,
}

impl StopSignal {
    /// A new signal that has never been raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Raise Stop: every outstanding [`Cancel`] becomes cancelled.
    pub fn raise(&self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
    }

    /// A cancel token for work that starts now.
    pub fn token(&self) -> Cancel {
        Cancel {
            generation: Arc::clone(&self.generation),
            started_at: self.generation.load(Ordering::SeqCst),
        }
    }
}

/// What a motion loop checks: cancelled once Stop was raised after this token was taken.
#[derive(Clone, Debug)]
pub struct Cancel {
    generation: Arc<AtomicU64>,
    started_at: u64,
}

impl Cancel {
    /// True once Stop has been raised since this token was taken.
    pub fn is_cancelled(&self) -> bool {
        self.generation.load(Ordering::SeqCst) != self.started_at
    }

    /// A token that is never cancelled, for tests and one-shot tools with no Stop button.
    pub fn never() -> Self {
        StopSignal::new().token()
    }
}

/// The one way to ask any error of a device, workflow or task whether it is Stop at work
/// (the operator stopped it) rather than a failure.
pub trait StopAware {
    /// True when the operator's Stop ended the operation.
    fn is_stop(&self) -> bool;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_cancels_earlier_tokens_only() {
        let stop = StopSignal::new();
        let before = stop.token();
        assert!(!before.is_cancelled());
        stop.raise();
        assert!(before.is_cancelled());
        let after = stop.token();
        assert!(!after.is_cancelled());
    }
}
