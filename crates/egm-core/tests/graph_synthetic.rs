//! The graph back end on the synthetic world of `egm_core::synthetic` (known truth), beside
//! the filter on the same drive, and its answers to bad input.

mod common;

use common::{run_graph, run_rbpf, stamped};
use egm_core::eval::absolute_trajectory_error;
use egm_core::graph::{GraphConfig, GraphSlam};
use egm_core::io::tum::StampedPose;
use egm_core::slam::SlamConfig;
use egm_core::synthetic::{drive, Drive};
use egm_core::Pose2;

/// Mean absolute heading error after the rigid alignment of the ATE (a rotation of the
/// whole trajectory is the map frame's freedom, not an error; aligning on the first pose
/// alone would count the first scans' small error against every later pose).
fn heading_error(est: &[StampedPose], truth: &[Pose2]) -> f64 {
    let off = absolute_trajectory_error(est, &stamped(truth), 1e-3)
        .expect("ate")
        .alignment
        .theta;
    est.iter()
        .zip(truth)
        .map(|(e, t)| egm_core::geometry::normalize_angle(e.pose.theta + off - t.theta).abs())
        .sum::<f64>()
        / truth.len() as f64
}

#[test]
fn both_presets_map_the_synthetic_drive_and_the_graph_is_at_least_as_good() {
    let Drive { truth, odom, scans } = drive(1);
    let gt = stamped(&truth);
    let odo_ate = absolute_trajectory_error(&stamped(&odom), &gt, 1e-3)
        .expect("ate")
        .rmse;
    let g = run_graph(GraphConfig::preset("graph").expect("preset"), &odom, &scans);
    let est = g.trajectory();
    assert_eq!(est.len(), truth.len(), "a pose for every scan");
    let graph_ate = absolute_trajectory_error(&est, &gt, 1e-3)
        .expect("ate")
        .rmse;
    // The drive starts moving at once: the first scans must not stick to where the
    // first one was taken (local_match.min_submap_nodes).
    let (moved, truly) = (est[20].pose.x - est[0].pose.x, truth[20].x - truth[0].x);
    assert!(
        (moved - truly).abs() < 0.05,
        "after 20 scans: {moved:.3} m of {truly:.3} m"
    );
    let stats = g.stats();
    assert!(stats.nodes > 50 && stats.submaps >= 2, "{stats:?}");
    assert!(
        stats.closures_found > 0,
        "the second lap closes loops: {stats:?}"
    );
    assert!(
        graph_ate < 0.05 && graph_ate < odo_ate / 3.0,
        "graph ATE {graph_ate:.3} m (odometry {odo_ate:.3} m)"
    );
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = 15;
    let rbpf_est = run_rbpf(cfg, &odom, &scans).trajectory();
    let rbpf_ate = absolute_trajectory_error(&rbpf_est, &gt, 1e-3)
        .expect("ate")
        .rmse;
    assert!(rbpf_ate < 0.08, "egm ATE {rbpf_ate:.3} m");
    // Every scan is matched, not filled in from odometry: headings are closer to truth.
    let (gh, rh) = (
        heading_error(&est, &truth),
        heading_error(&rbpf_est, &truth),
    );
    assert!(
        gh < rh,
        "heading error graph {gh:.4} rad vs egm {rh:.4} rad"
    );
    // The map has walls where the room's walls are (the map frame starts at the first
    // scan, which the drive takes at (0.5, 0.5, 0): the east wall x = 11 is at 10.5).
    let m = g.map();
    let occupied = m.data.iter().filter(|&&v| v == 1.0).count();
    assert!(occupied > 300, "{occupied} occupied cells");
    let (c, r) = m
        .world_to_cell(10.5, 2.5)
        .expect("east wall inside the map");
    let near = (r.saturating_sub(1)..=r + 1)
        .flat_map(|rr| (c.saturating_sub(2)..=c + 2).map(move |cc| (cc, rr)))
        .any(|(cc, rr)| m.get(cc, rr) == 1.0);
    assert!(near, "east wall is occupied");
}

#[test]
fn the_graph_is_deterministic() {
    let Drive { odom, scans, .. } = drive(2);
    let n = 500;
    let mut cfg = GraphConfig::preset("graph").expect("preset");
    // Small submaps, so that these scans finish some and search closures against them.
    cfg.submap.nodes_per_submap = 15;
    let a = run_graph(cfg.clone(), &odom[..n], &scans[..n]).trajectory();
    let b = run_graph(cfg.clone(), &odom[..n], &scans[..n]).trajectory();
    assert_eq!(a, b);
    // The searches run on rayon's threads; one thread gives the same answer to the bit.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let (c, stats) = one.install(|| {
        let g = run_graph(cfg, &odom[..n], &scans[..n]);
        (g.trajectory(), g.stats())
    });
    assert_eq!(a, c);
    assert!(
        stats.closure_searches > 0,
        "the drive searched closures: {stats:?}"
    );
}

