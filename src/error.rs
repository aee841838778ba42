//! Errors a user can act on: every one names the file and the place in it.

use std::fmt;

/// What went wrong, and where.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The scene file is not valid JSON.
    Json { file: String, line: usize, column: usize, message: String },
    /// A value in the scene (or a setting) is missing, unknown or out of range.
    /// `path` is a JSON path such as `objects[3].params.radius`.
    Invalid { file: String, path: String, message: String },
    /// Reading or writing a file failed.
    Io { file: String, message: String },
    /// A command-line option is out of range or unknown.
    Usage { message: String },
    /// The render was stopped before it finished (`render_cancellable`).
    Cancelled,
}

impl Error {
    pub(crate) fn invalid(file: &str, path: &str, message: impl Into<String>) -> Self {
        Error::Invalid { file: file.to_string(), path: path.to_string(), message: message.into() }
    }

    pub(crate) fn io(file: &std::path::Path, err: &std::io::Error) -> Self {
        Error::Io { file: file.display().to_string(), message: err.to_string() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Json { file, line, column, message } => {
                write!(f, "{file}:{line}:{column}: malformed JSON: {message}")
            }
            Error::Invalid { file, path, message } => {
                if path.is_empty() {
                    write!(f, "{file}: {message}")
                } else {
                    write!(f, "{file}: {path}: {message}")
                }
            }
            Error::Io { file, message } => write!(f, "{file}: {message}"),
            Error::Usage { message } => write!(f, "{message}"),
            Error::Cancelled => write!(f, "the render was cancelled"),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
