//! One error type for the library.
//!
//! Every error a user can cause (a malformed file, an inconsistent flag, a value out of range)
//! is [`Error::Invalid`], whose message already names the file, the key, the first offending
//! index and what was expected — the CLI prints it as one line and exits with status 2.

use std::path::{Path, PathBuf};

/// The library's error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: the message names what is wrong and where (file, key, index, expectation).
    #[error("{0}")]
    Invalid(String),
    /// An operating-system error on a path. (Not a `#[source]`: the message already
    /// includes it, and the CLI prints the whole chain on one line.)
    #[error("{}: {cause}", path.display())]
    Io {
        /// The path the operation was on.
        path: PathBuf,
        /// The operating-system error.
        cause: std::io::Error,
    },
    /// A numerical failure that valid input should never cause.
    #[error("numerical failure: {0}")]
    Numeric(String),
    /// The caller asked to stop ([`crate::Progress::interrupted`]).
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    /// An [`Error::Invalid`] from anything printable.
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::Invalid(msg.into())
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            cause: source,
        }
    }

    /// Whether the user caused this (bad file, flag or value): the CLI exits 2 for those.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, Error::Invalid(_) | Error::Io { .. })
    }
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
