//! The one error type of glassrs. Each variant maps to one Python exception class of
//! `glassrs.errors` (see the binding crate).

use thiserror::Error as ThisError;

/// Every fallible function of the core returns this error.
#[derive(Debug, ThisError)]
pub enum Error {
    /// An argument has the wrong shape, size, range or value. The message names the argument, the
    /// expected and the actual value. Python: `glassrs.InputError` (a `ValueError`).
    #[error("{0}")]
    Input(String),
    /// Bytes of a file, packet or message do not follow their format. Python: `glassrs.FormatError`
    /// (a `ValueError`).
    #[error("{0}")]
    Format(String),
    /// Reading or writing a file or socket failed. Python: `glassrs.SourceError` (an `OSError`).
    #[error("{context}: {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Input`] naming `what`, the `expected` and the `actual` value.
    pub fn input(what: &str, expected: impl std::fmt::Display, actual: impl std::fmt::Display) -> Self {
        Error::Input(format!("{what}: expected {expected}, got {actual}"))
    }

    /// An [`Error::Format`] with a free message.
    pub fn format(msg: impl Into<String>) -> Self {
        Error::Format(msg.into())
    }

    /// An [`Error::Io`] that says what was being done.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io { context: context.into(), source }
    }
}
