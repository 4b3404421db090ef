//! Readers and writers: CARMEN logs, map_server PGM/YAML maps and PNG images,
//! TUM trajectories, Freiburg relation files.

pub mod carmen;
pub mod map_files;
pub mod relations;
pub mod tum;

use crate::error::{EgmError, Result};
use std::io::Read;
use std::path::Path;

/// Reads a whole text file, transparently un-gzipping it when it starts with the gzip magic.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| EgmError::io(path, e))?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(|e| EgmError::io(path, e))?;
        out
    } else {
        bytes
    };
    String::from_utf8(bytes).map_err(|e| EgmError::BadFile {
        path: path.to_path_buf(),
        reason: format!("not UTF-8 text ({e})"),
    })
}
