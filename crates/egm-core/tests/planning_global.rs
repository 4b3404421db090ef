//! Global planning on costmaps of random rooms: never through inflated obstacles (a start
//! inside the inscribed margin leaves it first), A* and Dijkstra agree on the optimal cost,
//! clear errors, replanning when the path gets blocked.

mod nav_world;

use egm_core::planning::*;
use egm_core::Pose2;
use nav_world::*;
use proptest::prelude::*;

fn costmap(boxes: &[(f64, f64, f64, f64)]) -> Costmap {
    Costmap::from_map(&room(8.0, 6.0, boxes), CostmapConfig::default()).expect("costmap")
}

fn box_strategy() -> impl Strategy<Value = Vec<(f64, f64, f64, f64)>> {
    prop::collection::vec((0.5f64..7.0, 0.5f64..5.0, 0.2f64..1.5, 0.2f64..1.5), 0..8).prop_map(
        |v| {
            v.into_iter()
                .map(|(x, y, w, h)| (x, y, x + w, y + h))
                .collect()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn paths_avoid_inflated_obstacles_and_both_algorithms_agree(
        boxes in box_strategy(),
        s in (0.3f64..7.7, 0.3f64..5.7),
        g in (0.3f64..7.7, 0.3f64..5.7),
    ) {
        let cm = costmap(&boxes);
        let start = Pose2::new(s.0, s.1, 0.0);
        let goal = Pose2::new(g.0, g.1, 0.0);
        let a = plan(&cm, &start, &goal, PlannerAlgorithm::Astar);
        let d = plan(&cm, &start, &goal, PlannerAlgorithm::Dijkstra);
        match (a, d) {
            (Ok(a), Ok(d)) => {
                for path in [&a.poses, &d.poses] {
                    // A start inside the inscribed margin (not on an obstacle) escapes it
                    // within `start_escape` (0.15 m); after that, never inscribed again.
                    let escape = path
                        .iter()
                        .take_while(|p| cm.cost_at(p.x, p.y) == Some(INSCRIBED_INFLATED_OBSTACLE))
                        .count();
                    for p in &path[..escape] {
                        prop_assert!((p.x - start.x).hypot(p.y - start.y) <= 0.15 + 0.05, "escape pose {:?} far from the start", p);
                    }
                    for p in &path[escape..] {
                        let c = cm.cost_at(p.x, p.y).expect("on the map");
                        prop_assert!(c < INSCRIBED_INFLATED_OBSTACLE, "pose {:?} has cost {}", p, c);
                    }
                }
                prop_assert!((a.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0), "A* {} vs Dijkstra {}", a.cost, d.cost);
                prop_assert!(a.expanded <= d.expanded, "A* expands no more cells ({} vs {})", a.expanded, d.expanded);
                prop_assert!(!path_blocked(&cm, &a.poses));
                // Consecutive poses are neighbouring cells.
                for w in a.poses.windows(2) {
                    prop_assert!((w[1].x - w[0].x).hypot(w[1].y - w[0].y) <= 0.05 * 1.5 + 1e-9 + 0.05);
                }
            }
            (Err(ea), Err(ed)) => {
                // Same verdict, and a message that says which end is the problem.
                let (ma, md) = (ea.to_string(), ed.to_string());
                prop_assert!(ma.contains("start") || ma.contains("goal"), "{}", ma);
                prop_assert_eq!(ma, md);
            }
            (a, d) => prop_assert!(false, "A* {:?} but Dijkstra {:?}", a.map(|p| p.cost), d.map(|p| p.cost)),
        }
    }
}

#[test]
fn unreachable_goal_is_a_clear_error() {
    // A closed box (walls 0.2 m thick) around (5, 3).
    let cm = costmap(&[
        (3.8, 1.8, 6.2, 2.0),
        (3.8, 4.0, 6.2, 4.2),
        (3.8, 1.8, 4.0, 4.2),
        (6.0, 1.8, 6.2, 4.2),
    ]);
    let e = plan(
        &cm,
        &Pose2::new(1.0, 1.0, 0.0),
        &Pose2::new(5.0, 3.0, 0.0),
        PlannerAlgorithm::Astar,
    )
    .expect_err("enclosed");
    assert!(e.to_string().contains("unreachable"), "{e}");
    let e = plan(
        &cm,
        &Pose2::new(1.0, 1.0, 0.0),
        &Pose2::new(3.9, 3.0, 0.0),
        PlannerAlgorithm::Dijkstra,
    )
    .expect_err("in the wall");
    assert!(
        e.to_string().contains("goal") && e.to_string().contains("lethal"),
        "{e}"
    );
    let e = plan(
        &cm,
        &Pose2::new(f64::NAN, 1.0, 0.0),
        &Pose2::new(1.0, 3.0, 0.0),
        PlannerAlgorithm::Astar,
    )
    .expect_err("nan");
    assert!(e.to_string().contains("start"), "{e}");
}

#[test]
fn replans_around_an_obstacle_that_blocks_the_path() {
    let mut cm = costmap(&[]);
    let start = Pose2::new(1.0, 3.0, 0.0);
    let goal = Pose2::new(7.0, 3.0, 0.0);
    let mut planner = GlobalPlanner::new(GlobalPlannerConfig::default()).expect("planner");
    let first = planner.plan(&cm, &start, &goal).expect("plan");
    assert!(
        first.poses.iter().all(|p| (p.y - 3.0).abs() < 0.06),
        "straight line first"
    );
    assert!(!path_blocked(&cm, &first.poses));
    // A person stands on the path: a disc of scan points at (4, 3).
    let person: Vec<(f64, f64)> = (0..24)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 24.0;
            (4.0 + 0.2 * a.cos(), 3.0 + 0.2 * a.sin())
        })
        .collect();
    cm.mark_points(&person);
    assert!(path_blocked(&cm, &first.poses));
    let idx = first_blocked(&cm, &first.poses, 0).expect("blocked index");
    assert!(
        first.poses[idx].x > 3.0 && first.poses[idx].x < 4.0,
        "blocked just before the person"
    );
    let second = planner.plan(&cm, &start, &goal).expect("replan");
    assert!(!path_blocked(&cm, &second.poses));
    let min_d = second
        .poses
        .iter()
        .map(|p| (p.x - 4.0).hypot(p.y - 3.0))
        .fold(f64::INFINITY, f64::min);
    assert!(
        min_d > 0.2 + 0.3,
        "passes the person with clearance: {min_d:.2} m"
    );
    assert!(second.length() > first.length());
    // Once the person is gone, the straight line is free again.
    cm.clear_obstacles();
    assert!(!path_blocked(&cm, &first.poses));
}

#[test]
fn dijkstra_and_astar_match_on_a_cluttered_room() {
    let cm = costmap(&[
        (2.0, 0.1, 2.3, 4.5),
        (4.5, 1.5, 4.8, 5.9),
        (6.0, 0.8, 7.0, 1.4),
    ]);
    let s = Pose2::new(0.8, 0.8, 0.0);
    let g = Pose2::new(7.2, 5.0, 1.57);
    let a = plan(&cm, &s, &g, PlannerAlgorithm::Astar).expect("astar");
    let d = plan(&cm, &s, &g, PlannerAlgorithm::Dijkstra).expect("dijkstra");
    assert!(
        (a.cost - d.cost).abs() < 1e-6 * d.cost,
        "{} {}",
        a.cost,
        d.cost
    );
    assert!(
        a.expanded < d.expanded,
        "A* is guided: {} vs {}",
        a.expanded,
        d.expanded
    );
    // The serpentine room forces a path much longer than the straight line.
    assert!(a.length() > 1.3 * (g.x - s.x).hypot(g.y - s.y));
}
