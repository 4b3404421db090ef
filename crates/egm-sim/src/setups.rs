//! The sensor setups of the paper, by name: which LiDARs and cameras the robot carries.
//!
//! | name     | LiDARs       | cameras                      |
//! |----------|--------------|------------------------------|
//! | `AS`     | front, back  | front, back, left, right     |
//! | `FB_CL`  | front, back  | front, back                  |
//! | `LRFB_C` | —            | front, back, left, right     |
//! | `FB_L`   | front, back  | —                            |
//! | `F_CL`   | front        | front                        |
//!
//! `F_CL` is the real Tiago of the paper's Table 5 (one RGB-D camera, one LiDAR); the
//! first four are the simulated setups of its Tables 1–2.
//! LiDARs sit in the base at 0.2 m (they see table legs, not table tops); cameras sit at 1.0 m
//! on the body, tilted 20° down, so they see table tops and the floor around the robot.

use crate::camera::CameraConfig;
use crate::lidar::LidarConfig;
use egm_core::geometry::Pose3;
use egm_core::{EgmError, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

pub const SETUP_NAMES: &[&str] = &["AS", "FB_CL", "LRFB_C", "FB_L", "F_CL"];

/// The sensors a robot carries.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorSetup {
    pub name: String,
    pub lidars: Vec<LidarConfig>,
    pub cameras: Vec<CameraConfig>,
}

/// Height of the LiDAR scan plane (m).
pub const LIDAR_Z: f64 = 0.2;
/// Camera height (m) and downward tilt (rad).
pub const CAMERA_Z: f64 = 1.0;
pub const CAMERA_PITCH: f64 = 0.35;

fn lidar(name: &str, x: f64, yaw: f64) -> LidarConfig {
    LidarConfig {
        name: name.into(),
        mount: Pose3 {
            x,
            z: LIDAR_Z,
            yaw,
            ..Pose3::default()
        },
        ..LidarConfig::default()
    }
}

fn camera(name: &str, x: f64, y: f64, yaw: f64) -> CameraConfig {
    CameraConfig {
        name: name.into(),
        mount: Pose3 {
            x,
            y,
            z: CAMERA_Z,
            roll: 0.0,
            pitch: CAMERA_PITCH,
            yaw,
        },
        ..CameraConfig::default()
    }
}

impl SensorSetup {
    /// One of [`SETUP_NAMES`].
    pub fn by_name(name: &str) -> Result<SensorSetup> {
        let front_back_lidars = || {
            vec![
                lidar("lidar_front", 0.2, 0.0),
                lidar("lidar_back", -0.2, PI),
            ]
        };
        let fb_cams = || {
            vec![
                camera("camera_front", 0.2, 0.0, 0.0),
                camera("camera_back", -0.2, 0.0, PI),
            ]
        };
        let lr_cams = || {
            vec![
                camera("camera_left", 0.0, 0.2, FRAC_PI_2),
                camera("camera_right", 0.0, -0.2, -FRAC_PI_2),
            ]
        };
        let (lidars, cameras) = match name {
            "AS" => (front_back_lidars(), [fb_cams(), lr_cams()].concat()),
            "FB_CL" => (front_back_lidars(), fb_cams()),
            "LRFB_C" => (Vec::new(), [fb_cams(), lr_cams()].concat()),
            "FB_L" => (front_back_lidars(), Vec::new()),
            "F_CL" => (
                vec![lidar("lidar_front", 0.2, 0.0)],
                vec![camera("camera_front", 0.2, 0.0, 0.0)],
            ),
            other => {
                return Err(EgmError::invalid(
                    "setup",
                    other,
                    format!(
                        "unknown sensor setup (expected one of {})",
                        SETUP_NAMES.join(", ")
                    ),
                ))
            }
        };
        Ok(SensorSetup {
            name: name.into(),
            lidars,
            cameras,
        })
    }

    /// No sensors at all (pure driving, e.g. odometry studies).
    pub fn none() -> SensorSetup {
        SensorSetup {
            name: "none".into(),
            ..SensorSetup::default()
        }
    }
}
