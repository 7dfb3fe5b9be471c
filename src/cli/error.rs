//! [`CliError`]: why a `ballast` command line failed, and its exit code.

use crate::exec::ExecError;

/// Why a command line (`ballast run`, `check`, `bench`, the REPL's options) failed. `Display`
/// gives the message printed after `error: ` (a [`CliError::Run`] prints as it is, positioned);
/// [`CliError::exit_code`] follows [`ExecError::exit_code`]: 2 for usage, parse and script
/// errors, 1 for a model that said no.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A bad command line: an unknown option, a missing or malformed value (exit code 2; the
    /// usage text is printed after it).
    #[error("{0}")]
    Usage(String),
    /// A file named on the command line that cannot be read (exit code 2, as `ballast run`
    /// gives for it).
    #[error("{0}")]
    Io(String),
    /// A command or script failed, or a file did not check: the positioned error (its own
    /// exit code).
    #[error("{0}")]
    Run(ExecError),
    /// A benchmark workload failed while running (exit code 1).
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) | CliError::Io(_) => 2,
            CliError::Run(e) => e.exit_code(),
            CliError::Failed(_) => 1,
        }
    }

    /// What `ballast` prints for it on standard error (without the usage text).
    pub fn report(&self) -> String {
        match self {
            CliError::Run(e) => e.to_string(),
            e => format!("error: {e}"),
        }
    }
}

/// A workload's or a sweep's own failure, as text: the run failed (exit code 1).
impl From<String> for CliError {
    fn from(message: String) -> Self {
        CliError::Failed(message)
    }
}

impl From<ExecError> for CliError {
    fn from(e: ExecError) -> Self {
        CliError::Run(e)
    }
}
