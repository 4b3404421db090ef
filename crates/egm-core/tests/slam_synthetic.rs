//! The filter on a synthetic world whose truth is known: a room with pillars, a robot
//! driving a loop with drifting odometry, an ideal 180-beam laser.

use egm_core::eval::absolute_trajectory_error;
use egm_core::io::tum::StampedPose;
use egm_core::slam::{Slam, SlamConfig};
use egm_core::{LaserScan, Pose2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Seg = ((f64, f64), (f64, f64));

fn world() -> Vec<Seg> {
    let mut w = vec![
        ((-1.0, -1.0), (11.0, -1.0)),
        ((11.0, -1.0), (11.0, 7.0)),
        ((11.0, 7.0), (-1.0, 7.0)),
        ((-1.0, 7.0), (-1.0, -1.0)),
    ];
    // Square pillars make the room non-symmetric.
    for &(cx, cy, h) in &[(3.0, 3.0, 0.4), (7.5, 2.5, 0.6), (5.0, 5.5, 0.3), (9.0, 5.0, 0.25)] {
        let c = [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)];
        for i in 0..4 {
            w.push((c[i], c[(i + 1) % 4]));
        }
    }
    w
}

fn cast(world: &[Seg], p: &Pose2, a: f64, max: f64) -> f64 {
    let (dx, dy) = (p.theta + a).sin_cos();
    let (dx, dy) = (dy, dx);
    let mut best = max;
    for &((x1, y1), (x2, y2)) in world {
        let (ex, ey) = (x2 - x1, y2 - y1);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            continue;
        }
        let t = ((x1 - p.x) * ey - (y1 - p.y) * ex) / den;
        let u = ((x1 - p.x) * dy - (y1 - p.y) * dx) / den;
        if t > 0.0 && (0.0..=1.0).contains(&u) {
            best = best.min(t);
        }
    }
    best
}

/// (truth, odometry, scans) along a loop around the room, twice.
fn drive(seed: u64) -> (Vec<Pose2>, Vec<Pose2>, Vec<LaserScan>) {
    let w = world();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let corners: [(f64, f64); 5] = [(0.5, 0.5), (9.5, 0.5), (9.5, 6.0), (1.5, 6.0), (0.5, 0.5)];
    let mut truth = vec![Pose2::new(0.5, 0.5, 0.0)];
    for _lap in 0..2 {
        for c in corners.windows(2) {
            let (a, b) = (c[0], c[1]);
            let heading = (b.1 - a.1).atan2(b.0 - a.0);
            // Turn in place, then drive in 5 cm steps.
            let mut last = *truth.last().expect("start");
            while egm_core::geometry::normalize_angle(heading - last.theta).abs() > 0.05 {
                let d = egm_core::geometry::normalize_angle(heading - last.theta).clamp(-0.1, 0.1);
                last = Pose2::new(last.x, last.y, last.theta + d);
                truth.push(last);
            }
            let steps = ((b.0 - a.0).hypot(b.1 - a.1) / 0.05) as usize;
            for k in 1..=steps {
                let f = k as f64 / steps as f64;
                truth.push(Pose2::new(a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1), heading));
            }
        }
    }
    // Odometry: each true step with 5 % translation noise and a small heading bias.
    let mut odom = vec![truth[0]];
    for t in truth.windows(2) {
        let d = t[1].relative_to(&t[0]);
        let noisy = Pose2::new(
            d.x * (1.0 + 0.05 * rng.gen_range(-1.0..1.0)),
            d.y,
            d.theta * 1.03 + 0.002 * d.x.abs().max(0.01) * rng.gen_range(-1.0..1.0) + 0.0015 * d.x,
        );
        let last = *odom.last().expect("odom");
        odom.push(last.compose(&noisy));
    }
    let n = 180;
    let inc = std::f64::consts::PI / n as f64;
    let scans = truth
        .iter()
        .enumerate()
        .map(|(i, p)| LaserScan {
            stamp: i as f64 * 0.1,
            angle_min: (-std::f64::consts::FRAC_PI_2 + 0.5 * inc) as f32,
            angle_increment: inc as f32,
            range_min: 0.0,
            range_max: 20.0,
            ranges: (0..n)
                .map(|k| {
                    let a = -std::f64::consts::FRAC_PI_2 + (k as f64 + 0.5) * inc;
                    (cast(&w, p, a, 20.0) + 0.01 * rng.gen_range(-1.0..1.0)) as f32
                })
                .collect(),
        })
        .collect();
    (truth, odom, scans)
}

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
        .map(|(i, &pose)| StampedPose { stamp: i as f64 * 0.1, pose })
        .collect()
}

#[test]
fn slam_beats_odometry_on_a_known_world() {
    let (truth, odom, scans) = drive(1);
    let gt = stamped(&truth);
    let odo_ate = absolute_trajectory_error(&stamped(&odom), &gt, 1e-3).expect("ate").rmse;
    for preset in ["egm", "gm"] {
        let mut cfg = SlamConfig::preset(preset).expect("preset");
        cfg.particles = 15;
        let est = run(cfg, &odom, &scans);
        assert_eq!(est.len(), truth.len(), "a pose for every scan");
        let ate = absolute_trajectory_error(&est, &gt, 1e-3).expect("ate").rmse;
        assert!(ate < 0.08, "{preset}: ATE {ate:.3} m (odometry {odo_ate:.3} m)");
        assert!(ate < odo_ate / 3.0, "{preset}: ATE {ate:.3} m vs odometry {odo_ate:.3} m");
    }
}

#[test]
fn same_seed_same_run_different_seed_different_run() {
    let (_, odom, scans) = drive(2);
    let n = 400;
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 8;
    cfg.seed = 5;
    let a = run(cfg.clone(), &odom[..n], &scans[..n]);
    let b = run(cfg.clone(), &odom[..n], &scans[..n]);
    assert_eq!(a, b, "same seed must give the same trajectory (also with rayon)");
    cfg.seed = 6;
    let c = run(cfg, &odom[..n], &scans[..n]);
    assert_ne!(a, c);
}

#[test]
fn icp_matcher_also_maps_the_world() {
    let (truth, odom, scans) = drive(3);
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 10;
    cfg.matcher = egm_core::matching::MatcherConfig::Icp(Default::default());
    let est = run(cfg, &odom, &scans);
    let ate = absolute_trajectory_error(&est, &stamped(&truth), 1e-3).expect("ate").rmse;
    assert!(ate < 0.15, "ICP ATE {ate:.3} m");
}

#[test]
fn bad_scans_are_errors_not_panics() {
    let (_, odom, scans) = drive(4);
    let mut slam = Slam::new(SlamConfig::default()).expect("config");
    slam.process(odom[0], &scans[0], &Pose2::IDENTITY).expect("first scan");
    let mut short = scans[1].clone();
    short.ranges.truncate(90);
    let e = slam.process(odom[1], &short, &Pose2::IDENTITY).expect_err("beam count changed");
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
    slam.process(odom[1], &odd, &Pose2::IDENTITY).expect("NaN/inf readings are legal");
}
