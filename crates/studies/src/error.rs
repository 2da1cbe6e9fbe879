//! The one error of the studies: what a study could not do, and where.

use tractive_core::SimError;
use tractive_io::files::FileError;
use tractive_io::locate::LocatedError;

/// Why a study could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// An input file or table (a log, a table of measurements) is wrong,
    /// located by file, line and column.
    #[error(transparent)]
    File(#[from] FileError),
    /// A scenario (the base, or a case or variant of it) is wrong, located
    /// by file, line and key.
    #[error(transparent)]
    Scenario(#[from] LocatedError),
    /// A setting of the study outside its allowed range, by name.
    #[error(transparent)]
    Param(#[from] tractive_core::util::check::ParamError),
    /// A run of the study failed.
    #[error("{what}: {error}")]
    Run {
        /// Which run (a case's or a sample's name).
        what: String,
        /// Why it failed.
        error: SimError,
    },
    /// A setting of the study (a spec, a range, a count) is not allowed, or
    /// the data cannot give what is asked: what, and what is allowed.
    #[error("{0}")]
    Setting(String),
    /// The results could not be encoded (a Parquet writer's failure).
    #[error("cannot encode the results: {0}")]
    Encode(String),
}

impl StudyError {
    /// A setting out of bounds: what, and what is allowed.
    pub fn setting(message: impl Into<String>) -> StudyError {
        StudyError::Setting(message.into())
    }

    /// The run `what` failed with `error`.
    pub fn run(what: impl Into<String>, error: SimError) -> StudyError {
        StudyError::Run {
            what: what.into(),
            error,
        }
    }
}

/// A message on its own is a setting's: what is wrong and what is allowed.
impl From<String> for StudyError {
    fn from(message: String) -> StudyError {
        StudyError::Setting(message)
    }
}

impl From<&str> for StudyError {
    fn from(message: &str) -> StudyError {
        StudyError::Setting(message.to_string())
    }
}
