//! The one error type of egm-core. Every variant names what was wrong and where.

use std::path::PathBuf;

pub type Result<T, E = EgmError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum EgmError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {reason} (token {token:?})")]
    Parse {
        path: PathBuf,
        line: usize,
        token: String,
        reason: String,
    },
    #[error("{path}: {reason}")]
    BadFile { path: PathBuf, reason: String },
    #[error("invalid value for {field}: {value} ({reason})")]
    InvalidValue {
        field: String,
        value: String,
        reason: String,
    },
    #[error("{what}: expected {expected}, got {got}")]
    ShapeMismatch {
        what: String,
        expected: usize,
        got: usize,
    },
}

impl EgmError {
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        EgmError::InvalidValue {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        EgmError::Io {
            path: path.into(),
            source,
        }
    }
}
