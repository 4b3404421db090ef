//! Readers and writers: CARMEN logs, map_server PGM/YAML maps and PNG images,
//! TUM and KITTI trajectories, Freiburg relation files.

pub mod carmen;
pub mod held_odometry;
pub mod kitti;
pub mod map_files;
pub mod relations;
pub mod time_offset;
pub mod tum;
pub mod unsigned_odometry;

use crate::error::{EgmError, Result};
use std::io::{BufRead, Read};
use std::path::Path;

/// The largest text file (after decompression) [`read_text`] reads whole: trajectories,
/// relations and map YAML files are far smaller; anything larger is refused before it
/// takes the memory.
pub const MAX_TEXT_BYTES: u64 = 256 << 20;

/// Opens a file for reading, un-gzipping it when it starts with the gzip magic. A
/// directory is refused with a clear message.
pub fn open_text(path: &Path) -> Result<Box<dyn Read + Send>> {
    if path.is_dir() {
        return Err(EgmError::BadFile {
            path: path.to_path_buf(),
            reason: "is a directory, expected a file".into(),
        });
    }
    let file = std::fs::File::open(path).map_err(|e| EgmError::io(path, e))?;
    let mut reader = std::io::BufReader::new(file);
    let head = reader.fill_buf().map_err(|e| EgmError::io(path, e))?;
    if head.starts_with(&[0x1f, 0x8b]) {
        Ok(Box::new(flate2::bufread::MultiGzDecoder::new(reader)))
    } else {
        Ok(Box::new(reader))
    }
}

/// Reads a whole text file (gzip is detected), at most `limit` bytes after decompression,
/// in chunks: a decompression bomb or an endless stream (a FIFO, /dev/zero) stops at the
/// limit or at the first NUL byte (binary data) instead of taking the memory.
pub fn read_text_limited(path: &Path, limit: u64) -> Result<String> {
    let mut r = open_text(path)?;
    let mut out = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = match r.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(EgmError::io(path, e)),
        };
        if let Some(k) = buf[..n].iter().position(|&b| b == 0) {
            return Err(EgmError::BadFile {
                path: path.to_path_buf(),
                reason: format!(
                    "binary data (a NUL byte at offset {}): not a text file",
                    out.len() + k
                ),
            });
        }
        if out.len() as u64 + n as u64 > limit {
            return Err(EgmError::BadFile {
                path: path.to_path_buf(),
                reason: format!(
                    "more than {} MiB of text (decompressed): beyond the limit for this kind of file",
                    limit >> 20
                ),
            });
        }
        out.extend_from_slice(&buf[..n]);
    }
    String::from_utf8(out).map_err(|e| EgmError::BadFile {
        path: path.to_path_buf(),
        reason: format!("not UTF-8 text ({e})"),
    })
}

/// [`read_text_limited`] with [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String> {
    read_text_limited(path, MAX_TEXT_BYTES)
}

/// The longest line [`for_each_line`] accepts: a CARMEN line of 100,000 beams is about
/// 1.2 MB; a longer "line" is binary data or an endless stream.
pub const MAX_LINE_BYTES: usize = 16 << 20;

/// Streams a text file (gzip is detected) line by line to `f(line_number, line)`, without
/// holding the file: memory stays one line, whatever the file's size. A line longer than
/// `max_line` bytes, a NUL byte (binary data) or invalid UTF-8 stops with the line's number.
pub fn for_each_line(
    path: &Path,
    max_line: usize,
    mut f: impl FnMut(usize, &str) -> Result<()>,
) -> Result<()> {
    let mut r = std::io::BufReader::with_capacity(1 << 16, open_text(path)?);
    let mut buf = Vec::new();
    let bad = |line: usize, reason: String| EgmError::BadFile {
        path: path.to_path_buf(),
        reason: format!("line {line}: {reason}"),
    };
    for line in 1.. {
        buf.clear();
        let n = (&mut r)
            .take(max_line as u64 + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| EgmError::io(path, e))?;
        if n == 0 {
            break;
        }
        if let Some(k) = buf.iter().position(|&b| b == 0) {
            return Err(bad(
                line,
                format!(
                    "binary data (a NUL byte at column {}): not a text file",
                    k + 1
                ),
            ));
        }
        if buf.len() > max_line {
            return Err(bad(
                line,
                format!("longer than {max_line} bytes: not a text log"),
            ));
        }
        let text =
            std::str::from_utf8(&buf).map_err(|e| bad(line, format!("not UTF-8 text ({e})")))?;
        f(line, text)?;
    }
    Ok(())
}

/// Rows of `N` finite numbers, one per line (`#` comments and blank lines skipped), each
/// with its 1-based line number: the shape of TUM and relation files (8) and KITTI pose
/// files (12). `exact` rejects extra fields; `layout` names the fields in the error;
/// `what` names the rows when there are none.
pub(crate) fn parse_rows<const N: usize>(
    text: &str,
    path: &Path,
    exact: bool,
    layout: &str,
    what: &str,
) -> Result<Vec<(usize, [f64; N])>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |token: &str, reason: &str| EgmError::Parse {
            path: path.to_path_buf(),
            line: i + 1,
            token: token.to_string(),
            reason: reason.to_string(),
        };
        let toks: Vec<&str> = line.split_ascii_whitespace().collect();
        if toks.len() < N || (exact && toks.len() != N) {
            return Err(err(line, &format!("expected {N} fields: {layout}")));
        }
        let mut v = [0.0f64; N];
        for (k, t) in toks[..N].iter().enumerate() {
            v[k] = match t.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => return Err(err(t, "not a finite number")),
            };
        }
        out.push((i + 1, v));
    }
    if out.is_empty() {
        return Err(EgmError::BadFile {
            path: path.to_path_buf(),
            reason: format!("no {what} in the file"),
        });
    }
    Ok(out)
}