#[test]
fn searches_held_at_the_window_cap_are_counted() {
    let Drive { odom, scans, .. } = drive(2);
    let n = 500;
    let mut cfg = GraphConfig::preset("graph").expect("preset");
    cfg.submap.nodes_per_submap = 15;
    let lc = cfg.loop_closure.clone();
    // This short drive never travels far enough without a closure to reach the cap.
    let free = run_graph(cfg.clone(), &odom[..n], &scans[..n]).stats();
    assert!(free.closure_searches > 0, "{free:?}");
    assert!(
        free.widest_window >= lc.linear_window && free.widest_window < lc.max_linear_window,
        "{free:?}"
    );
    assert_eq!(free.searches_at_window_cap, 0, "{free:?}");
    // With the cap at the starting window, every search after some travel without a kept
    // closure is held there, and none is wider.
    cfg.loop_closure.max_linear_window = lc.linear_window;
    let held = run_graph(cfg, &odom[..n], &scans[..n]).stats();
    assert!(held.searches_at_window_cap > 0, "{held:?}");
    assert!(held.searches_at_window_cap <= held.closure_searches);
    assert_eq!(held.widest_window, lc.linear_window);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let Drive { odom, scans, .. } = drive(4);
    let mut g = GraphSlam::new(GraphConfig::default()).expect("config");
    g.process(odom[0], &scans[0], &Pose2::IDENTITY)
        .expect("first scan");
    let mut bad = scans[1].clone();
    bad.angle_increment = 0.0;
    assert!(g.process(odom[1], &bad, &Pose2::IDENTITY).is_err());
    let nan = Pose2::new(f64::NAN, 0.0, 0.0);
    assert!(g.process(nan, &scans[1], &Pose2::IDENTITY).is_err());
    assert!(g.process(odom[1], &scans[1], &nan).is_err());
    // A scan of another beam count and layout is a valid scan.
    let mut other = scans[1].clone();
    other.ranges.truncate(90);
    other.angle_min = -0.7;
    g.process(odom[1], &other, &Pose2::IDENTITY)
        .expect("layouts may change");
    // NaN readings are invalid beams and +inf is "no return" (REP 117).
    let mut odd = scans[2].clone();
    odd.ranges[3] = f32::NAN;
    odd.ranges[4] = f32::INFINITY;
    odd.ranges[5] = f32::NEG_INFINITY;
    g.process(odom[2], &odd, &Pose2::IDENTITY)
        .expect("legal readings");
    // A scan with no return at all is matched against nothing and mapped as free space.
    let mut empty = scans[3].clone();
    empty.ranges.iter_mut().for_each(|r| *r = f32::INFINITY);
    g.process(odom[3], &empty, &Pose2::IDENTITY)
        .expect("an all-free scan");
    assert_eq!(g.trajectory().len(), 4);
}

#[test]
fn an_implausible_odometry_reading_is_skipped_and_reported_never_mapped() {
    let Drive { odom, scans, .. } = drive(2);
    let n = 300;
    let cfg = GraphConfig::preset("graph").expect("preset");
    let clean = run_graph(cfg.clone(), &odom[..n], &scans[..n]);
    // One corrupt field: scan 150's odometry x a kilometre away.
    let mut bad = odom[..n].to_vec();
    bad[150].x += 1000.0;
    let g = run_graph(cfg.clone(), &bad, &scans[..n]);
    let r = g.input_report();
    assert_eq!(r.odometry_jumps_total, 1, "{r:?}");
    assert_eq!(r.odometry_jumps[0].scan_index, 150);
    assert_eq!(r.odometry_jumps[0].action, "skipped");
    let (m, c) = (g.map(), clean.map());
    assert!(
        m.width * m.height <= 2 * c.width * c.height,
        "the map grew to the jump"
    );
    let (t, tc) = (g.trajectory(), clean.trajectory());
    assert_eq!(t.len(), n);
    let worst = t
        .iter()
        .zip(&tc)
        .map(|(a, b)| (a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y))
        .fold(0.0, f64::max);
    assert!(
        worst < 0.2,
        "one skipped scan moved the trajectory {worst} m"
    );
    // With on_violation = error the scan is named.
    let mut strict = cfg;
    strict.odometry_bounds.on_violation = egm_core::slam::OnImplausible::Error;
    let mut g = GraphSlam::new(strict).expect("config");
    let mut err = None;
    for (i, (o, s)) in bad.iter().zip(&scans[..n]).enumerate() {
        if let Err(e) = g.process(*o, s, &Pose2::IDENTITY) {
            err = Some((i, e.to_string()));
            break;
        }
    }
    let (i, msg) = err.expect("an error");
    assert_eq!(i, 150);
    assert!(msg.contains("150"), "{msg}");
}

