//! The Navigator's branches in closed loop with a simulated unicycle and ray-cast scans:
//! replanning when the path is blocked, waiting at an occupied goal, the recovery
//! behaviours up to giving the goal up, and the stuck-near-goal rule.

mod nav_world;

use egm_core::planning::*;
use egm_core::{LaserScan, Pose2};
use nav_world::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The mission's settings for its 0.27 m base (`Mission._navigator`): the costmap's
/// inscribed radius r + 0.03, DWA's raw-scan margin r + 0.03 (footprint r + 0.01), the
/// base's acceleration limits, turning onto the path on the spot.
fn config() -> NavigatorConfig {
    let r = 0.27;
    let mut cfg = NavigatorConfig::default();
    cfg.costmap.robot_radius = r + 0.03;
    cfg.costmap.inflation_radius = r + 0.28;
    cfg.costmap.obstacle_range = 4.0;
    cfg.costmap.raytrace_range = 5.0;
    let d = &mut cfg.dwa;
    d.max_vel_x = 0.5;
    d.acc_lim_x = 1.0;
    d.acc_lim_theta = 2.0;
    d.sim_period = PERIOD;
    d.xy_goal_tolerance = 0.15;
    d.yaw_goal_tolerance = std::f64::consts::PI; // waypoints have no heading
    d.robot_radius = r + 0.03;
    d.footprint_radius = r + 0.01;
    d.rotate_to_path = Some(std::f64::consts::FRAC_PI_4);
    cfg.recovery.progress_timeout = 8.0;
    cfg.recovery.footprint_radius = r + 0.02;
    cfg
}

#[test]
fn a_person_stepping_onto_the_path_makes_it_replan() {
    // Only the blocked path may replan: no periodic replanning.
    let cfg = NavigatorConfig {
        replan_period: 1000.0,
        ..config()
    };
    let run = |with_person: bool| {
        let mut s = NavLoop::new(
            room(8.0, 6.0, &[]),
            Pose2::new(1.0, 3.0, 0.0),
            cfg.clone(),
            5,
        );
        s.nav.set_goal(7.0, 3.0).expect("goal");
        let person = Disc {
            x: 4.0,
            y: 3.0,
            r: 0.25,
        };
        let mut min_gap = f64::INFINITY;
        for k in 0..1200 {
            // The person steps onto the straight path after 2 s.
            let discs: Vec<Disc> = (with_person && k >= 40)
                .then_some(person)
                .into_iter()
                .collect();
            let cmd = s.step(&discs);
            if !discs.is_empty() {
                min_gap = min_gap.min(s.gap(&person));
            }
            if cmd.status.is_final() {
                return (cmd.status, s.nav.stats().replans, min_gap);
            }
        }
        (NavStatus::Moving, s.nav.stats().replans, min_gap)
    };
    let (status, replans, _) = run(false);
    assert_eq!(status, NavStatus::GoalReached);
    assert_eq!(replans, 1, "one plan when nothing is in the way");
    let (status, replans, min_gap) = run(true);
    assert_eq!(status, NavStatus::GoalReached);
    assert!(
        replans >= 2,
        "the blocked path was replanned ({replans} plans)"
    );
    assert!(min_gap > 0.27, "no contact: {min_gap:.3} m");
}

#[test]
fn waits_at_an_occupied_goal_then_reaches_it_when_the_person_leaves() {
    // The goal near the end of a dead-end corridor (1.4 m wide): with a person standing on
    // it, the only free edge lies on the robot's side, 0.5 m out.
    let mut s = NavLoop::new(room(8.0, 1.6, &[]), Pose2::new(1.0, 0.8, 0.0), config(), 5);
    let goal = (7.45, 0.8);
    s.nav.set_goal(goal.0, goal.1).expect("goal");
    let person = Disc {
        x: goal.0,
        y: goal.1,
        r: 0.2,
    };
    let mut waited = 0;
    let mut final_status = None;
    let mut closest_while_there = f64::INFINITY;
    for k in 0..1600 {
        let present = k < 500; // 25 s on the goal, then gone
        let discs: Vec<Disc> = present.then_some(person).into_iter().collect();
        let cmd = s.step(&discs);
        if present {
            closest_while_there = closest_while_there.min(s.gap(&person));
            if cmd.status == NavStatus::Waiting {
                waited += 1;
                assert_eq!((cmd.v, cmd.w), (0.0, 0.0), "waits standing");
                let end = *s.nav.path().last().expect("a path to the edge");
                assert!(
                    (end.x - goal.0).hypot(end.y - goal.1) > 0.3,
                    "the path ends at the free edge: {end:?}"
                );
            }
        }
        if cmd.status.is_final() {
            final_status = Some(cmd.status);
            break;
        }
    }
    assert!(waited > 100, "waited at the edge ({waited} periods)");
    assert!(closest_while_there > 0.2, "{closest_while_there:.3} m");
    assert_eq!(final_status, Some(NavStatus::GoalReached));
    let d = (s.robot.pose.x - goal.0).hypot(s.robot.pose.y - goal.1);
    assert!(d <= 0.16, "reached the goal itself once free: {d:.3} m");
    assert!(
        !s.statuses
            .iter()
            .any(|st| matches!(st, NavStatus::Recovering(_))),
        "waiting is no fault: no recovery"
    );
}

