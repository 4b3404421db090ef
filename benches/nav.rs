//! Criterion benchmarks of navigation: one AMCL update (500 particles), A* and Dijkstra on a
//! 400 × 400 costmap, one obstacle-layer update (re-inflation included), one DWA step, one
//! whole navigator period (costmap update, path check, DWA, goal policy).
use criterion::{criterion_group, criterion_main, Criterion};
use egm_core::grid::OccupancyMap;
use egm_core::localization::{Amcl, AmclConfig};
use egm_core::planning::{
    Costmap, CostmapConfig, Dwa, DwaConfig, GlobalPlanner, GlobalPlannerConfig, NavScans,
    Navigator, NavigatorConfig, PlannerAlgorithm,
};
use egm_core::{LaserScan, Pose2};
use std::hint::black_box;

const RES: f64 = 0.05;

/// A 20 × 20 m (400 × 400 cells) office: walls, a row of desks, a few pillars.
fn office() -> OccupancyMap {
    let n = 400;
    let mut m = OccupancyMap::new(n, n, RES, Pose2::IDENTITY).expect("map");
    for r in 0..n {
        for c in 0..n {
            let (x, y) = m.cell_to_world(c, r);
            let wall = x < 0.1 || y < 0.1 || x > 19.9 || y > 19.9;
            let inner = (x - 10.0).abs() < 0.05 && !(8.0..12.0).contains(&y);
            let desks = (1..5).any(|k| {
                let cx = 4.0 * k as f64 - 1.0;
                (x - cx).abs() < 0.8 && (y - 5.0).abs() < 0.4
            });
            let pillar = [(5.0, 15.0), (15.0, 15.0), (15.0, 5.0)]
                .iter()
                .any(|&(px, py)| (x - px).hypot(y - py) < 0.3);
            m.data[r * n + c] = if wall || inner || desks || pillar {
                1.0
            } else {
                0.0
            };
        }
    }
    m
}

/// A 360-beam scan from `p` by ray marching.
fn cast(m: &OccupancyMap, p: &Pose2) -> LaserScan {
    let beams = 360;
    let inc = std::f64::consts::TAU / beams as f64;
    let ranges = (0..beams)
        .map(|i| {
            let a = p.theta - std::f64::consts::PI + inc * i as f64;
            let mut t = 0.0;
            while t < 10.0 {
                match m.world_to_cell(p.x + t * a.cos(), p.y + t * a.sin()) {
                    Some((c, r)) if m.get(c, r) < 0.65 => t += RES / 4.0,
                    Some(_) => return t as f32,
                    None => return f32::INFINITY,
                }
            }
            f32::INFINITY
        })
        .collect();
    LaserScan {
        stamp: 0.0,
        angle_min: -std::f32::consts::PI,
        angle_increment: inc as f32,
        range_min: 0.05,
        range_max: 10.0,
        ranges,
    }
}

fn bench(c: &mut Criterion) {
    let map = office();
    let truth = Pose2::new(3.0, 3.0, 0.3);
    let scan = cast(&map, &truth);

    // One filter update (motion + 30-beam likelihood field + KLD resampling) at 500 particles.
    let cfg = AmclConfig {
        min_particles: 500,
        max_particles: 500,
        resample_interval: 1,
        ..Default::default()
    };
    let mut amcl = Amcl::new(&map, cfg).expect("amcl");
    amcl.set_initial_pose(
        truth,
        [[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.02]],
    )
    .expect("pose");
    amcl.update(Pose2::IDENTITY, &scan).expect("first");
    let mut k = 0u64;
    c.bench_function("amcl_update_500_particles", |b| {
        b.iter(|| {
            // Alternate two odometry poses 0.25 m apart so every call runs the filter.
            k += 1;
            let odom = Pose2::new(if k.is_multiple_of(2) { 0.0 } else { 0.25 }, 0.0, 0.0);
            black_box(amcl.update(odom, &scan).expect("update"))
        })
    });
    c.bench_function("amcl_build_likelihood_field_400x400", |b| {
        b.iter(|| {
            black_box(
                Amcl::new(
                    &map,
                    AmclConfig {
                        max_particles: 100,
                        ..Default::default()
                    },
                )
                .expect("amcl"),
            )
        })
    });

    let mut cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let (s, g) = (Pose2::new(1.0, 1.0, 0.0), Pose2::new(18.5, 18.5, 0.0));
    for (name, algorithm) in [
        ("astar_400x400", PlannerAlgorithm::Astar),
        ("dijkstra_400x400", PlannerAlgorithm::Dijkstra),
    ] {
        let mut planner = GlobalPlanner::new(GlobalPlannerConfig {
            algorithm,
            ..Default::default()
        })
        .expect("planner");
        let p = planner.plan(&cm, &s, &g).expect("plan");
        println!(
            "{name}: path {:.2} m, {} cells expanded",
            p.length(),
            p.expanded
        );
        c.bench_function(name, |b| {
            b.iter(|| black_box(planner.plan(&cm, &s, &g).expect("plan")))
        });
    }

    // The same scan placed at two poses 0.3 m apart in turn, so every update clears and
    // marks cells and re-inflates around them.
    let shifted = Pose2::new(truth.x + 0.3, truth.y, truth.theta);
    let mut flip = false;
    c.bench_function("costmap_scan_update_400x400", |b| {
        b.iter(|| {
            flip = !flip;
            let at = if flip { &shifted } else { &truth };
            cm.update_obstacles(black_box(&scan), at, &Pose2::IDENTITY)
                .expect("update")
        })
    });
    cm.update_obstacles(&scan, &truth, &Pose2::IDENTITY)
        .expect("update");

    let path = GlobalPlanner::new(GlobalPlannerConfig::default())
        .expect("planner")
        .plan(&cm, &truth, &g)
        .expect("plan")
        .poses;
    let pts: Vec<(f64, f64)> = (0..scan.len())
        .filter(|&i| scan.is_hit(scan.ranges[i]))
        .map(|i| {
            let a = truth.theta + scan.angle(i) as f64;
            let r = scan.ranges[i] as f64;
            (truth.x + r * a.cos(), truth.y + r * a.sin())
        })
        .collect();
    let mut dwa = Dwa::new(DwaConfig::default()).expect("dwa");
    let cmd = dwa
        .step(&cm, &truth, (0.3, 0.0), &path, &pts)
        .expect("step");
    println!("dwa_step: {} samples, {} valid", cmd.samples, cmd.valid);
    c.bench_function("dwa_step", |b| {
        b.iter(|| {
            black_box(
                dwa.step(&cm, &truth, (0.3, 0.0), &path, &pts)
                    .expect("step"),
            )
        })
    });

    // One navigator period on the same map and scan, the goal across the office: after
    // the first plan it checks the path, runs DWA and the goal policy; every replan_period
    // (3 s of the navigator's clock, 30 periods at 10 Hz) it plans again.
    let mut nav = Navigator::new(&map, NavigatorConfig::default()).expect("navigator");
    nav.set_goal(g.x, g.y).expect("goal");
    let mut now = 0.0;
    c.bench_function("navigator_step_400x400", |b| {
        b.iter(|| {
            now += 0.1;
            black_box(
                nav.step(
                    &truth,
                    Some(&truth),
                    (0.3, 0.0),
                    &NavScans::main(&scan),
                    now,
                )
                .expect("step"),
            )
        })
    });
    let cpu = nav.cpu();
    println!(
        "navigator_step: cpu costmap {:.3} s, planning {:.3} s, control {:.3} s; {} plans",
        cpu.costmap,
        cpu.planning,
        cpu.control,
        nav.stats().replans
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
