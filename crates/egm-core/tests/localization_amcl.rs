//! AMCL on a synthetic room: convergence from a wrong guess, global localization,
//! KLD adaptation, recovery after a kidnapping, determinism.

mod nav_world;

use egm_core::geometry::normalize_angle;
use egm_core::localization::{Amcl, AmclConfig};
use egm_core::Pose2;
use nav_world::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const TOUR: [(f64, f64); 6] = [
    (4.0, 2.0),
    (8.0, 3.0),
    (8.5, 7.0),
    (4.0, 7.0),
    (1.5, 4.5),
    (4.0, 2.0),
];

struct Run {
    /// (travelled distance, position error, heading error, overlap ratio, particles) per filter update
    log: Vec<(f64, f64, f64, f64, usize)>,
    amcl: Amcl,
    truth: Pose2,
}

/// Drives the tour (twice if `laps` = 2) from `start`, feeding noisy odometry and ray-cast scans.
fn drive(
    mut amcl: Amcl,
    start: Pose2,
    laps: usize,
    seed: u64,
    kidnap_at: Option<(f64, Pose2)>,
) -> Run {
    let map = distinctive_room();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut truth = start;
    let mut odom = Odometry::new(Pose2::new(0.0, 0.0, 0.0));
    let mut travelled = 0.0;
    let mut log = Vec::new();
    let mut kidnap = kidnap_at;
    for _ in 0..laps {
        for &wp in &TOUR {
            while (truth.x - wp.0).hypot(truth.y - wp.1) > 0.05 {
                let next = drive_toward(&truth, wp, 0.05);
                let o = odom.step(&truth, &next, &mut rng);
                travelled += dist(&truth, &next);
                truth = next;
                if let Some((at, to)) = kidnap {
                    if travelled >= at {
                        truth = to; // teleported: odometry does not notice
                        kidnap = None;
                    }
                }
                // The scan is taken in the laser frame, mounted at `laser_pose` in base_link.
                let laser = truth.compose(&amcl.config().laser_pose);
                let scan = cast_scan(&map, &laser, 180, 8.0, &[], 0.01, &mut rng);
                let out = amcl.update(o, &scan).expect("update");
                if out.updated {
                    let e = amcl.estimate();
                    log.push((
                        travelled,
                        dist(&e.pose, &truth),
                        normalize_angle(e.pose.theta - truth.theta).abs(),
                        amcl.overlap_ratio(&truth),
                        amcl.len(),
                    ));
                }
            }
        }
    }
    if std::env::var("NAV_DEBUG").is_ok() {
        for l in &log {
            eprintln!(
                "{:.2} err {:.3} ang {:.3} ov {:.2} n {}",
                l.0, l.1, l.2, l.3, l.4
            );
        }
    }
    Run { log, amcl, truth }
}

/// The odometry noise model matched to the simulated wheel odometry (5 % slip): ROS'
/// default alphas (0.2, i.e. a 45 % standard deviation) spread the cloud far wider than the
/// drift of these tests.
fn tuned(cfg: AmclConfig) -> AmclConfig {
    AmclConfig {
        odom_alpha1: 0.05,
        odom_alpha2: 0.05,
        odom_alpha3: 0.05,
        odom_alpha4: 0.05,
        ..cfg
    }
}

