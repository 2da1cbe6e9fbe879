//! The one error of the figures: an input that cannot be read, or a figure
//! that cannot be drawn.

use tractive_io::files::FileError;

/// Why figures could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// An input file (a run's CSV or summary, a case or sweep table) is
    /// missing or wrong, located by file, line and column.
    #[error(transparent)]
    File(#[from] FileError),
    /// What was asked cannot be drawn from the input (an unknown column, a
    /// format not offered): what, and what is allowed.
    #[error("{0}")]
    Request(String),
    /// A figure could not be drawn or encoded.
    #[error("figure {figure}: {message}")]
    Draw {
        /// The figure's name.
        figure: String,
        /// What the drawing backend or encoder reported.
        message: String,
    },
}

/// A message on its own is a request's: what is wrong and what is allowed.
impl From<String> for PlotError {
    fn from(message: String) -> PlotError {
        PlotError::Request(message)
    }
}

impl From<&str> for PlotError {
    fn from(message: &str) -> PlotError {
        PlotError::Request(message.to_string())
    }
}
