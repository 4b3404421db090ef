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
    let rows =
        super::parse_rows::<8>(text, path, false, "t1 t2 x y z roll pitch yaw", "relations")?;
    rows.into_iter()
        .map(|(line, v)| {
            // roll and pitch: a planar relation has none.
            for (name, a) in [("roll", v[5]), ("pitch", v[6])] {
                if a.abs() > super::tum::MAX_TILT {
                    return Err(EgmError::Parse {
                        path: path.to_path_buf(),
                        line,
                        token: a.to_string(),
                        reason: format!(
                            "{name} of {a} rad: not a planar relation (at most {:.0}°)",
                            super::tum::MAX_TILT.to_degrees()
                        ),
                    });
                }
            }
            Ok(Relation {
                t1: v[0],
                t2: v[1],
                delta: Pose2::new(v[2], v[3], v[7]),
            })
        })
        .collect()
}