/// A scan whose every beam returns at `r` (m): a ring of obstacles round the robot.
fn ring(r: f32) -> LaserScan {
    LaserScan {
        stamp: 0.0,
        angle_min: -std::f32::consts::PI,
        angle_increment: std::f32::consts::PI / 180.0,
        range_min: 0.05,
        range_max: 25.0,
        ranges: vec![r; 360],
    }
}

#[test]
fn boxed_in_it_runs_the_recoveries_then_gives_the_goal_up() {
    let mut s = NavLoop::new(room(8.0, 6.0, &[]), Pose2::new(3.0, 3.0, 0.0), config(), 5);
    s.nav.set_goal(6.0, 3.0).expect("goal");
    // A ring 0.27 m round the robot: inside DWA's margin, every trajectory refused; the
    // ring's cells are lethal, so no plan leaves it.
    let cage = ring(0.27);
    let mut last = None;
    for _ in 0..2000 {
        let cmd = s.step_scan(&cage);
        if cmd.status.is_final() {
            last = Some(cmd.status);
            break;
        }
    }
    assert_eq!(last, Some(NavStatus::Exhausted));
    // Clearing the costmap and backing up (the ring is behind it too) finish at once; the
    // rotation drives. All three count.
    assert!(s
        .statuses
        .contains(&NavStatus::Recovering(RecoveryBehavior::Rotate)));
    assert_eq!(s.nav.stats().recoveries, 3, "{:?}", s.nav.stats());
    assert_eq!(s.nav.stats().replans, 0, "no plan leaves the ring");
    // Over: zero commands until a new goal.
    let cmd = s.step_scan(&cage);
    assert_eq!((cmd.v, cmd.w, cmd.status), (0.0, 0.0, NavStatus::Exhausted));
    s.nav.set_goal(6.0, 3.0).expect("goal");
    assert!(!s.step_scan(&cage).status.is_final());
}

#[test]
fn stuck_within_the_margin_of_the_goal_counts_as_reached() {
    // The same cage, 0.15 m from the goal (inside goal_tolerance − goal_margin = 0.2): the
    // first recovery command means "as near as it gets", not a fault. (No plan to a free
    // edge near the goal: the recovery, not DWA at a path's end, is what stops here.)
    let cage = ring(0.27);
    let mut cfg = config();
    cfg.planner.goal_tolerance = 0.0;
    let mut s = NavLoop::new(
        room(8.0, 6.0, &[]),
        Pose2::new(3.0, 3.0, 0.0),
        cfg.clone(),
        5,
    );
    s.nav.set_goal(3.15, 3.0).expect("goal");
    let mut last = None;
    for _ in 0..400 {
        let cmd = s.step_scan(&cage);
        if cmd.status.is_final() {
            last = Some(cmd.status);
            break;
        }
    }
    assert_eq!(last, Some(NavStatus::GoalReached));
    assert!(
        !s.statuses
            .iter()
            .any(|st| matches!(st, NavStatus::Recovering(_))),
        "no recovery drove"
    );
    // The clear ran first (it finishes at once, before the verdict).
    assert_eq!(s.nav.stats().recoveries, 1);
    // 0.3 m out is beyond that margin: it recovers.
    let mut s = NavLoop::new(room(8.0, 6.0, &[]), Pose2::new(3.0, 3.0, 0.0), cfg, 5);
    s.nav.set_goal(3.3, 3.0).expect("goal");
    for _ in 0..400 {
        if let NavStatus::Recovering(_) = s.step_scan(&cage).status {
            return;
        }
    }
    panic!("no recovery 0.3 m from the goal: {:?}", s.statuses.last());
}

