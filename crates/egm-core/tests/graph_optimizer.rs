//! The pose-graph optimiser on a synthetic loop whose truth is known: drifting odometry,
//! true loop closures and one planted false closure.

use egm_core::graph::{optimize_consistent, Edge, EdgeKind, PoseGraph, RobustKernel};
use egm_core::Pose2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two laps around a 10 m × 6 m rectangle, a pose every 0.25 m.
fn truth() -> Vec<Pose2> {
    let corners: [(f64, f64); 5] = [(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0), (0.0, 0.0)];
    let mut out = Vec::new();
    for _lap in 0..2 {
        for w in corners.windows(2) {
            let (a, b) = (w[0], w[1]);
            let heading = f64::atan2(b.1 - a.1, b.0 - a.0);
            let steps = ((b.0 - a.0).hypot(b.1 - a.1) / 0.25) as usize;
            for k in 0..steps {
                let f = k as f64 / steps as f64;
                out.push(Pose2::new(
                    a.0 + f * (b.0 - a.0),
                    a.1 + f * (b.1 - a.1),
                    heading,
                ));
            }
        }
    }
    out
}

struct Problem {
    graph: PoseGraph,
    truth: Vec<Pose2>,
    false_edge: usize,
    closures: Vec<usize>,
}

fn problem(seed: u64, kernel: RobustKernel) -> Problem {
    let truth = truth();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut graph = PoseGraph::default();
    // Initial guess: odometry with a heading bias (the drift the closures must undo).
    let mut pose = truth[0];
    graph.add_pose(pose);
    for w in truth.windows(2) {
        let d = w[1].relative_to(&w[0]);
        let noisy = Pose2::new(
            d.x * (1.0 + 0.02 * rng.gen_range(-1.0..1.0)),
            d.y + 0.005 * rng.gen_range(-1.0..1.0),
            d.theta + 0.004 + 0.002 * rng.gen_range(-1.0..1.0),
        );
        pose = pose.compose(&noisy);
        let b = graph.add_pose(pose);
        graph.add_edge(Edge::new(
            b - 1,
            b,
            noisy,
            0.02,
            0.01,
            EdgeKind::Consecutive,
        ));
    }
    let n = truth.len();
    let lap = n / 2;
    // Every tenth pose of the second lap sees the same place of the first lap.
    let mut closures = Vec::new();
    for i in (0..lap).step_by(10) {
        let j = i + lap;
        let z = truth[j].relative_to(&truth[i]);
        let z = Pose2::new(
            z.x + 0.01 * rng.gen_range(-1.0..1.0),
            z.y + 0.01 * rng.gen_range(-1.0..1.0),
            z.theta + 0.005 * rng.gen_range(-1.0..1.0),
        );
        let mut e = Edge::new(i, j, z, 0.02, 0.01, EdgeKind::LoopClosure);
        e.kernel = kernel;
        closures.push(graph.add_edge(e));
    }
    // A false closure: a corner of the first lap "matched" 1.5 m away from where it is
    // (like a corridor that looks like another one).
    let (i, j) = (lap / 4, lap + lap / 2);
    let wrong = Pose2::new(1.5, 0.3, 0.4);
    let mut e = Edge::new(i, j, wrong, 0.02, 0.01, EdgeKind::LoopClosure);
    e.kernel = kernel;
    let false_edge = graph.add_edge(e);
    Problem {
        graph,
        truth,
        false_edge,
        closures,
    }
}

fn max_error(graph: &PoseGraph, truth: &[Pose2]) -> f64 {
    graph
        .poses
        .iter()
        .zip(truth)
        .map(|(p, t)| (p.x - t.x).hypot(p.y - t.y))
        .fold(0.0, f64::max)
}

#[test]
fn the_loop_closes_and_the_planted_false_closure_is_rejected() {
    for seed in 1..=3 {
        let Problem {
            mut graph,
            truth,
            false_edge,
            closures,
        } = problem(seed, RobustKernel::Huber { delta: 2.0 });
        // The same graph without the false closure: what the optimum should be.
        let mut clean = graph.clone();
        clean.edges[false_edge].active = false;
        optimize_consistent(&mut clean, 30, f64::INFINITY, 0).expect("optimise");
        let before = max_error(&graph, &truth);
        let report = optimize_consistent(&mut graph, 30, 6.0, 3).expect("optimise");
        let after = max_error(&graph, &truth);
        assert!(
            before > 1.0,
            "seed {seed}: the odometry should drift ({before:.2} m)"
        );
        assert!(
            after < before / 10.0 && after < 0.3,
            "seed {seed}: max error {after:.3} m (was {before:.2})"
        );
        let bend = max_error(&graph, &clean.poses);
        assert!(
            bend < 0.01,
            "seed {seed}: the false closure moved the map {bend:.4} m"
        );
        assert!(report.final_cost < report.initial_cost);
        assert!(
            !graph.edges[false_edge].active,
            "seed {seed}: the false closure must be switched off"
        );
        assert_eq!(report.rejected, vec![false_edge], "seed {seed}: only it");
        assert!(closures.iter().all(|&k| graph.edges[k].active));
    }
}

#[test]
fn without_the_robust_kernel_and_the_check_the_false_closure_bends_the_map() {
    let robust = {
        let mut p = problem(1, RobustKernel::Huber { delta: 2.0 });
        optimize_consistent(&mut p.graph, 30, 6.0, 3).expect("optimise");
        max_error(&p.graph, &p.truth)
    };
    let mut p = problem(1, RobustKernel::None);
    optimize_consistent(&mut p.graph, 30, f64::INFINITY, 0).expect("optimise");
    let plain = max_error(&p.graph, &p.truth);
    assert!(
        plain > 3.0 * robust && plain > 0.2,
        "plain least squares {plain:.3} m vs robust {robust:.3} m"
    );
}

#[test]
fn a_graph_without_edges_or_with_one_pose_is_left_alone() {
    let mut g = PoseGraph::default();
    g.add_pose(Pose2::new(1.0, 2.0, 0.3));
    let r = optimize_consistent(&mut g, 10, 6.0, 3).expect("optimise");
    assert_eq!(r.iterations, 0);
    assert_eq!(g.poses[0], Pose2::new(1.0, 2.0, 0.3));
}
