//! Criterion benchmarks of the graph back end on the built-in synthetic world: one local
//! scan-to-submap match (and the correlative search before it), one loop-closure search
//! (branch and bound), one optimisation of a whole drive's pose graph. (Whole logs: `egm slam --preset graph`, see docs.)

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use egm_core::graph::{correlative_match, match_scan, optimize_consistent, GraphConfig, GraphSlam};
use egm_core::grid::{CellModel, ProbabilityGrid};
use egm_core::matching::{search, voxel_filter, MaxGridStack, PreparedScan, SearchWindow};
use egm_core::synthetic::{drive, Drive};
use egm_core::Pose2;

/// A submap grid from the first `n` scans of the drive at their true poses.
fn submap(d: &Drive, n: usize) -> ProbabilityGrid {
    let mut g = ProbabilityGrid::new(0.05, CellModel::default());
    for (p, s) in d.truth.iter().zip(&d.scans).take(n) {
        let ps = PreparedScan::new(s, &Pose2::IDENTITY, 30.0, 0.05, 0, 5.0);
        let ends: Vec<(f64, f64)> = ps
            .rays
            .iter()
            .map(|q| p.transform_point(q.0, q.1))
            .collect();
        g.insert(
            p.transform_point(ps.origin.0, ps.origin.1),
            &ends,
            &ps.ray_hit,
            0.0,
        );
    }
    g
}

fn points(d: &Drive, k: usize, voxel: f64) -> Vec<(f64, f64)> {
    let ps = PreparedScan::new(&d.scans[k], &Pose2::IDENTITY, 30.0, 0.05, 0, 5.0);
    voxel_filter(&ps.hits, voxel)
}

fn local_match(c: &mut Criterion) {
    let d = drive(1);
    let grid = submap(&d, 300);
    let pts = points(&d, 310, 0.025);
    let guess = d.truth[310].compose(&Pose2::new(0.03, -0.02, 0.01));
    let cfg = GraphConfig::default().local_match;
    c.bench_function("graph/local_match_180_beams", |b| {
        b.iter(|| match_scan(&grid, &pts, guess, guess, &cfg))
    });
    // The exhaustive search every scan runs before that refinement (default window).
    let cc = GraphConfig::default().correlative;
    let mut g = c.benchmark_group("graph");
    g.sample_size(20);
    g.bench_function("correlative_search_180_beams_0.1m_20deg", |b| {
        b.iter(|| correlative_match(&grid, &pts, guess, &cc))
    });
    g.finish();
}

fn loop_closure_search(c: &mut Criterion) {
    let d = drive(1);
    let grid = submap(&d, 300);
    let lc = GraphConfig::default().loop_closure;
    let pts = points(&d, 1200, lc.voxel_size);
    // A scan of the second lap, its estimate 1 m and 0.2 rad off.
    let guess = d.truth[1200].compose(&Pose2::new(0.8, -0.6, 0.2));
    let window = SearchWindow {
        linear: lc.linear_window,
        angular: lc.angular_window,
    };
    let mut g = c.benchmark_group("graph");
    g.sample_size(20);
    g.bench_function("max_grid_stack_depth_7", |b| {
        b.iter(|| MaxGridStack::new(&grid, lc.depth))
    });
    let stack = MaxGridStack::new(&grid, lc.depth);
    g.bench_function("loop_closure_search_5m_30deg", |b| {
        b.iter(|| search(&stack, &pts, guess, window, lc.min_score))
    });
    g.finish();
}

fn optimisation(c: &mut Criterion) {
    let d = drive(1);
    let mut cfg = GraphConfig::preset("graph").expect("preset");
    // Keep the graph unoptimised while it is built; the benchmark optimises it once.
    // (the most the validation accepts; the drive has far fewer nodes).
    cfg.optimizer.every_n_nodes = 1_000_000;
    let mut slam = GraphSlam::new(cfg.clone()).expect("config");
    for (o, s) in d.odom.iter().zip(&d.scans) {
        slam.process(*o, s, &Pose2::IDENTITY).expect("process");
    }
    let graph = slam.pose_graph().clone();
    let mut g = c.benchmark_group("graph");
    g.sample_size(10);
    g.bench_function(
        format!(
            "optimise_{}_poses_{}_edges",
            graph.poses.len(),
            graph.edges.len()
        ),
        |b| {
            b.iter_batched(
                || graph.clone(),
                |mut gr| {
                    optimize_consistent(
                        &mut gr,
                        cfg.optimizer.max_iterations,
                        cfg.loop_closure.reject_distance,
                        cfg.optimizer.rejection_rounds,
                    )
                    .expect("optimise")
                },
                BatchSize::LargeInput,
            )
        },
    );
    g.finish();
}

criterion_group!(benches, local_match, loop_closure_search, optimisation);
criterion_main!(benches);
