//! TUM trajectory files: `t x y z qx qy qz qw` per line (evo reads them).

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use std::fmt::Write as _;
use std::path::Path;

/// A stamped planar pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose {
    pub stamp: f64,
    pub pose: Pose2,
}

pub fn format_tum(traj: &[StampedPose]) -> String {
    let mut s = String::with_capacity(traj.len() * 80);
    for p in traj {
        let (qz, qw) = ((p.pose.theta * 0.5).sin(), (p.pose.theta * 0.5).cos());
        let _ = writeln!(
            s,
            "{:.6} {:.6} {:.6} 0 0 0 {:.9} {:.9}",
            p.stamp, p.pose.x, p.pose.y, qz, qw
        );
    }
    s
}

pub fn write_tum(path: &Path, traj: &[StampedPose]) -> Result<()> {
    std::fs::write(path, format_tum(traj)).map_err(|e| EgmError::io(path, e))
}

pub fn read_tum(path: &Path) -> Result<Vec<StampedPose>> {
    let text = super::read_text(path)?;
    parse_tum(&text, path)
}

/// The largest tilt (rad) of a read pose's z axis from the vertical: a planar trajectory
/// written with a few digits stays far inside it; a tilted (3D) one is refused.
pub const MAX_TILT: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// Parses TUM lines. Quaternions are normalised (a scaled quaternion is the same
/// rotation); a zero or non-finite one, and one tilted more than [`MAX_TILT`] from a
/// rotation about z, are errors naming the line.
pub fn parse_tum(text: &str, path: &Path) -> Result<Vec<StampedPose>> {
    let rows = super::parse_rows::<8>(text, path, true, "t x y z qx qy qz qw", "poses")?;
    rows.into_iter()
        .map(|(line, v)| {
            let err = |reason: String| EgmError::Parse {
                path: path.to_path_buf(),
                line,
                token: format!("{} {} {} {}", v[4], v[5], v[6], v[7]),
                reason,
            };
            let (qx, qy, qz, qw) = planar_quaternion(v[4], v[5], v[6], v[7]).map_err(err)?;
            let yaw = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
            Ok(StampedPose {
                stamp: v[0],
                pose: Pose2::new(v[1], v[2], yaw),
            })
        })
        .collect()
}

/// The unit quaternion of (qx, qy, qz, qw), checked to be (nearly) a rotation about z.
pub fn planar_quaternion(
    qx: f64,
    qy: f64,
    qz: f64,
    qw: f64,
) -> std::result::Result<(f64, f64, f64, f64), String> {
    let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(format!("quaternion of norm {norm}: not a rotation"));
    }
    let (qx, qy, qz, qw) = (qx / norm, qy / norm, qz / norm, qw / norm);
    // The rotated z axis is off the vertical by 2·asin(√(qx² + qy²)).
    let tilt = 2.0 * (qx * qx + qy * qy).sqrt().min(1.0).asin();
    if tilt > MAX_TILT {
        return Err(format!(
            "quaternion tilted {:.2}° from a rotation about z (at most {:.0}°): not a planar pose",
            tilt.to_degrees(),
            MAX_TILT.to_degrees()
        ));
    }
    Ok((qx, qy, qz, qw))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_yaw() {
        let traj = vec![StampedPose {
            stamp: 12.5,
            pose: Pose2::new(1.0, -2.0, 2.9),
        }];
        let back = parse_tum(&format_tum(&traj), Path::new("t.tum")).expect("parses");
        assert!((back[0].pose.theta - 2.9).abs() < 1e-6);
        assert!((back[0].pose.y + 2.0).abs() < 1e-6);
    }

    /// Regression (issue 15): a scaled quaternion scored ten times worse, and zero or
    /// tilted quaternions were accepted.
    #[test]
    fn quaternions_are_normalised_and_zero_or_tilted_ones_refused() {
        let p = Path::new("t.tum");
        let (s, c) = (0.4f64.sin(), 0.4f64.cos());
        let unit = parse_tum(&format!("1 0 0 0 0 0 {s} {c}\n"), p).expect("unit");
        let scaled = parse_tum(&format!("1 0 0 0 0 0 {} {}\n", 7.0 * s, 7.0 * c), p).expect("x7");
        assert!((unit[0].pose.theta - 0.8).abs() < 1e-9);
        assert!((scaled[0].pose.theta - unit[0].pose.theta).abs() < 1e-12);
        let e = parse_tum("1 0 0 0 0 0 0 0\n", p).expect_err("zero");
        assert!(
            e.to_string().contains("t.tum:1") && e.to_string().contains("norm"),
            "{e}"
        );
        let e = parse_tum("1 0 0 0 0.2 0 0 0.98\n", p).expect_err("tilted");
        assert!(e.to_string().contains("planar"), "{e}");
        // Rounding of a planar file is not a tilt.
        assert!(parse_tum("1 0 0 0 0.000001 -0.000001 0.5 0.866025\n", p).is_ok());
    }
}
