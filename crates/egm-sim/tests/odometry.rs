//! Odometry drifts from ground truth by a plausible, configurable amount over a 50 m drive,
//! and the same seed gives the same run.

use egm_sim::{OdometryConfig, Scenario, SensorSetup, World, WorldConfig};
use std::path::Path;

const OPEN: &str = r#"
name = "open"
size = [20.0, 20.0]
home = [10.0, 4.5, 0.0]
waypoints = [[10.0, 10.0]]
"#;

/// Drives a 5 m-radius circle for 50 m; returns (position error, heading error, truth, odom).
fn drive(odom: OdometryConfig, seed: u64) -> (f64, f64, egm_core::Pose2, egm_core::Pose2) {
    let sc = Scenario::from_toml_str(OPEN, Path::new("open.toml"), 0.27).expect("scenario");
    let cfg = WorldConfig {
        odometry: odom,
        ..WorldConfig::default()
    };
    let mut w = World::new(sc, SensorSetup::none(), cfg, seed).expect("world");
    while w.distance_driven() < 50.0 {
        w.step(0.5, 0.1, 0.1).expect("step");
    }
    assert!(w.contacts().is_empty(), "open room: {:?}", w.contacts());
    let (t, o) = (w.true_pose(), w.odom_pose());
    let dth = egm_core::geometry::normalize_angle(t.theta - o.theta).abs();
    ((t.x - o.x).hypot(t.y - o.y), dth, t, o)
}

fn mean_error(odom: &OdometryConfig, seeds: std::ops::Range<u64>) -> f64 {
    let n = seeds.end - seeds.start;
    seeds.map(|s| drive(odom.clone(), s).0).sum::<f64>() / n as f64
}

#[test]
fn perfect_odometry_follows_ground_truth() {
    let (e, dth, t, _) = drive(OdometryConfig::perfect(), 1);
    assert!(e < 0.01 && dth < 1e-3, "error {e} m, {dth} rad");
    // And the robot really drove the circle (about 1.6 turns of radius 5 m).
    assert!((t.x - 10.0).hypot(t.y - 9.5) > 4.5);
}

#[test]
fn default_odometry_drifts_plausibly_and_more_noise_drifts_more() {
    let def = OdometryConfig::default();
    let e_def = mean_error(&def, 0..6);
    // A few per cent of 50 m at most, but clearly not zero.
    assert!(
        e_def > 0.1 && e_def < 3.0,
        "default drift over 50 m: {e_def:.3} m"
    );
    let noisy = OdometryConfig {
        alpha1: def.alpha1 * 9.0,
        alpha2: def.alpha2 * 9.0,
        alpha3: def.alpha3 * 9.0,
        alpha4: def.alpha4 * 9.0,
        scale_trans: def.scale_trans * 3.0,
        scale_rot: def.scale_rot * 3.0,
    };
    let e_noisy = mean_error(&noisy, 0..6);
    eprintln!("mean drift over 50 m: default {e_def:.3} m, 3x noise {e_noisy:.3} m");
    assert!(
        e_noisy > 1.8 * e_def,
        "3x sigma should drift more: {e_noisy:.3} vs {e_def:.3} m"
    );
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let a = drive(OdometryConfig::default(), 42);
    let b = drive(OdometryConfig::default(), 42);
    let c = drive(OdometryConfig::default(), 43);
    assert_eq!(a.3, b.3, "odometry must repeat exactly");
    assert_eq!(a.2, b.2, "ground truth must repeat exactly");
    assert_ne!(a.3, c.3, "another seed, another drift");
}
