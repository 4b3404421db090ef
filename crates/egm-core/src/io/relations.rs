//! Freiburg benchmark relation files: `t1 t2 x y z roll pitch yaw` per line, the motion
//! `pose(t1)⁻¹ ⊕ pose(t2)` between the robot poses at two laser timestamps.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relation {
    pub t1: f64,
    pub t2: f64,
    pub delta: Pose2,
}

pub fn read_relations(path: &Path) -> Result<Vec<Relation>> {
    let text = super::read_text(path)?;
    parse_relations(&text, path)
}

pub fn parse_relations(text: &str, path: &Path) -> Result<Vec<Relation>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let toks: Vec<&str> = line.split_ascii_whitespace().collect();
        let err = |token: &str, reason: &str| EgmError::Parse {
            path: path.to_path_buf(),
            line: i + 1,
            token: token.to_string(),
            reason: reason.to_string(),
        };
        if toks.len() < 8 {
            return Err(err(
                line,
                "a relation needs 8 fields: t1 t2 x y z roll pitch yaw",
            ));
        }
        let mut v = [0.0f64; 8];
        for (k, t) in toks[..8].iter().enumerate() {
            v[k] = match t.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => return Err(err(t, "not a finite number")),
            };
        }
        out.push(Relation {
            t1: v[0],
            t2: v[1],
            delta: Pose2::new(v[2], v[3], v[7]),
        });
    }
    if out.is_empty() {
        return Err(EgmError::BadFile {
            path: path.to_path_buf(),
            reason: "no relations in the file".into(),
        });
    }
    Ok(out)
}