#[test]
fn converges_from_a_wrong_initial_guess_within_3_m() {
    let map = distinctive_room();
    let cfg = tuned(AmclConfig {
        max_particles: 2000,
        seed: 3,
        ..Default::default()
    });
    let mut amcl = Amcl::new(&map, cfg).expect("amcl");
    let start = Pose2::new(2.0, 2.0, 0.0);
    // 0.86 m and 0.3 rad off, ROS' default initial covariance.
    let guess = Pose2::new(2.7, 1.5, 0.3);
    amcl.set_initial_pose(
        guess,
        [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.0685]],
    )
    .expect("pose");
    assert!(
        dist(&amcl.estimate().pose, &start) > 0.6,
        "the guess starts wrong"
    );
    let run = drive(amcl, start, 1, 11, None);
    let after: Vec<_> = run.log.iter().filter(|l| l.0 >= 3.0).collect();
    assert!(
        after.len() > 20,
        "enough updates after 3 m: {}",
        after.len()
    );
    for &&(d, e, a, _, _) in &after {
        assert!(
            e < 0.15 && a < 0.1,
            "at {d:.2} m: error {e:.3} m, {a:.3} rad"
        );
    }
    let mean_err = after.iter().map(|l| l.1).sum::<f64>() / after.len() as f64;
    assert!(mean_err < 0.07, "mean error {mean_err:.3} m");
    let last = run.log.last().expect("log");
    assert!(last.3 >= 0.8, "overlap ratio {:.2}", last.3);
    // KLD: a converged cloud needs far fewer than max_particles.
    assert!(last.4 < 2000 && last.4 >= 100, "{} particles", last.4);
    let cov = run.amcl.estimate().covariance;
    assert!(
        cov[0][0] < 0.05 && cov[1][1] < 0.05,
        "tight covariance {cov:?}"
    );
}

#[test]
fn converges_with_ros_default_parameters_too() {
    let map = distinctive_room();
    let mut amcl = Amcl::new(
        &map,
        AmclConfig {
            max_particles: 2000,
            seed: 3,
            ..Default::default()
        },
    )
    .expect("amcl");
    amcl.set_initial_pose(
        Pose2::new(2.7, 1.5, 0.3),
        [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.0685]],
    )
    .expect("pose");
    let run = drive(amcl, Pose2::new(2.0, 2.0, 0.0), 1, 11, None);
    let after: Vec<_> = run.log.iter().filter(|l| l.0 >= 3.0).collect();
    let mean_err = after.iter().map(|l| l.1).sum::<f64>() / after.len() as f64;
    let worst = after.iter().map(|l| l.1).fold(0.0, f64::max);
    assert!(
        mean_err < 0.15 && worst < 0.3,
        "mean {mean_err:.3} m, worst {worst:.3} m"
    );
}

#[test]
fn global_localization_converges_in_a_distinctive_room() {
    let map = distinctive_room();
    let cfg = tuned(AmclConfig {
        max_particles: 10000,
        min_particles: 300,
        laser_max_beams: 60,
        seed: 21,
        ..Default::default()
    });
    let mut amcl = Amcl::new(&map, cfg).expect("amcl");
    amcl.global_localization().expect("global");
    assert_eq!(amcl.len(), 10000);
    let start = Pose2::new(2.0, 2.0, 0.0);
    assert!(
        amcl.overlap_ratio(&start) < 0.05,
        "spread over the room at first"
    );
    let run = drive(amcl, start, 1, 5, None);
    let last = run.log.last().expect("log");
    assert!(
        last.1 < 0.15 && last.2 < 0.1,
        "final error {:.3} m {:.3} rad",
        last.1,
        last.2
    );
    assert!(last.3 > 0.8, "overlap {:.2}", last.3);
    assert!(last.4 < 2000, "KLD shrank the cloud to {}", last.4);
    let converged_at = run
        .log
        .iter()
        .find(|l| l.1 < 0.2)
        .map(|l| l.0)
        .expect("converges somewhere");
    assert!(converged_at < 8.0, "converged after {converged_at:.1} m");
}