#[test]
fn bad_config_values_are_named_errors() {
    for (json, field) in [
        (r#"{"resolution": 0}"#, "resolution"),
        (r#"{"usable_range": -1}"#, "usable_range"),
        (
            r#"{"submap": {"nodes_per_submap": 0}}"#,
            "submap.nodes_per_submap",
        ),
        (
            r#"{"submap": {"hit_probability": 0.4}}"#,
            "submap.hit_probability",
        ),
        (
            r#"{"submap": {"miss_probability": 0.6}}"#,
            "submap.miss_probability",
        ),
        (
            r#"{"submap": {"min_probability": 0.9, "max_probability": 0.8}}"#,
            "submap.min_probability",
        ),
        (
            r#"{"correlative": {"turn_doubt_margin": -0.1}}"#,
            "correlative.turn_doubt_margin",
        ),
        (
            r#"{"submap": {"fill_tolerance": -0.01}}"#,
            "submap.fill_tolerance",
        ),
        (r#"{"submap": {"fill_max_gap": -1}}"#, "submap.fill_max_gap"),
        (
            r#"{"motion_filter": {"distance": -0.1}}"#,
            "motion_filter.distance",
        ),
        (
            r#"{"local_match": {"max_iterations": 0}}"#,
            "local_match.max_iterations",
        ),
        (
            r#"{"local_match": {"lateral_weight": -1}}"#,
            "local_match.lateral_weight",
        ),
        (
            r#"{"local_match": {"min_submap_nodes": 0}}"#,
            "local_match.min_submap_nodes",
        ),
        (
            r#"{"loop_closure": {"window_growth": -0.1}}"#,
            "loop_closure.window_growth",
        ),
        (
            r#"{"loop_closure": {"max_linear_window": 1}}"#,
            "loop_closure.max_linear_window",
        ),
        (r#"{"loop_closure": {"depth": 0}}"#, "loop_closure.depth"),
        (r#"{"loop_closure": {"depth": 40}}"#, "loop_closure.depth"),
        (
            r#"{"loop_closure": {"min_score": 1.5}}"#,
            "loop_closure.min_score",
        ),
        (
            r#"{"loop_closure": {"angular_window": 4}}"#,
            "loop_closure.angular_window",
        ),
        (
            r#"{"loop_closure": {"every_nth": 0}}"#,
            "loop_closure.every_nth",
        ),
        (
            r#"{"loop_closure": {"kernel": {"kind": "huber", "delta": -1}}}"#,
            "loop_closure.kernel",
        ),
        (
            r#"{"loop_closure": {"sigma_xy": 0}}"#,
            "loop_closure.sigma_xy",
        ),
        (
            r#"{"optimizer": {"every_n_nodes": 0}}"#,
            "optimizer.every_n_nodes",
        ),
        (
            r#"{"optimizer": {"intra_sigma_theta": -1}}"#,
            "optimizer.intra_sigma_theta",
        ),
        (r#"{"map_occupied_threshold": 2}"#, "map_occupied_threshold"),
        (r#"{"clear_from": -1}"#, "clear_from"),
    ] {
        let e = GraphConfig::from_json(json).expect_err(json);
        assert!(e.to_string().contains(field), "{json}: {e}");
    }
    assert!(GraphConfig::from_json(r#"{"loop_closure": {"kernel": {"kind": "tukey"}}}"#).is_err());
    assert!(GraphConfig::preset("egm").is_err());
    assert!(GraphConfig::is_preset("graph") && !GraphConfig::is_preset("gm"));
}

/// 60 m along a straight corridor 2.4 m wide whose ends lie beyond the laser's 20 m: the
/// scans say nothing about the motion along it, and the odometry (1 % long) is all there
/// is. The distance the graph reports driven along the corridor.
fn along_a_featureless_corridor(cfg: GraphConfig) -> (f64, f64) {
    use egm_core::synthetic::laser_scan;
    use rand::SeedableRng;
    let walls = [((-40.0, -1.2), (100.0, -1.2)), ((-40.0, 1.2), (100.0, 1.2))];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut odom, mut scans, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=1200 {
        let p = Pose2::new(0.05 * k as f64, 0.0, 0.0);
        truth.push(p);
        odom.push(Pose2::new(1.01 * p.x, 0.0, 0.0));
        scans.push(laser_scan(&walls, &p, k as f64 * 0.1, &mut rng));
    }
    let g = run_graph(cfg, &odom, &scans);
    let est = g.trajectory();
    let driven = est.last().expect("poses").pose.x - est[0].pose.x;
    (driven, truth.last().expect("poses").x)
}

#[test]
fn a_featureless_corridor_is_not_shrunk_by_the_submaps_beam_pattern() {
    let cfg = GraphConfig::preset("graph").expect("preset");
    let odometry = |truly: f64| 1.01 * truly;
    // With nothing along the corridor to match, the distance should be the odometry's
    // (60.6 m), give or take what the prior lets the scans move (measured: 59.3 m).
    let (driven, truly) = along_a_featureless_corridor(cfg.clone());
    assert!(
        driven > 0.97 * odometry(truly),
        "{driven:.2} m driven, odometry {:.2} m",
        odometry(truly)
    );
    // Drawn as separate hits, the glancing walls pull every scan back towards the last
    // node, and the corridor comes out short (measured: 53.6 m).
    let mut bare = cfg;
    bare.submap.fill_tolerance = 0.0;
    let (short, _) = along_a_featureless_corridor(bare);
    assert!(
        short < 0.93 * odometry(truly),
        "{short:.2} m without the fill, odometry {:.2} m",
        odometry(truly)
    );
}

/// The drive with its odometry's heading jumping by `jump` rad at scan `at` (a gyro glitch:
/// every later odometry pose turned about the pose there; the robot did not turn).
fn heading_glitch(odom: &[Pose2], at: usize, jump: f64) -> Vec<Pose2> {
    let pivot = odom[at];
    let turn = pivot
        .compose(&Pose2::new(0.0, 0.0, jump))
        .compose(&pivot.inverse());
    odom.iter()
        .enumerate()
        .map(|(i, o)| if i < at { *o } else { turn.compose(o) })
        .collect()
}

fn graph_ate(
    cfg: GraphConfig,
    truth: &[Pose2],
    odom: &[Pose2],
    scans: &[egm_core::LaserScan],
) -> (f64, usize) {
    let g = run_graph(cfg, odom, scans);
    // The trajectory carries the scans' stamps (some scans may have been left out).
    let est = g.trajectory();
    let gt: Vec<StampedPose> = truth
        .iter()
        .zip(&est)
        .map(|(t, e)| StampedPose {
            stamp: e.stamp,
            pose: *t,
        })
        .collect();
    let ate = absolute_trajectory_error(&est, &gt, 1e-3)
        .expect("ate")
        .rmse;
    (ate, g.stats().odometry_turns_overruled)
}

#[test]
fn an_odometry_heading_glitch_is_overruled_by_the_scan_and_a_real_turn_is_not() {
    let Drive { truth, odom, scans } = drive(1);
    let cfg = GraphConfig::preset("graph").expect("preset");
    let (clean, none) = graph_ate(cfg.clone(), &truth, &odom, &scans);
    assert_eq!(none, 0, "the clean drive turns 0.1 rad per scan at most");
    // Halfway along the first long side the odometry turns 1.2 rad in one scan.
    let glitched = heading_glitch(&odom, 120, 1.2);
    let (ate, overruled) = graph_ate(cfg.clone(), &truth, &glitched, &scans);
    assert!(
        overruled == 1 && ate < clean + 0.02,
        "glitch: ATE {ate:.3} m (clean {clean:.3} m), {overruled} overruled"
    );
    // Without the doubt the window misses the robot's heading, and the map turns.
    let mut trusting = cfg.clone();
    trusting.correlative.turn_doubt_margin = None;
    let (bent, _) = graph_ate(trusting, &truth, &glitched, &scans);
    assert!(
        bent > 5.0 * ate.max(0.02),
        "without the doubt: ATE {bent:.3} m"
    );
    // A real turn of the same size between two scans (the scans during a turn in place
    // lost) is the odometry's to keep.
    let k = (1..truth.len())
        .find(|&k| (truth[k].theta - truth[k - 1].theta).abs() > 0.05)
        .expect("the drive turns");
    let keep: Vec<usize> = (0..truth.len())
        .filter(|&i| i <= k || i >= k + 12)
        .collect();
    let pick = |v: &[Pose2]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let scans_kept: Vec<_> = keep.iter().map(|&i| scans[i].clone()).collect();
    let step = egm_core::geometry::normalize_angle(truth[k + 12].theta - truth[k].theta);
    assert!(
        step.abs() > cfg.correlative.angular_window,
        "a {step:.2} rad step"
    );
    let (ate, overruled) = graph_ate(cfg, &pick(&truth), &pick(&odom), &scans_kept);
    assert!(
        overruled == 0 && ate < clean + 0.02,
        "real turn: ATE {ate:.3} m (clean {clean:.3} m), {overruled} overruled"
    );
}
