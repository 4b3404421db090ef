//! The filter on the synthetic world of `egm_core::synthetic`, whose truth is known.

use egm_core::eval::absolute_trajectory_error;
use egm_core::io::tum::StampedPose;
use egm_core::slam::{Slam, SlamConfig};
use egm_core::synthetic::{drive, Drive};
use egm_core::{LaserScan, Pose2};

fn run(cfg: SlamConfig, odom: &[Pose2], scans: &[LaserScan]) -> Vec<StampedPose> {
    let mut slam = Slam::new(cfg).expect("config");
    for (o, s) in odom.iter().zip(scans) {
        slam.process(*o, s, &Pose2::IDENTITY).expect("process");
    }
    slam.trajectory()
}

fn stamped(poses: &[Pose2]) -> Vec<StampedPose> {
    poses
        .iter()
        .enumerate()
        .map(|(i, &pose)| StampedPose {
            stamp: i as f64 * 0.1,
            pose,
        })
        .collect()
}

#[test]
fn slam_beats_odometry_on_a_known_world() {
    let Drive { truth, odom, scans } = drive(1);
    let gt = stamped(&truth);
    let odo_ate = absolute_trajectory_error(&stamped(&odom), &gt, 1e-3)
        .expect("ate")
        .rmse;
    for preset in ["egm", "gm"] {
        let mut cfg = SlamConfig::preset(preset).expect("preset");
        cfg.particles = 15;
        let est = run(cfg, &odom, &scans);
        assert_eq!(est.len(), truth.len(), "a pose for every scan");
        let ate = absolute_trajectory_error(&est, &gt, 1e-3)
            .expect("ate")
            .rmse;
        assert!(
            ate < 0.08,
            "{preset}: ATE {ate:.3} m (odometry {odo_ate:.3} m)"
        );
        assert!(
            ate < odo_ate / 3.0,
            "{preset}: ATE {ate:.3} m vs odometry {odo_ate:.3} m"
        );
    }
}

#[test]
fn same_seed_same_run_different_seed_different_run() {
    let Drive { odom, scans, .. } = drive(2);
    let n = 400;
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 8;
    cfg.seed = 5;
    let a = run(cfg.clone(), &odom[..n], &scans[..n]);
    let b = run(cfg.clone(), &odom[..n], &scans[..n]);
    assert_eq!(
        a, b,
        "same seed must give the same trajectory (also with rayon)"
    );
    cfg.seed = 6;
    let c = run(cfg, &odom[..n], &scans[..n]);
    assert_ne!(a, c);
}

#[test]
fn icp_matcher_also_maps_the_world() {
    let Drive { truth, odom, scans } = drive(3);
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 10;
    cfg.matcher = egm_core::matching::MatcherConfig::Icp(Default::default());
    let est = run(cfg, &odom, &scans);
    let ate = absolute_trajectory_error(&est, &stamped(&truth), 1e-3)
        .expect("ate")
        .rmse;
    assert!(ate < 0.15, "ICP ATE {ate:.3} m");
}

#[test]
fn bad_scans_are_errors_not_panics() {
    let Drive { odom, scans, .. } = drive(4);
    let mut slam = Slam::new(SlamConfig::default()).expect("config");
    slam.process(odom[0], &scans[0], &Pose2::IDENTITY)
        .expect("first scan");
    let mut short = scans[1].clone();
    short.ranges.truncate(90);
    let e = slam
        .process(odom[1], &short, &Pose2::IDENTITY)
        .expect_err("beam count changed");
    assert!(e.to_string().contains("expected 180, got 90"), "{e}");
    let mut bad = scans[1].clone();
    bad.angle_increment = 0.0;
    assert!(slam.process(odom[1], &bad, &Pose2::IDENTITY).is_err());
    let nan_pose = Pose2::new(f64::NAN, 0.0, 0.0);
    assert!(slam.process(nan_pose, &scans[1], &Pose2::IDENTITY).is_err());
    // NaN readings are invalid beams and +inf is "no return" (REP 117): both are skipped.
    let mut odd = scans[1].clone();
    odd.ranges[3] = f32::NAN;
    odd.ranges[4] = f32::INFINITY;
    odd.ranges[5] = f32::NEG_INFINITY;
    slam.process(odom[1], &odd, &Pose2::IDENTITY)
        .expect("NaN/inf readings are legal");
}