#[test]
fn bad_inputs_are_errors() {
    let map = room(4.0, 4.0, &[]);
    let mut nav = Navigator::new(&map, config()).expect("navigator");
    let scan = ring(1.0);
    let cmd = nav
        .step(
            &Pose2::new(1.0, 1.0, 0.0),
            None,
            (0.0, 0.0),
            &NavScans::main(&scan),
            0.0,
        )
        .expect("no goal");
    assert_eq!(cmd.status, NavStatus::Idle);
    assert!(nav.set_goal(f64::NAN, 1.0).is_err());
    nav.set_goal(3.0, 3.0).expect("goal");
    assert!(nav
        .step(
            &Pose2::new(f64::NAN, 1.0, 0.0),
            None,
            (0.0, 0.0),
            &NavScans::main(&scan),
            0.0
        )
        .is_err());
    assert!(nav
        .step(
            &Pose2::new(1.0, 1.0, 0.0),
            None,
            (f64::INFINITY, 0.0),
            &NavScans::main(&scan),
            0.0
        )
        .is_err());
    for bad in [
        NavigatorConfig {
            replan_period: 0.0,
            ..config()
        },
        NavigatorConfig {
            static_clear_from: Some(-1.0),
            ..config()
        },
        NavigatorConfig {
            goal_margin: f64::NAN,
            ..config()
        },
    ] {
        assert!(Navigator::new(&map, bad).is_err());
    }
    let mut cfg = config();
    cfg.dwa.max_vel_x = -1.0;
    let e = Navigator::new(&map, cfg).expect_err("bad dwa");
    assert!(e.to_string().contains("max_vel_x"), "{e}");
}

#[test]
fn free_prefix_stops_short_of_the_blockage() {
    let map = room(8.0, 6.0, &[(4.0, 2.0, 4.4, 4.0)]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    // A straight path through the box.
    let path: Vec<Pose2> = (0..60)
        .map(|i| Pose2::new(1.0 + 0.1 * i as f64, 3.0, 0.0))
        .collect();
    let k = first_blocked(&cm, &path, 0).expect("blocked");
    let kept = free_prefix(&cm, path.clone(), 0.3).expect("a prefix");
    let end = kept.last().expect("poses");
    assert!(
        (path[k].x - end.x - 0.3).abs() < 0.1 + 1e-9,
        "0.3 m before the blocked pose {:?}: {end:?}",
        path[k]
    );
    assert!(first_blocked(&cm, &kept, 0).is_none());
    // Nothing in the way: the whole path; blocked at once: nothing.
    let free: Vec<Pose2> = path[..10].to_vec();
    assert_eq!(free_prefix(&cm, free.clone(), 0.3), Some(free));
    assert_eq!(free_prefix(&cm, path[k - 2..].to_vec(), 0.3), None);
}

/// A person's torso overhangs the legs the LiDAR sees. The cameras see the torso on the
/// way in; once it is in their near field (nearer than where their view reaches the
/// band's floor) they see past it, and those rays must not erase it: it stays in the
/// costmap (`camera_clear_from`) for `camera_memory` seconds after it was last seen.
#[test]
fn the_cameras_near_field_memory_keeps_a_torso_the_lidar_does_not_see() {
    let map = room(6.0, 3.0, &[]);
    let legs = Disc {
        x: 3.0,
        y: 1.5,
        r: 0.1,
    };
    let torso = Disc {
        x: 3.0,
        y: 1.5,
        r: 0.23,
    };
    // The cameras (at base_link here): ±29° and 4.5 m, blind nearer than 1.0 m (they see
    // past the torso there, to the wall).
    let camera = |pose: &Pose2, rng: &mut ChaCha8Rng| {
        let with = cast_scan(&map, pose, 360, 4.5, &[torso], 0.0, rng);
        let without = cast_scan(&map, pose, 360, 4.5, &[], 0.0, rng);
        let mut s = with.clone();
        for i in 0..s.ranges.len() {
            let a = s.angle(i).abs();
            s.ranges[i] = if a > 29f32.to_radians() {
                f32::NAN
            } else if with.ranges[i] < 1.0 {
                without.ranges[i]
            } else {
                with.ranges[i]
            };
        }
        s
    };
    // The torso's edge toward the robot: lethal only if a camera mark is there.
    let edge = (torso.x - torso.r + 0.02, torso.y);
    let run = |cfg: NavigatorConfig| -> Vec<u8> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut nav = Navigator::new(&map, cfg).expect("navigator");
        nav.set_goal(5.5, 1.5).expect("goal");
        let mut costs = Vec::new();
        // Seen from 1.8 m at 0 s, then from 0.75 m (blind) at 0.1, 3 and 6 s.
        for (k, x) in [(0, 1.2), (1, 2.25), (30, 2.25), (60, 2.25)] {
            let pose = Pose2::new(x, 1.5, 0.0);
            let lidar = cast_scan(&map, &pose, 360, 8.0, &[legs], 0.0, &mut rng);
            let cams = camera(&pose, &mut rng);
            let scans = NavScans {
                cameras: Some(&cams),
                ..NavScans::main(&lidar)
            };
            nav.step(&pose, None, (0.0, 0.0), &scans, k as f64 * 0.1)
                .expect("step");
            costs.push(nav.costmap().cost_at(edge.0, edge.1).expect("inside"));
        }
        costs
    };
    let with_memory = run(config());
    assert_eq!(with_memory[0], LETHAL_OBSTACLE, "seen from 1.8 m");
    assert_eq!(with_memory[1], LETHAL_OBSTACLE, "kept in the near field");
    assert_eq!(
        with_memory[2], LETHAL_OBSTACLE,
        "kept 3 s after it was last seen"
    );
    assert!(
        with_memory[3] < LETHAL_OBSTACLE,
        "forgotten 6 s after it was last seen (memory 4 s)"
    );
    // Cameras clearing from the robot on, as before: the near rays erase the torso.
    let no_memory = run(NavigatorConfig {
        camera_clear_from: 0.0,
        camera_memory: None,
        ..config()
    });
    assert_eq!(no_memory[0], LETHAL_OBSTACLE);
    assert!(no_memory[1] < LETHAL_OBSTACLE, "erased: {no_memory:?}");
}

