//! The Tiago-like robot: a round differential-drive base with a body up to ~1.1 m, and the
//! velocity/acceleration limits applied to commanded (v, ω).

use serde::{Deserialize, Serialize};

/// Geometry and limits of the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RobotConfig {
    /// Base radius (m); Tiago's base is ≈0.54 m across.
    pub radius: f64,
    /// Top of the body (m): the robot collides with every part whose band overlaps [0, height].
    pub height: f64,
    /// Mass (kg), for the contact dynamics.
    pub mass: f64,
    /// |v| limit (m/s).
    pub max_v: f64,
    /// |ω| limit (rad/s).
    pub max_w: f64,
    /// |dv/dt| limit (m/s²).
    pub max_acc_v: f64,
    /// |dω/dt| limit (rad/s²).
    pub max_acc_w: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            radius: 0.27,
            height: 1.1,
            mass: 40.0,
            max_v: 1.0,
            max_w: 1.5,
            max_acc_v: 1.0,
            max_acc_w: 2.0,
        }
    }
}

/// The base controller state: the velocity the wheels are currently driven at.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriveState {
    pub v: f64,
    pub w: f64,
}

impl DriveState {
    /// Moves the driven velocity toward the command over `dt`, within the limits.
    pub fn advance(&mut self, cfg: &RobotConfig, v_cmd: f64, w_cmd: f64, dt: f64) {
        let v_t = v_cmd.clamp(-cfg.max_v, cfg.max_v);
        let w_t = w_cmd.clamp(-cfg.max_w, cfg.max_w);
        let dv = cfg.max_acc_v * dt;
        let dw = cfg.max_acc_w * dt;
        self.v += (v_t - self.v).clamp(-dv, dv);
        self.w += (w_t - self.w).clamp(-dw, dw);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_clamp_and_ramp() {
        let cfg = RobotConfig::default();
        let mut d = DriveState::default();
        d.advance(&cfg, 5.0, -9.0, 0.1);
        assert!((d.v - 0.1).abs() < 1e-12 && (d.w + 0.2).abs() < 1e-12);
        for _ in 0..100 {
            d.advance(&cfg, 5.0, -9.0, 0.1);
        }
        assert_eq!((d.v, d.w), (cfg.max_v, -cfg.max_w));
    }
}
