//! The filter on the synthetic world of `egm_core::synthetic`, whose truth is known.

mod common;

use common::{run_rbpf, stamped};
use egm_core::eval::absolute_trajectory_error;
use egm_core::io::carmen::{flaser_layout, parse_carmen, CarmenOptions};
use egm_core::io::tum::StampedPose;
use egm_core::slam::{MotionModel, Slam, SlamConfig};
use egm_core::synthetic::{cast, drive, world, Drive};
use egm_core::{LaserScan, Pose2};
use std::fmt::Write as _;

fn run(cfg: SlamConfig, odom: &[Pose2], scans: &[LaserScan]) -> Vec<StampedPose> {
    run_rbpf(cfg, odom, scans).trajectory()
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
    // A scan whose beam count differs from the first one's is a valid scan.
    let mut short = scans[1].clone();
    short.ranges.truncate(90);
    slam.process(odom[1], &short, &Pose2::IDENTITY)
        .expect("a changed beam count is not an error");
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

/// The synthetic drive written as a CARMEN log whose laser changes its layout from scan to
/// scan: FLASER 180, 181 and 361 beams over 180°, and ROBOTLASER1 lines with their own
/// start angle, resolution (0.6°, 401 beams over 240°) and a laser 0.2 m ahead of the axle.
fn mixed_layout_log(seed: u64) -> String {
    let Drive { truth, odom, .. } = drive(seed);
    let w = world();
    let mut out = String::new();
    let fmt_ranges = |pose: &Pose2, a0: f64, inc: f64, n: usize| -> String {
        (0..n)
            .map(|k| format!("{:.3}", cast(&w, pose, a0 + k as f64 * inc, 20.0)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mount = Pose2::new(0.2, 0.0, 0.0);
    for (i, (t, o)) in truth.iter().zip(&odom).enumerate() {
        let stamp = i as f64 * 0.1;
        if i % 4 == 3 {
            let (a0, inc, n) = (-120f64.to_radians(), 0.6f64.to_radians(), 401);
            let laser_true = t.compose(&mount);
            let laser_odom = o.compose(&mount);
            let r = fmt_ranges(&laser_true, a0, inc, n);
            writeln!(
                out,
                "ROBOTLASER1 0 {a0} {} {inc} 20 0.01 0 {n} {r} 0 {} {} {} {} {} {} 0 0 0 0 0 {stamp} h {stamp}",
                inc * (n - 1) as f64,
                laser_odom.x,
                laser_odom.y,
                laser_odom.theta,
                o.x,
                o.y,
                o.theta
            )
            .expect("write");
        } else {
            let n = [180, 181, 361][i % 4];
            let (a0, inc) = flaser_layout(n, std::f64::consts::PI);
            let r = fmt_ranges(t, a0 as f64, inc as f64, n);
            writeln!(
                out,
                "FLASER {n} {r} {x} {y} {th} {x} {y} {th} {stamp} h {stamp}",
                x = o.x,
                y = o.y,
                th = o.theta
            )
            .expect("write");
        }
    }
    out
}

#[test]
fn a_log_mixing_laser_layouts_maps() {
    let text = mixed_layout_log(1);
    let log = parse_carmen(
        &text,
        std::path::Path::new("mixed.clf"),
        &CarmenOptions::default(),
    )
    .expect("a log mixing layouts is valid");
    let counts: std::collections::BTreeSet<usize> =
        log.lasers.iter().map(|l| l.scan.len()).collect();
    assert_eq!(
        counts.into_iter().collect::<Vec<_>>(),
        vec![180, 181, 361, 401]
    );
    let Drive { truth, odom, .. } = drive(1);
    let gt = stamped(&truth);
    let odo_ate = absolute_trajectory_error(&stamped(&odom), &gt, 1e-3)
        .expect("ate")
        .rmse;
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 15;
    let mut slam = Slam::new(cfg).expect("config");
    for r in &log.lasers {
        slam.process(r.odom, &r.scan, &r.laser_mount)
            .expect("every layout is accepted");
    }
    let est = slam.trajectory();
    assert_eq!(est.len(), truth.len());
    let ate = absolute_trajectory_error(&est, &gt, 1e-3)
        .expect("ate")
        .rmse;
    assert!(
        ate < 0.08 && ate < odo_ate / 3.0,
        "mixed layouts: ATE {ate:.3} m (odometry {odo_ate:.3} m)"
    );
}

#[test]
fn matching_every_scan_gives_an_accurate_pose_for_every_scan() {
    let Drive { truth, odom, scans } = drive(5);
    let gt = stamped(&truth);
    let odo_ate = absolute_trajectory_error(&stamped(&odom), &gt, 1e-3)
        .expect("ate")
        .rmse;
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 10;
    assert!(
        !cfg.match_every_scan,
        "off by default (see docs/slam-benchmarks.md)"
    );
    cfg.match_every_scan = true;
    let slam = run_rbpf(cfg, &odom, &scans);
    let ate = |t: &[StampedPose]| absolute_trajectory_error(t, &gt, 1e-3).expect("ate").rmse;
    let (matched, filled) = (slam.trajectory(), slam.trajectory_with(false));
    assert_eq!(matched.len(), truth.len());
    assert_ne!(matched, filled, "the matches replace the odometry fill");
    let a = ate(&matched);
    assert!(
        a < 0.08 && a < odo_ate / 3.0,
        "ATE {a:.4} m (odometry {odo_ate:.4} m)"
    );
}

/// The synthetic drive with the odometry's heading slipping by `deg` at scan `at` (the
/// wheels spun while the robot turned): every later odometry pose is turned by it.
fn slipped(odom: &[Pose2], at: usize, deg: f64) -> Vec<Pose2> {
    let slip = Pose2::new(0.0, 0.0, deg.to_radians());
    let pivot = odom[at];
    odom.iter()
        .enumerate()
        .map(|(i, o)| {
            if i < at {
                *o
            } else {
                // Seen from the slip: the rest of the path turned about the pose at `at`.
                pivot.compose(&slip).compose(&o.relative_to(&pivot))
            }
        })
        .collect()
}

#[test]
fn a_loss_that_no_heading_explains_is_not_rescued() {
    // Scans 700..760 are seen from elsewhere in the room (2 m over, facing back): every
    // match collapses as under a slip, but no heading brings the score back, so the
    // rescue is declined and the climbs stand.
    let Drive {
        odom,
        mut scans,
        truth,
    } = drive(1);
    let w = world();
    for i in 700..760 {
        let p = truth[i];
        let elsewhere = Pose2::new(10.0 - p.x, 6.0 - p.y, p.theta + 2.5);
        let s = &mut scans[i];
        let (a0, inc) = (s.angle_min as f64, s.angle_increment as f64);
        for (k, r) in s.ranges.iter_mut().enumerate() {
            *r = cast(&w, &elsewhere, a0 + k as f64 * inc, 20.0) as f32;
        }
    }
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 10;
    cfg.rescue.rotation_search = 70f64.to_radians();
    let slam = run_rbpf(cfg, &odom, &scans);
    let declined = slam.stats().iter().filter(|s| s.rescue_declined).count();
    let taken = slam.stats().iter().filter(|s| s.rescued).count();
    assert!(declined >= 1, "the loss was not noticed");
    assert_eq!(
        taken, 0,
        "a heading was taken for a loss no heading explains"
    );
}

#[test]
fn the_rescue_recovers_a_heading_slip_the_whole_filter_shares() {
    // 60° at scan 700 (after enough updates for the score history): every particle's
    // match collapses (best score 25 against about 170), the filter is lost without the
    // rescue. The window is widened to cover the slip (the preset's 0.5 rad covers FR079's).
    // The heading search is off: the slip is one odometry step, so the motion model's prior
    // spans it and the search alone finds it (checked at the end).
    let Drive { truth, odom, scans } = drive(1);
    let gt = stamped(&truth);
    let odom = slipped(&odom, 700, 60.0);
    let ate = |rescue: f64, sigmas: f64| {
        let mut cfg = SlamConfig::preset("egm").expect("preset");
        cfg.particles = 10;
        cfg.rescue.rotation_search = rescue;
        cfg.heading_search_sigmas = sigmas;
        let slam = run_rbpf(cfg, &odom, &scans);
        let rescued = slam.stats().iter().filter(|s| s.rescued).count();
        let e = absolute_trajectory_error(&slam.trajectory(), &gt, 1e-3).expect("ate");
        (e.rmse, rescued)
    };
    let (without, none) = ate(0.0, 0.0);
    let (with, rescued) = ate(70f64.to_radians(), 0.0);
    assert_eq!(none, 0);
    assert!(
        rescued >= 1,
        "the slip was not noticed (or the rescue was declined)"
    );
    assert!(without > 0.3, "without the rescue: ATE {without:.3} m");
    assert!(
        with < 0.1 && with < without / 3.0,
        "with: {with:.3} m, without: {without:.3} m"
    );
    let (searched, _) = ate(0.0, 3.0);
    assert!(
        searched < 0.1 && searched < without / 3.0,
        "the heading search alone: {searched:.3} m, without: {without:.3} m"
    );
}

/// The synthetic drive without the scans `from..to` (a logger stall): the odometry across
/// the gap is right, but it is one step, so the motion model spreads the particles' headings
/// by its whole turn at once.
fn stalled(d: &Drive, from: usize, to: usize) -> (Vec<Pose2>, Vec<LaserScan>, Vec<Pose2>) {
    let keep = |i: &usize| !(from..to).contains(i);
    let pick = |v: &[Pose2]| (0..v.len()).filter(keep).map(|i| v[i]).collect::<Vec<_>>();
    let scans = (0..d.scans.len())
        .filter(keep)
        .map(|i| d.scans[i].clone())
        .collect();
    (pick(&d.odom), scans, pick(&d.truth))
}

#[test]
fn a_turn_across_a_stall_is_matched_over_the_headings_its_prior_spans() {
    let d = drive(1);
    // The first corner's turn in place (90°) and the steps around it, as one odometry step.
    let corner = (1..d.truth.len())
        .find(|&i| (d.truth[i].theta - d.truth[i - 1].theta).abs() > 0.05)
        .expect("a turn");
    let (odom, scans, truth) = stalled(&d, corner - 3, corner + 20);
    let turn = (truth[corner - 3].theta - truth[corner - 4].theta).abs();
    assert!(turn > 1.4, "the stall spans the corner: {turn:.2} rad");
    let gt: Vec<StampedPose> = truth
        .iter()
        .zip(&scans)
        .map(|(&pose, s)| StampedPose {
            stamp: s.stamp,
            pose,
        })
        .collect();
    let run = |sigmas: f64| {
        let mut cfg = SlamConfig::preset("egm").expect("preset");
        cfg.particles = 10;
        cfg.heading_search_sigmas = sigmas;
        let slam = run_rbpf(cfg, &odom, &scans);
        let gap = slam
            .stats()
            .iter()
            .find(|s| s.scan_index == corner - 3)
            .expect("the scan after the stall is an update")
            .clone();
        let e = absolute_trajectory_error(&slam.trajectory(), &gt, 1e-3).expect("ate");
        (gap, e.rmse)
    };
    let (climbed, _) = run(0.0);
    let (searched, ate) = run(3.0);
    // The prior: the motion model's heading noise for a 90° turn (about 0.3 rad).
    assert!(climbed.spread_theta > 0.15, "{:.3}", climbed.spread_theta);
    assert!(
        searched.matched_spread_theta < 0.05
            && searched.matched_spread_theta < climbed.matched_spread_theta / 3.0,
        "headings after the match: searched {:.3} rad, climbed only {:.3} rad",
        searched.matched_spread_theta,
        climbed.matched_spread_theta
    );
    assert!(ate < 0.08, "ATE {ate:.3} m");
}

/// The synthetic drive with the laser blind (NaN ranges) over the second half of the first
/// lap while the odometry overstates every step by `scale`: the robot comes back to the
/// start further off than any climb reaches, with nothing seen on the way.
fn blind_return(d: &Drive, scale: f64) -> (Vec<Pose2>, Vec<LaserScan>, usize, usize) {
    let far = (1..d.truth.len())
        .find(|&i| d.truth[i].x > 9.4 && d.truth[i].y > 5.9)
        .expect("the far corner");
    let back = (far..d.truth.len())
        .find(|&i| d.truth[i].x < 0.6 && d.truth[i].y < 0.6)
        .expect("back at the start");
    let mut odom = vec![d.odom[0]];
    for i in 1..d.odom.len() {
        let mut step = d.odom[i].relative_to(&d.odom[i - 1]);
        if (far..back).contains(&i) {
            (step.x, step.y) = (step.x * scale, step.y * scale);
        }
        let last = odom[i - 1];
        odom.push(last.compose(&step));
    }
    let mut scans = d.scans.clone();
    for s in &mut scans[far..back] {
        s.ranges.iter_mut().for_each(|r| *r = f32::NAN);
    }
    (odom, scans, far, back)
}

#[test]
fn a_loop_whose_drift_no_climb_reaches_is_closed_by_the_loop_search() {
    let d = drive(1);
    let (odom, scans, far, back) = blind_return(&d, 1.15);
    // Positions in the frame of the start (where the filter starts).
    let start = d.truth[0].inverse();
    // Lap 2 from the 80th scan after the return: the first update that sees the start
    // finds the loop (and, when asked to, the next confirms it: about 60 scans after the
    // return here).
    let lap2_start = back + 80;
    let lap2 = |t: &[StampedPose]| -> f64 {
        let e: Vec<f64> = t[lap2_start..]
            .iter()
            .zip(&d.truth[lap2_start..])
            .map(|(a, b)| {
                let b = start.compose(b);
                (a.pose.x - b.x).hypot(a.pose.y - b.y).powi(2)
            })
            .collect();
        (e.iter().sum::<f64>() / e.len() as f64).sqrt()
    };
    let run = |enabled: bool, confirmations: usize| {
        let mut cfg = SlamConfig::preset("egm").expect("preset");
        cfg.particles = 10;
        // The particles trust the odometry and so share its drift, as after resamplings
        // that left one lineage: none comes back within a climb's reach of the start.
        cfg.motion = MotionModel {
            srr: 0.01,
            srt: 0.01,
            str: 0.02,
            stt: 0.02,
        };
        cfg.loop_search.enabled = enabled;
        cfg.loop_search.confirmations = confirmations;
        let slam = run_rbpf(cfg, &odom, &scans);
        let found: Vec<_> = slam.stats().iter().filter_map(|s| s.loop_closure).collect();
        let moved_at = slam.stats().iter().find_map(|s| {
            s.loop_closure
                .is_some_and(|c| c.moved)
                .then_some(s.scan_index)
        });
        (lap2(&slam.trajectory()), found, moved_at)
    };
    let drift = (odom[back].x - d.truth[back].x).hypot(odom[back].y - d.truth[back].y);
    assert!(
        drift > 0.4,
        "the blind stretch ({far}..{back}) drifts {drift:.2} m"
    );
    let (without, none, _) = run(false, 1);
    let (with, found, moved_at) = run(true, 1);
    assert!(none.is_empty());
    let closed: Vec<_> = found.iter().filter(|c| c.moved).collect();
    assert!(
        without > 0.5,
        "without the search the loop stays open: {without:.3} m"
    );
    assert!(
        closed.len() == 1 && closed[0].shift_xy > 0.5,
        "one closure, as far as the drift: {found:?}"
    );
    assert!(
        moved_at.is_some_and(|i| i < lap2_start),
        "moved at scan {moved_at:?}, lap 2 from {lap2_start}"
    );
    assert!(
        with < 0.1 && with < without / 5.0,
        "lap 2 with the search {with:.3} m, without {without:.3} m"
    );
    // Asked for two agreeing findings, the first waits for the next update's; that one
    // moves the filter, and the loop closes as well.
    let (with2, found2, moved_at2) = run(true, 2);
    let at = found2.iter().position(|c| c.moved).expect("moved");
    assert!(
        at > 0 && found2[at].confirmations == 2 && found2[at - 1].confirmations == 1,
        "the closure was confirmed by the finding before: {found2:?}"
    );
    assert!(
        moved_at2.is_some_and(|i| i < lap2_start) && with2 < 0.1,
        "confirmed at scan {moved_at2:?}, lap 2 {with2:.3} m"
    );
}

#[test]
fn a_drive_whose_loops_the_climbs_close_is_not_moved_by_the_loop_search() {
    // The plain drive: every return to a place is within the climbs' reach, so the scan
    // fits the old keyframes near where the particle already is.
    let Drive { truth, odom, scans } = drive(1);
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 10;
    cfg.loop_search.enabled = true;
    let slam = run_rbpf(cfg, &odom, &scans);
    let closed: Vec<_> = slam.stats().iter().filter_map(|s| s.loop_closure).collect();
    assert!(closed.is_empty(), "{closed:?}");
    let e = absolute_trajectory_error(&slam.trajectory(), &stamped(&truth), 1e-3).expect("ate");
    assert!(e.rmse < 0.08, "ATE {:.3} m", e.rmse);
}