/// Cameras only: a table top the cameras see only from 0.6 m out, then an AMCL correction
/// of 0.3 m while the robot is nearer than that. The near-field memory that DWA checks
/// keeps the table where the odometry puts it relative to the robot, not where the map
/// frame moved it; without odometry there is no such memory.
#[test]
fn the_near_field_memory_keeps_a_table_top_by_odometry_through_a_localization_jump() {
    let map = room(6.0, 3.0, &[]);
    let table = Disc {
        x: 2.4,
        y: 1.5,
        r: 0.2,
    };
    let camera = |truth: &Pose2, rng: &mut ChaCha8Rng| {
        let with = cast_scan(&map, truth, 360, 4.5, &[table], 0.0, rng);
        let without = cast_scan(&map, truth, 360, 4.5, &[], 0.0, rng);
        let mut s = with.clone();
        for (r, &free) in s.ranges.iter_mut().zip(&without.ranges) {
            if *r < free && *r < 0.6 {
                *r = free; // the view passes over the top this near
            }
        }
        s
    };
    let run = |with_odometry: bool| {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut cfg = config();
        cfg.near_field.memory = Some(60.0);
        let mut nav = Navigator::new(&map, cfg).expect("navigator");
        nav.set_goal(5.5, 1.5).expect("goal");
        // Driving at the table by odometry (the world frame here): seen at 1.0 and 0.7 m
        // from its edge, then 0.5 m (blind), the estimate 0.3 m north by then.
        let mut last = (Pose2::IDENTITY, Pose2::IDENTITY);
        for (k, (x, jump)) in [(1.2, 0.0), (1.5, 0.0), (1.7, 0.3)].into_iter().enumerate() {
            let truth = Pose2::new(x, 1.5, 0.0);
            let estimate = Pose2::new(x, 1.5 + jump, 0.0);
            let cams = camera(&truth, &mut rng);
            let scans = NavScans {
                main_from_cameras: true,
                ..NavScans::main(&cams)
            };
            let odom = with_odometry.then_some(truth);
            nav.step(&estimate, odom.as_ref(), (0.0, 0.0), &scans, k as f64 * 0.1)
                .expect("step");
            last = (estimate, truth);
        }
        nav.near_field_points(&last.0, &last.1, 0.2)
    };
    let kept = run(true);
    assert!(!kept.is_empty(), "the table is remembered");
    // Relative to the estimate, the remembered edge lies 0.5 m straight ahead, as it does
    // relative to the truth; the costmap's mark lies 0.3 m to the side of that.
    let (ex, ey) = (1.7, 1.8);
    let nearest = kept
        .iter()
        .map(|&(x, y)| (x - ex).hypot(y - ey))
        .fold(f64::INFINITY, f64::min);
    assert!((nearest - 0.5).abs() < 0.03, "edge at {nearest:.3} m");
    // (The walls, 1.4 m to either side, are remembered too.)
    let near: Vec<_> = kept
        .iter()
        .filter(|&&(x, y)| (x - ex).hypot(y - ey) < 1.0)
        .collect();
    assert!(
        near.iter().all(|&&(_, y)| (y - ey).abs() <= table.r + 0.03),
        "ahead of the estimate, not of the map frame: {near:?}"
    );
    assert!(run(false).is_empty(), "no odometry, no memory");
}