#[test]
fn recovers_from_a_kidnapping_with_random_particles() {
    let map = distinctive_room();
    let cfg = tuned(AmclConfig {
        max_particles: 5000,
        recover_alpha_slow: 0.001,
        recover_alpha_fast: 0.1,
        laser_max_beams: 60,
        seed: 8,
        ..Default::default()
    });
    let mut amcl = Amcl::new(&map, cfg).expect("amcl");
    let start = Pose2::new(2.0, 2.0, 0.0);
    amcl.set_initial_pose(
        start,
        [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]],
    )
    .expect("pose");
    // At 6 m into the tour (heading to (8, 3)), the robot is carried 2.5 m away.
    let run = drive(amcl, start, 2, 9, Some((6.0, Pose2::new(5.5, 5.0, 0.2))));
    let before: Vec<_> = run.log.iter().filter(|l| l.0 < 6.0).collect();
    assert!(
        before.iter().all(|l| l.1 < 0.3),
        "tracked before the kidnapping"
    );
    let lost = run
        .log
        .iter()
        .filter(|l| l.0 >= 6.0)
        .map(|l| l.1)
        .fold(0.0, f64::max);
    assert!(lost > 1.0, "the kidnapping is felt: {lost:.2} m");
    let last = run.log.last().expect("log");
    assert!(
        last.1 < 0.2,
        "relocalized, final error {:.3} m (truth {:?})",
        last.1,
        run.truth
    );
    // ... within 10 m of driving after the kidnapping, and stays so.
    let late: Vec<_> = run.log.iter().filter(|l| l.0 >= 16.0).collect();
    assert!(late.iter().all(|l| l.1 < 0.2), "tracked again from 16 m on");
}

#[test]
fn tracks_base_link_with_an_offset_laser() {
    let map = distinctive_room();
    let laser_pose = Pose2::new(0.25, 0.05, 0.3);
    let cfg = tuned(AmclConfig {
        max_particles: 2000,
        seed: 6,
        laser_pose,
        ..Default::default()
    });
    let mut amcl = Amcl::new(&map, cfg).expect("amcl");
    amcl.set_initial_pose(
        Pose2::new(2.3, 1.8, 0.1),
        [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.03]],
    )
    .expect("pose");
    let run = drive(amcl, Pose2::new(2.0, 2.0, 0.0), 1, 13, None);
    let after: Vec<_> = run.log.iter().filter(|l| l.0 >= 3.0).collect();
    let mean_err = after.iter().map(|l| l.1).sum::<f64>() / after.len() as f64;
    assert!(
        mean_err < 0.07,
        "base_link tracked, mean error {mean_err:.3} m"
    );
    assert!(after.iter().all(|l| l.2 < 0.1), "heading tracked");
}

#[test]
fn same_seed_same_run() {
    let map = distinctive_room();
    let cfg = AmclConfig {
        max_particles: 500,
        seed: 4,
        ..Default::default()
    };
    let mk = || {
        let mut a = Amcl::new(&map, cfg.clone()).expect("amcl");
        a.set_initial_pose(
            Pose2::new(2.2, 2.1, 0.1),
            [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.05]],
        )
        .expect("p");
        a
    };
    let a = drive(mk(), Pose2::new(2.0, 2.0, 0.0), 1, 1, None);
    let b = drive(mk(), Pose2::new(2.0, 2.0, 0.0), 1, 1, None);
    assert_eq!(a.amcl.particles(), b.amcl.particles());
}

#[test]
fn no_update_before_the_robot_moves_enough() {
    let map = distinctive_room();
    let mut amcl = Amcl::new(
        &map,
        AmclConfig {
            max_particles: 300,
            ..Default::default()
        },
    )
    .expect("amcl");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let scan = cast_scan(
        &map,
        &Pose2::new(0.0, 0.0, 0.0),
        90,
        8.0,
        &[],
        0.0,
        &mut rng,
    );
    assert!(
        amcl.update(Pose2::IDENTITY, &scan).expect("first").updated,
        "first scan updates"
    );
    assert!(
        !amcl
            .update(Pose2::new(0.1, 0.0, 0.1), &scan)
            .expect("small")
            .updated
    );
    assert!(
        amcl.update(Pose2::new(0.25, 0.0, 0.0), &scan)
            .expect("far")
            .updated
    );
    assert!(amcl.update(Pose2::new(f64::NAN, 0.0, 0.0), &scan).is_err());
}
