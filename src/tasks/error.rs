//! Errors of the task framework (seed 001 Fig. 3b): why a task did not finish, and why a
//! consumer thread could not start.

/// Why a task did not finish.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum TaskError {
    /// Stop was pressed while the task ran.
    #[error("cancelled by Stop")]
    Cancelled,
    /// The task failed; the text names the device or file and the operation.
    #[error("{0}")]
    Failed(String),
}

impl TaskError {
    /// A failure from any error, keeping its whole `source()` chain in the text; a cause whose
    /// text the message already holds (an error that prints its source, `"…: {0}"`) is not
    /// repeated.
    pub fn failed(error: impl std::error::Error) -> Self {
        let mut text = error.to_string();
        let mut source = error.source();
        while let Some(cause) = source {
            let said = cause.to_string();
            if !text.contains(&said) {
                text.push_str(": ");
                text.push_str(&said);
            }
            source = cause.source();
        }
        TaskError::Failed(text)
    }
}

/// A worker thread could not be started.
#[derive(Debug, thiserror::Error)]
#[error("could not start worker thread {name}: {source}")]
pub struct SpawnError {
    /// The thread's name, `<pool>-<i>`.
    pub name: String,
    /// What the OS said.
    #[source]
    pub source: std::io::Error,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("stage MLS-203: move failed")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn failed_keeps_the_source_chain() {
        let error = Outer(std::io::Error::other("no reply within 500 ms"));
        assert_eq!(
            TaskError::failed(error),
            TaskError::Failed("stage MLS-203: move failed: no reply within 500 ms".into())
        );
    }

    #[derive(Debug, thiserror::Error)]
    #[error("pipette alignment: {0}")]
    struct Printing(#[from] Outer);

    #[test]
    fn a_cause_the_message_already_prints_is_not_repeated() {
        let error = Printing(Outer(std::io::Error::other("no reply within 500 ms")));
        assert_eq!(
            TaskError::failed(error),
            TaskError::Failed(
                "pipette alignment: stage MLS-203: move failed: no reply within 500 ms".into()
            )
        );
    }
}
