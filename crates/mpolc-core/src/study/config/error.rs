//! Why a study file was refused: the file, the key path and what was wrong.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why a study file was refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (in the message, so not also a `source`).
        error: std::io::Error,
    },
    /// TOML syntax, an unknown or missing key, or a wrong type.
    #[error("{}:{line}: {key}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 if unknown).
        line: usize,
        /// Key path, e.g. `control.dt` (`.` for the top level).
        key: String,
        /// What was wrong.
        message: String,
    },
    /// A value that parsed but is not acceptable.
    #[error("{}: {key}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Key path, e.g. `model.mass` or `record[1].path`.
        key: String,
        /// What was wrong.
        message: String,
    },
}

impl ConfigError {
    /// A [`ConfigError::Invalid`] of the study file `path` at the key path `key`.
    pub(crate) fn invalid(path: &Path, key: &str, message: String) -> Self {
        Self::Invalid { path: path.to_owned(), key: key.to_owned(), message }
    }
}
