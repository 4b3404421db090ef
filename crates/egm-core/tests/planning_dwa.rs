//! The DWA local planner in closed loop with a simulated unicycle: reaching a goal in free
//! space, and stopping before a person who steps in front of the robot.

mod nav_world;

use egm_core::planning::*;
use egm_core::Pose2;
use nav_world::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.05;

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
            reached = Some(k as f64 * DT);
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
        robot.apply(cmd.v, cmd.w, DT, cfg.acc_lim_x, cfg.acc_lim_theta);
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
        robot.apply(cmd.v, cmd.w, DT, cfg.acc_lim_x, cfg.acc_lim_theta);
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
}
