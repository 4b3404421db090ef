//! Recovery behaviours: boxed in by obstacles the saved map does not know, the robot runs
//! clear-costmap, rotate and back-up in turn, then gives up; with no valid trajectory the
//! patience timer triggers recovery.

mod nav_world;

use egm_core::planning::*;
use egm_core::Pose2;
use nav_world::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.05;

/// Lethal cells within 1 m of the box centre (4, 3): only scan obstacles are there.
fn lethal_near(cm: &Costmap) -> usize {
    let mut n = 0;
    for r in 0..cm.height {
        for c in 0..cm.width {
            let (x, y) = cm.cell_to_world(c, r);
            if (x - 4.0).hypot(y - 3.0) < 1.0 && cm.cost(c, r) == LETHAL_OBSTACLE {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn boxed_in_robot_tries_every_recovery_then_gives_up() {
    let map = room(8.0, 6.0, &[]);
    let mut cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let start = Pose2::new(4.0, 3.0, 0.0);
    let goal = Pose2::new(7.0, 5.0, 0.0);
    // The global plan on the saved map is free; then boxes are stacked all around the robot.
    let path = plan(&cm, &start, &goal, PlannerAlgorithm::Astar)
        .expect("plan")
        .poses;
    let ring: Vec<Disc> = (0..26)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 26.0;
            Disc {
                x: 4.0 + 0.62 * a.cos(),
                y: 3.0 + 0.62 * a.sin(),
                r: 0.1,
            }
        })
        .collect();
    let dcfg = DwaConfig::default();
    let mut dwa = Dwa::new(dcfg.clone()).expect("dwa");
    let mut rec = Recovery::new(RecoveryConfig {
        progress_timeout: 5.0,
        ..Default::default()
    })
    .expect("recovery");
    let mut robot = Robot::new(start);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut outcome = None;
    let mut min_gap = f64::INFINITY;
    let mut cleared_seen = false;
    for k in 0..4000 {
        let t = k as f64 * DT;
        let scan = cast_scan(&map, &robot.pose, 360, 8.0, &ring, 0.005, &mut rng);
        cm.update_obstacles(&scan, &robot.pose, &Pose2::IDENTITY)
            .expect("costmap");
        let pts = scan_points(&scan, &robot.pose);
        let cmd = dwa
            .step(&cm, &robot.pose, (robot.v, robot.w), &path, &pts)
            .expect("dwa");
        let (v, w) = match rec
            .update(t, &robot.pose, cmd.status, &mut cm)
            .expect("recovery")
        {
            RecoveryOutput::Idle => (cmd.v, cmd.w),
            RecoveryOutput::Command { v, w, .. } => (v, w),
            RecoveryOutput::Finished(b) => {
                if b == RecoveryBehavior::ClearCostmap {
                    // The obstacle layer was really emptied (the next scan marks it again).
                    cleared_seen = lethal_near(&cm) == 0;
                }
                (0.0, 0.0)
            }
            RecoveryOutput::Exhausted => {
                outcome = Some(t);
                break;
            }
        };
        robot.apply(v, w, DT, dcfg.acc_lim_x, dcfg.acc_lim_theta);
        for d in &ring {
            min_gap = min_gap.min((d.x - robot.pose.x).hypot(d.y - robot.pose.y) - d.r);
        }
    }
    let t = outcome.expect("recovery gives up in the end");
    assert_eq!(
        rec.history,
        vec![
            RecoveryBehavior::ClearCostmap,
            RecoveryBehavior::Rotate,
            RecoveryBehavior::BackUp
        ],
        "every behaviour once, in order"
    );
    assert!(cleared_seen, "clear-costmap emptied the obstacle layer");
    assert!(min_gap > 0.27, "never touched the boxes: {min_gap:.3} m");
    assert!(t < 120.0, "gave up after {t:.1} s");
    assert!(
        (robot.pose.x - 4.0).hypot(robot.pose.y - 3.0) < 0.35,
        "still in the box"
    );
}

#[test]
fn no_valid_trajectory_triggers_recovery_after_the_patience() {
    let map = room(4.0, 4.0, &[]);
    let mut cm = Costmap::from_map(&map, CostmapConfig::default()).expect("costmap");
    let mut rec = Recovery::new(RecoveryConfig::default()).expect("recovery");
    let p = Pose2::new(2.0, 2.0, 0.0);
    let mut t = 0.0;
    // Invalid for 0.95 s: still patient.
    while t < 0.95 {
        assert_eq!(
            rec.update(t, &p, DwaStatus::NoValidTrajectory, &mut cm)
                .expect("u"),
            RecoveryOutput::Idle
        );
        t += DT;
    }
    // A valid period resets the patience timer.
    assert_eq!(
        rec.update(t, &p, DwaStatus::Moving, &mut cm).expect("u"),
        RecoveryOutput::Idle
    );
    let t0 = t;
    let mut first = None;
    while t < t0 + 2.0 {
        t += DT;
        let out = rec
            .update(t, &p, DwaStatus::NoValidTrajectory, &mut cm)
            .expect("u");
        if out != RecoveryOutput::Idle {
            first = Some((t - t0, out));
            break;
        }
    }
    let (after, out) = first.expect("recovery starts");
    assert!(
        (after - 1.0).abs() < 0.06,
        "after {after:.2} s of no trajectory"
    );
    assert_eq!(
        out,
        RecoveryOutput::Finished(RecoveryBehavior::ClearCostmap)
    );
    // The next stuck spell runs the rotate behaviour, turning until a full turn is done.
    let mut pose = p;
    let mut turned = 0.0;
    let mut t_r = t;
    loop {
        t_r += DT;
        match rec
            .update(t_r, &pose, DwaStatus::NoValidTrajectory, &mut cm)
            .expect("u")
        {
            RecoveryOutput::Idle => {}
            RecoveryOutput::Command { v, w, behavior } => {
                assert_eq!(behavior, RecoveryBehavior::Rotate);
                assert_eq!(v, 0.0);
                pose.theta = egm_core::geometry::normalize_angle(pose.theta + w * DT);
                turned += w * DT;
            }
            RecoveryOutput::Finished(b) => {
                assert_eq!(b, RecoveryBehavior::Rotate);
                break;
            }
            RecoveryOutput::Exhausted => panic!("not yet"),
        }
        assert!(t_r < t + 30.0, "rotation ends");
    }
    assert!(
        turned >= std::f64::consts::TAU - 0.05,
        "turned {turned:.2} rad"
    );
    // Progress resets the list: after moving 0.5 m, the first behaviour is clear-costmap again.
    let moved = Pose2::new(2.6, 2.0, 0.0);
    assert_eq!(
        rec.update(t_r + DT, &moved, DwaStatus::Moving, &mut cm)
            .expect("u"),
        RecoveryOutput::Idle
    );
    let mut t2 = t_r + DT;
    let out = loop {
        t2 += DT;
        let o = rec
            .update(t2, &moved, DwaStatus::NoValidTrajectory, &mut cm)
            .expect("u");
        if o != RecoveryOutput::Idle {
            break o;
        }
    };
    assert_eq!(
        out,
        RecoveryOutput::Finished(RecoveryBehavior::ClearCostmap)
    );
    assert!(rec
        .update(f64::NAN, &p, DwaStatus::Moving, &mut cm)
        .is_err());
    assert!(Recovery::new(RecoveryConfig {
        rotate_vel: 0.0,
        ..Default::default()
    })
    .is_err());
}

/// Runs only the back-up behaviour at `pose`, integrating its commands; returns how far the
/// robot moved.
fn back_up_from(cm: &mut Costmap, pose: Pose2) -> f64 {
    let mut rec = Recovery::new(RecoveryConfig {
        behaviors: vec![RecoveryBehavior::BackUp],
        progress_timeout: 1.0,

        ..Default::default()
    })
    .expect("recovery");
    let mut p = pose;
    for k in 0..2000 {
        let t = k as f64 * DT;
        match rec.update(t, &p, DwaStatus::Moving, cm).expect("recovery") {
            RecoveryOutput::Command { v, .. } => {
                p = p.compose(&Pose2::new(v * DT, 0.0, 0.0));
            }
            RecoveryOutput::Finished(b) => {
                assert_eq!(b, RecoveryBehavior::BackUp);
                break;
            }
            RecoveryOutput::Idle => {}
            RecoveryOutput::Exhausted => panic!("back-up never finished"),
        }
    }
    (p.x - pose.x).hypot(p.y - pose.y)
}

#[test]
fn back_up_checks_the_footprint_not_just_the_point_behind() {
    // A corridor: a wall corner diagonally behind-left of the robot, the space straight
    // behind its centre free. The robot (radius 0.27, costmap radius 0.35) is already
    // inside inscribed space. Backing up 0.3 m would sweep its rear-left edge into the wall.
    let map = room(6.0, 4.0, &[(0.1, 2.35, 2.0, 4.0)]);
    let mut cm = Costmap::from_map(
        &map,
        CostmapConfig {
            robot_radius: 0.35,
            inflation_radius: 0.8,
            ..Default::default()
        },
    )
    .expect("costmap");
    let pose = Pose2::new(2.21, 2.16, 0.0);
    assert_eq!(
        cm.cost_at(pose.x, pose.y),
        Some(INSCRIBED_INFLATED_OBSTACLE),
        "the test starts in inscribed space"
    );
    let moved = back_up_from(&mut cm, pose);
    let end = pose.compose(&Pose2::new(-moved, 0.0, 0.0));
    // The footprint must keep off the box (its cells reach x = 2.0, down to y = 2.35).
    let gap = (end.x - 2.0).max(0.0).hypot(2.35 - end.y) - 0.27;
    assert!(
        gap > 0.0,
        "backed {moved:.2} m into the corner (gap {gap:.3} m)"
    );
    // Where there is room, back-up drives its full distance.
    let open = back_up_from(&mut cm, Pose2::new(4.5, 1.2, 0.0));
    assert!(open >= 0.29, "backed {open:.2} m in the open");
}
