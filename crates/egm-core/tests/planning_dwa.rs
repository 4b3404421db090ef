//! The DWA local planner in closed loop with a simulated unicycle: reaching a goal in free
//! space, and stopping before a person who steps in front of the robot.

mod nav_world;

use egm_core::planning::*;
use egm_core::Pose2;
use nav_world::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn drives_to_a_goal_in_free_space() {
    let map = room(8.0, 6.0, &[(3.5, 2.0, 4.5, 3.0)]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let goal = Pose2::new(6.5, 4.5, std::f64::consts::FRAC_PI_2);
    let mut robot = Robot::new(Pose2::new(1.0, 1.0, 0.0));
    let path = plan(&cm, &robot.pose, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let cfg = DwaConfig::default();
    let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
    let mut reached = None;
    let mut min_clear = f64::INFINITY;
    let mut max_v: f64 = 0.0;
    for k in 0..1200 {
        let cmd = dwa
            .step(&cm, &robot.pose, (robot.v, robot.w), &path, &[])
            .expect("step");
        assert_ne!(
            cmd.status,
            DwaStatus::NoValidTrajectory,
            "at {:?}",
            robot.pose
        );
        assert!(
            cmd.v <= cfg.max_vel_x + 1e-9
                && cmd.v >= cfg.min_vel_x - 1e-9
                && cmd.w.abs() <= cfg.max_vel_theta + 1e-9
        );
        // The command lies inside the dynamic window.
        assert!((cmd.v - robot.v).abs() <= cfg.acc_lim_x * cfg.sim_period + 1e-9);
        if cmd.status == DwaStatus::GoalReached {
            reached = Some(k as f64 * PERIOD);
            break;
        }
        if std::env::var("NAV_DEBUG").is_ok() && k % 10 == 0 {
            eprintln!(
                "{k} {:.2} {:.2} {:.2} v {:.2} w {:.2} cmd {:.2} {:.2} {:?} {:.2}",
                robot.pose.x,
                robot.pose.y,
                robot.pose.theta,
                robot.v,
                robot.w,
                cmd.v,
                cmd.w,
                cmd.status,
                cmd.score
            );
        }
        robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
        max_v = max_v.max(robot.v);
        if k % 10 == 0 {
            min_clear = min_clear.min(clearance(&map, &robot.pose));
        }
    }
    let t = reached.expect("goal reached within 60 s");
    if std::env::var("NAV_DEBUG").is_ok() {
        eprintln!("reached after {t:.2} s, min clearance {min_clear:.3}, max v {max_v:.2}");
    }
    let p = robot.pose;
    assert!(
        (p.x - goal.x).hypot(p.y - goal.y) <= cfg.xy_goal_tolerance + 0.02,
        "ends at {p:?}"
    );
    assert!(
        egm_core::geometry::normalize_angle(p.theta - goal.theta).abs()
            <= cfg.yaw_goal_tolerance + 0.02
    );
    assert!(
        min_clear > 0.3,
        "kept clear of the box and walls: {min_clear:.2} m"
    );
    assert!(max_v > 0.45, "cruised near max_vel_x: {max_v:.2}");
    // ~7.5 m of path at ≤ 0.55 m/s: no dawdling either.
    assert!(t < 35.0, "took {t:.1} s");
}

#[test]
fn stops_before_a_person_who_steps_in_front() {
    // A corridor 1.4 m wide: the person in the middle leaves no way around.
    let map = room(12.0, 1.6, &[]);
    let mut cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let goal = Pose2::new(11.0, 0.8, 0.0);
    let mut robot = Robot::new(Pose2::new(1.0, 0.8, 0.0));
    let path = plan(&cm, &robot.pose, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let cfg = DwaConfig::default();
    let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut person: Option<Disc> = None;
    let mut v_at_step_in = 0.0;
    let mut min_gap = f64::INFINITY;
    let mut stopped_at = None;
    for k in 0..300 {
        if person.is_none() && robot.pose.x >= 4.0 {
            // Steps in 1.2 m ahead of the robot's centre (0.7 m from its front) at cruise speed.
            person = Some(Disc {
                x: robot.pose.x + 1.2,
                y: 0.8,
                r: 0.2,
            });
            v_at_step_in = robot.v;
        }
        let discs: Vec<Disc> = person.into_iter().collect();
        let scan = cast_scan(&map, &robot.pose, 360, 8.0, &discs, 0.005, &mut rng);
        cm.update_obstacles(&scan, &robot.pose, &Pose2::IDENTITY)
            .expect("costmap update");
        let pts = scan_points(&scan, &robot.pose);
        let cmd = dwa
            .step(&cm, &robot.pose, (robot.v, robot.w), &path, &pts)
            .expect("step");
        robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
        if let Some(d) = person {
            let gap = (d.x - robot.pose.x).hypot(d.y - robot.pose.y) - d.r;
            min_gap = min_gap.min(gap);
            if stopped_at.is_none() && robot.v.abs() < 1e-3 {
                stopped_at = Some((k, gap));
            }
        }
    }
    if std::env::var("NAV_DEBUG").is_ok() {
        eprintln!("v at step-in {v_at_step_in:.2}, stopped {stopped_at:?}, min gap {min_gap:.3}, end {:?}", robot.pose);
    }
    assert!(
        v_at_step_in > 0.45,
        "was cruising when the person stepped in: {v_at_step_in:.2} m/s"
    );
    let (_, gap) = stopped_at.expect("the robot stops");
    // The Tiago-like base has a 0.27 m radius: no contact, and DWA keeps its 0.3 m margin.
    assert!(
        min_gap > 0.27,
        "closest approach {min_gap:.3} m from the person's surface"
    );
    assert!(gap > 0.27, "stopped {gap:.3} m from the person");
    assert!(
        robot.v.abs() < 1e-3,
        "still standing at the end ({:.3} m/s)",
        robot.v
    );
}

#[test]
fn bad_inputs_are_errors() {
    let map = room(4.0, 4.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let mut dwa = Dwa::new(DwaConfig::default()).expect("dwa");
    let path = [Pose2::new(3.0, 3.0, 0.0)];
    assert!(dwa
        .step(&cm, &Pose2::new(f64::NAN, 1.0, 0.0), (0.0, 0.0), &path, &[])
        .is_err());
    assert!(dwa
        .step(
            &cm,
            &Pose2::new(1.0, 1.0, 0.0),
            (f64::INFINITY, 0.0),
            &path,
            &[]
        )
        .is_err());
    assert!(dwa
        .step(&cm, &Pose2::new(1.0, 1.0, 0.0), (0.0, 0.0), &[], &[])
        .is_err());
    assert!(Dwa::new(DwaConfig {
        vx_samples: 0,
        ..Default::default()
    })
    .is_err());
    assert!(Dwa::new(DwaConfig {
        sim_time: -1.0,
        ..Default::default()
    })
    .is_err());
    for bad in [0.0, 3.5, f64::NAN] {
        assert!(Dwa::new(DwaConfig {
            rotate_to_path: Some(bad),
            ..Default::default()
        })
        .is_err());
    }
}

/// The control loop of a mission, driven by the same [`Navigator`] as `egm mission`: scan →
/// costmap → replan when the path is blocked → DWA → recovery; default settings.
fn mission_loop(map: egm_core::grid::OccupancyMap, start: Pose2, goal: Pose2) -> NavLoop {
    let mut l = NavLoop::new(map, start, NavigatorConfig::default(), 3);
    l.nav.set_goal(goal.x, goal.y).expect("goal");
    l
}

#[test]
fn resumes_when_the_person_walks_away() {
    let start = Pose2::new(1.0, 0.8, 0.0);
    let mut l = mission_loop(room(12.0, 1.6, &[]), start, Pose2::new(9.0, 0.8, 0.0));
    let person = Disc {
        x: 4.5,
        y: 0.8,
        r: 0.2,
    };
    let mut min_gap = f64::INFINITY;
    let mut waited = 0;
    let mut reached = false;
    for k in 0..1200 {
        // The person stands in the corridor for the first 12 s, then is gone.
        let present = k < 240;
        let discs: Vec<Disc> = if present { vec![person] } else { vec![] };
        let status = l.step(&discs).status;
        if present {
            min_gap =
                min_gap.min(dist(&l.robot.pose, &Pose2::new(person.x, person.y, 0.0)) - person.r);
            if l.robot.v.abs() < 1e-3 && l.robot.pose.x > 3.0 {
                waited += 1;
            }
        }
        if status == NavStatus::GoalReached {
            reached = true;
            break;
        }
    }
    assert!(min_gap > 0.27, "no contact: {min_gap:.3} m");
    assert!(
        waited > 20,
        "the robot waited in front of the person ({waited} periods)"
    );
    assert!(
        reached,
        "drove on once the rays cleared the person's cells; at {:?}",
        l.robot.pose
    );
}

#[test]
fn replans_around_a_person_standing_on_the_path() {
    let start = Pose2::new(1.0, 3.0, 0.0);
    let goal = Pose2::new(7.0, 3.0, 0.0);
    let mut l = mission_loop(room(8.0, 6.0, &[]), start, goal);
    let person = Disc {
        x: 4.0,
        y: 3.0,
        r: 0.25,
    };
    let mut min_gap = f64::INFINITY;
    let mut reached = false;
    for _ in 0..1200 {
        let status = l.step(&[person]).status;
        min_gap = min_gap.min(dist(&l.robot.pose, &Pose2::new(person.x, person.y, 0.0)) - person.r);
        if status == NavStatus::GoalReached {
            reached = true;
            break;
        }
    }
    assert!(l.replans() >= 1, "the blocked path was replanned");
    assert!(
        reached,
        "reached the goal around the person; at {:?}",
        l.robot.pose
    );
    assert!(min_gap > 0.27, "no contact: {min_gap:.3} m");
}

#[test]
fn drives_out_when_the_estimate_lies_in_inscribed_space() {
    // The estimated pose is 0.25 m from the wall's cells (inside the 0.3 m inscribed ring),
    // as after a small localization error along a wall.
    let map = room(6.0, 4.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let start = Pose2::new(1.0, 0.32, 0.3);
    assert_eq!(
        cm.cost_at(start.x, start.y),
        Some(INSCRIBED_INFLATED_OBSTACLE)
    );
    let goal = Pose2::new(4.5, 2.0, 0.0);
    // Plan from the nearest free point; the DWA follows from the real pose.
    let path = plan(
        &cm,
        &Pose2::new(1.0, 0.45, 0.0),
        &goal,
        PlannerAlgorithm::Astar,
    )
    .expect("plan")
    .poses;
    let cfg = DwaConfig::default();
    let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
    let mut robot = Robot::new(start);
    let first = dwa
        .step(&cm, &robot.pose, (0.0, 0.0), &path, &[])
        .expect("step");
    assert_eq!(
        first.status,
        DwaStatus::Moving,
        "an escape trajectory exists"
    );
    let mut reached = false;
    let mut min_clear = f64::INFINITY;
    for k in 0..800 {
        let cmd = dwa
            .step(&cm, &robot.pose, (robot.v, robot.w), &path, &[])
            .expect("step");
        if cmd.status == DwaStatus::GoalReached {
            reached = true;
            break;
        }
        robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
        if k % 5 == 0 {
            min_clear = min_clear.min(clearance(&map, &robot.pose));
        }
    }
    assert!(reached, "reached the goal; at {:?}", robot.pose);
    assert!(
        min_clear > 0.2,
        "never went closer to the wall: {min_clear:.3} m"
    );
}

/// Regression (complex scenario, beside the coffee table): after a localization jump the
/// estimated centre lay nearer to the table's scan points than `robot_radius`, every
/// trajectory was refused and the robot gave up every later goal from there.
#[test]
fn drives_out_when_scan_points_lie_within_the_margin() {
    let map = room(6.0, 4.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    // A table corner's points 0.30 m south of the robot (margin 0.32, footprint 0.28).
    let pts: Vec<(f64, f64)> = (0..8).map(|i| (3.0 + 0.02 * i as f64, 1.7)).collect();
    let start = Pose2::new(3.05, 2.0, std::f64::consts::PI);
    let goal = Pose2::new(1.5, 2.0, std::f64::consts::PI);
    let path = plan(&cm, &start, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let cfg = DwaConfig {
        robot_radius: 0.32,
        footprint_radius: 0.28,
        ..Default::default()
    };
    let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
    let mut robot = Robot::new(start);
    let clearance = |p: &Pose2| {
        pts.iter()
            .map(|&(x, y)| (x - p.x).hypot(y - p.y))
            .fold(f64::INFINITY, f64::min)
    };
    let mut min_clear = f64::INFINITY;
    for _ in 0..100 {
        let cmd = dwa
            .step(&cm, &robot.pose, (robot.v, robot.w), &path, &pts)
            .expect("step");
        assert_ne!(
            cmd.status,
            DwaStatus::NoValidTrajectory,
            "at {:?}",
            robot.pose
        );
        robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
        min_clear = min_clear.min(clearance(&robot.pose));
    }
    assert!(clearance(&robot.pose) > 0.32, "got out: {:?}", robot.pose);
    assert!(
        min_clear >= 0.28 - 0.04,
        "kept the footprint off: {min_clear:.3} m"
    );
    // Facing the points with a path through them: no way out, nothing drives.
    let mut dwa = Dwa::new(cfg).expect("dwa");
    let into = [
        Pose2::new(3.05, 2.0, -1.57),
        Pose2::new(3.05, 1.5, -1.57),
        Pose2::new(3.05, 1.0, -1.57),
    ];
    let cmd = dwa
        .step(&cm, &Pose2::new(3.05, 2.0, -1.57), (0.0, 0.0), &into, &pts)
        .expect("step");
    assert!(cmd.v <= 1e-9, "does not drive into the corner: {cmd:?}");
}

/// A robot at rest facing away from a new path: with `rotate_to_path` it turns on the spot
/// and then drives the path; without it, DWA drives a loop to turn onto it.
#[test]
fn rotates_onto_a_path_behind_it_before_driving() {
    let map = room(8.0, 6.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let start = Pose2::new(4.0, 3.0, 0.0);
    let goal = Pose2::new(1.5, 3.0, 0.0);
    let path = plan(&cm, &start, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    // Distance driven until the robot heads along the path (within 15°), and in total.
    let drive = |rotate: Option<f64>| {
        let cfg = DwaConfig {
            rotate_to_path: rotate,
            ..DwaConfig::default()
        };
        let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
        let mut robot = Robot::new(start);
        let (mut before_aligned, mut total, mut aligned) = (0.0, 0.0, false);
        for _ in 0..1200 {
            let cmd = dwa
                .step(&cm, &robot.pose, (robot.v, robot.w), &path, &[])
                .expect("step");
            if cmd.status == DwaStatus::GoalReached {
                return (before_aligned, total, true);
            }
            let before = robot.pose;
            robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
            let d = (robot.pose.x - before.x).hypot(robot.pose.y - before.y);
            total += d;
            let heading_err =
                egm_core::geometry::normalize_angle(robot.pose.theta - std::f64::consts::PI);
            aligned |= heading_err.abs() < 15f64.to_radians();
            if !aligned {
                before_aligned += d;
            }
        }
        (before_aligned, total, false)
    };
    let (turn_dist, with_total, with_reached) = drive(Some(std::f64::consts::FRAC_PI_4));
    let (loop_dist, without_total, without_reached) = drive(None);
    assert!(with_reached && without_reached);
    assert!(turn_dist < 0.02, "drove {turn_dist:.3} m while turning");
    assert!(loop_dist > 0.2, "without the option it drives a loop");
    // The straight line is 2.5 m; the turn on the spot adds nothing.
    assert!(with_total < 2.6, "{with_total:.2} m");
    assert!(
        without_total > with_total,
        "{without_total:.2} vs {with_total:.2}"
    );
}

#[test]
fn a_reconfigured_goal_tolerance_takes_effect_at_the_next_step() {
    // The mission tightens xy_goal_tolerance when the path ends short of an occupied goal,
    // so the robot creeps up to the free edge instead of stopping 0.3 m out.
    let map = room(8.0, 6.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let goal = Pose2::new(5.0, 3.0, 0.0);
    let mut robot = Robot::new(Pose2::new(1.0, 3.0, 0.0));
    let path = plan(&cm, &robot.pose, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let loose = DwaConfig {
        xy_goal_tolerance: 0.3,
        yaw_goal_tolerance: std::f64::consts::PI,
        ..DwaConfig::default()
    };
    let mut dwa = Dwa::new(loose.clone()).expect("dwa");
    let run = |dwa: &mut Dwa, robot: &mut Robot| {
        for _ in 0..1200 {
            let cmd = dwa
                .step(&cm, &robot.pose, (robot.v, robot.w), &path, &[])
                .expect("step");
            if cmd.status == DwaStatus::GoalReached {
                return true;
            }
            robot.apply(cmd.v, cmd.w, PERIOD, loose.acc_lim_x, loose.acc_lim_theta);
        }
        false
    };
    let gap = |r: &Robot| (r.pose.x - goal.x).hypot(r.pose.y - goal.y);
    assert!(run(&mut dwa, &mut robot), "reached with 0.3 m");
    let first = gap(&robot);
    assert!(first > 0.1 && first <= 0.32, "stopped {first:.3} m out");
    // A bad value is refused and changes nothing.
    let bad = DwaConfig {
        xy_goal_tolerance: -1.0,
        ..loose.clone()
    };
    assert!(dwa.reconfigure(bad).is_err());
    assert_eq!(dwa.config.xy_goal_tolerance, 0.3);
    dwa.reconfigure(DwaConfig {
        xy_goal_tolerance: 0.05,
        ..loose.clone()
    })
    .expect("reconfigure");
    // The latch on the old tolerance holds until the goal changes (as in ROS); a new plan
    // to the same place releases it.
    dwa.reset();
    assert!(run(&mut dwa, &mut robot), "reached with 0.05 m");
    let second = gap(&robot);
    assert!(second <= 0.07, "now {second:.3} m out (was {first:.3})");
}

/// `slow_distance`: driving down a free room past a point 0.15 m beside its path, the robot
/// slows to `slow_speed` while the point lies ahead within the zone, and speeds up again once
/// the point is behind its centre; without the zone it passes at full speed.
#[test]
fn slows_down_past_a_near_point_ahead() {
    let map = room(10.0, 4.0, &[]);
    let cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let goal = Pose2::new(9.0, 2.0, 0.0);
    let start = Pose2::new(1.0, 2.0, 0.0);
    let path = plan(&cm, &start, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let point = (5.0, 2.0 + 0.3 + 0.15); // 0.15 m beyond robot_radius 0.3 of the straight path
    let run = |slow: Option<f64>| {
        let cfg = DwaConfig {
            slow_distance: slow,
            ..DwaConfig::default()
        };
        let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
        let mut robot = Robot::new(start);
        let (mut v_near, mut v_after) = (0.0_f64, 0.0_f64);
        for _ in 0..600 {
            let cmd = dwa
                .step(&cm, &robot.pose, (robot.v, robot.w), &path, &[point])
                .expect("step");
            if cmd.status == DwaStatus::GoalReached {
                break;
            }
            robot.apply(cmd.v, cmd.w, PERIOD, cfg.acc_lim_x, cfg.acc_lim_theta);
            let (dx, dy) = (point.0 - robot.pose.x, point.1 - robot.pose.y);
            if dx > 0.05 && dx.hypot(dy) < cfg.footprint_radius + 0.3 - 0.05 {
                v_near = v_near.max(robot.v);
            }
            if dx < -1.0 {
                v_after = v_after.max(robot.v);
            }
        }
        (v_near, v_after)
    };
    let (near, after) = run(Some(0.3));
    let cfg = DwaConfig::default();
    assert!(
        near > 0.0 && near <= cfg.slow_speed + 1e-9,
        "near the point at {near:.2} m/s"
    );
    assert!(after > 0.45, "speeds up past it: {after:.2} m/s");
    let (near_off, _) = run(None);
    assert!(
        near_off > 0.45,
        "without the zone it keeps its speed: {near_off:.2} m/s"
    );
    // A bad zone is an error naming the field.
    let bad = DwaConfig {
        slow_distance: Some(-0.1),
        ..DwaConfig::default()
    };
    let err = Dwa::new(bad).expect_err("a negative slow_distance");
    assert!(err.to_string().contains("slow_distance"), "{err}");
}

/// A low obstacle only the costmap holds (a lamp's base in the saved map's low layer): no
/// scan point guards it. A robot whose estimate lies in its inscribed ring, driving along
/// a path that grazes it, may escape the ring but keeps `footprint_radius` from its cells
/// (before, it drove straight on 0.23 m from the square, inside the footprint).
#[test]
fn an_escape_keeps_the_footprint_from_what_only_the_costmap_holds() {
    let map = room(6.0, 4.0, &[]);
    let mut cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let mut low = egm_core::grid::OccupancyMap::new(120, 80, RES, Pose2::IDENTITY).expect("low");
    low.data.iter_mut().for_each(|v| *v = 0.0);
    for (c, r) in [(60, 40), (61, 40), (60, 41), (61, 41)] {
        low.data[r * 120 + c] = 1.0; // a 10 cm square at (3.0..3.1, 2.0..2.1)
    }
    cm.set_low_layer(&low).expect("low layer");
    let near = |x: f64, y: f64| cm.nearest_lethal(x, y, 1.0).unwrap_or(f64::INFINITY);
    let cfg = DwaConfig::default();
    // The robot at 0.4 m/s on a straight path `off` from the square's lower cell centres;
    // the closest point of the commanded arc over the horizon, if DWA commands one.
    let pass = |off: f64| -> Option<f64> {
        let y = 2.025 - off;
        let path: Vec<Pose2> = (0..60)
            .map(|k| Pose2::new(2.0 + 0.05 * k as f64, y, 0.0))
            .collect();
        let pose = Pose2::new(2.9, y, 0.0);
        assert!(near(pose.x, pose.y) < 0.3, "starts in the inscribed ring");
        let mut dwa = Dwa::new(cfg.clone()).expect("dwa");
        let cmd = dwa.step(&cm, &pose, (0.4, 0.0), &path, &[]).expect("step");
        if cmd.status == DwaStatus::NoValidTrajectory {
            return None;
        }
        let (mut p, dt) = (pose, cfg.sim_time / 200.0);
        let mut nearest = f64::INFINITY;
        for _ in 0..200 {
            p = Pose2::new(
                p.x + cmd.v * dt * p.theta.cos(),
                p.y + cmd.v * dt * p.theta.sin(),
                p.theta + cmd.w * dt,
            );
            nearest = nearest.min(near(p.x, p.y));
        }
        Some(nearest)
    };
    // 0.27 m off: the footprint (0.25 m) passes, and so does the robot.
    let d = pass(0.27).expect("drives on");
    assert!(d >= cfg.footprint_radius, "{d:.3}");
    // 0.23 m off: no arc within reach keeps the footprint clear, so none is commanded (it
    // drove straight on, 0.23 m from the square, before).
    assert_eq!(pass(0.23), None);
}
