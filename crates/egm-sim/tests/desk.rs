//! The desk test of issue 4: the front LiDAR sees only the legs, the front camera sees the
//! top, and the body hits the top when commanded between the legs. Also: a table higher
//! than the robot can be driven under.

mod common;

use common::{room_toml, scenario, world};
use egm_core::Pose2;
use egm_sim::{Reading, SensorSetup, World};
use nalgebra::Point3;

/// A desk turned across the robot's way, 2 m ahead of home.
fn room() -> String {
    room_toml("desk_test", [8.0, 6.0], [2.0, 3.0, 0.0], [1.0, 1.0])
        + r#"
[[objects]]
type = "desk"
name = "desk"
pose = [4.0, 3.0, 1.5707963]
"#
}

fn world_of(text: &str, setup: &str) -> World {
    let setup = SensorSetup::by_name(setup).expect("setup");
    world(scenario(text, "desk_test.toml"), setup, 7)
}

#[test]
fn front_lidar_sees_legs_only_camera_sees_top_body_hits_top() {
    let mut w = world_of(&room(), "FB_CL");
    w.step(0.0, 0.0, 0.12).expect("step");
    let names = w.part_names();
    let geoms = w.geoms().to_vec();
    let readings = w.read_sensors();
    let pose = w.true_pose();

    // LiDAR: every return lies on a leg or a wall; some on legs; straight ahead passes under.
    let lidar = readings
        .iter()
        .find_map(|r| match r {
            Reading::Lidar(l) if l.sensor == "lidar_front" => Some(l.clone()),
            _ => None,
        })
        .expect("front scan");
    let m = lidar.mount;
    let origin = pose.compose(&Pose2::new(m.x, m.y, m.yaw));
    let (mut on_legs, mut on_top_only) = (0, 0);
    for (i, &r) in lidar.scan.ranges.iter().enumerate() {
        if !r.is_finite() {
            continue;
        }
        let a = origin.theta + lidar.scan.angle(i) as f64;
        let (x, y) = (origin.x + r as f64 * a.cos(), origin.y + r as f64 * a.sin());
        let near = |pred: &dyn Fn(&str, &str) -> bool| {
            geoms
                .iter()
                .zip(&names)
                .filter(|(_, (o, k, p))| pred(o, &format!("{k}/{p}")))
                .map(|(g, _)| g.distance(x, y))
                .fold(f64::INFINITY, f64::min)
        };
        let d_leg = near(&|o, kp| o == "desk" && kp.starts_with("desk/leg"));
        let d_wall = near(&|_, kp| kp.starts_with("wall/"));
        let d_top = near(&|o, kp| o == "desk" && kp == "desk/top");
        if d_leg < 0.08 {
            on_legs += 1;
        } else if d_wall >= 0.08 {
            on_top_only += 1;
            assert!(d_top < 0.08, "return at ({x:.2},{y:.2}) hits nothing known");
        }
    }
    assert!(
        on_legs >= 4,
        "front LiDAR should see the desk legs, saw {on_legs} returns"
    );
    assert_eq!(
        on_top_only, 0,
        "the LiDAR plane (0.2 m) must pass under the top (0.72 m)"
    );
    let centre = lidar.scan.ranges[lidar.scan.len() / 2];
    assert!(
        centre > 5.0,
        "straight ahead passes between the legs to the far wall, got {centre}"
    );

    // Camera: points at desk-top height inside the top's footprint.
    let cam = readings
        .iter()
        .find_map(|r| match r {
            Reading::Camera(c) if c.sensor == "camera_front" => Some(c.clone()),
            _ => None,
        })
        .expect("front camera");
    let iso = cam.mount.to_isometry();
    let top = geoms
        .iter()
        .zip(&names)
        .find(|(_, (o, _, p))| o == "desk" && p == "top")
        .map(|(g, _)| *g)
        .expect("top");
    let mut top_pts = 0;
    let mut floor_pts = 0;
    for p in cam.points.chunks_exact(3) {
        let b = iso * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let (x, y) = pose.transform_point(b.x, b.y);
        if (b.z - top.z_max).abs() < 0.03 && top.distance(x, y) < 0.02 {
            top_pts += 1;
        }
        if b.z.abs() < 0.05 {
            floor_pts += 1;
        }
    }
    assert!(
        top_pts > 100,
        "the camera cloud should contain the desk top, got {top_pts} points"
    );
    assert!(
        floor_pts > 100,
        "a tilted camera sees the floor, got {floor_pts} points"
    );

    // Commanded straight between the legs: the body stops at the top's edge and says so.
    for _ in 0..60 {
        w.step(0.5, 0.0, 0.1).expect("step");
    }
    let hit = w
        .contacts()
        .iter()
        .find(|c| c.object == "desk")
        .expect("a contact with the desk");
    assert_eq!(
        hit.part,
        "top",
        "the body hits the top, not a leg: {:?}",
        w.contacts()
    );
    let x = w.true_pose().x;
    let edge = 4.0 - 0.35 - 0.27;
    assert!(
        x < edge + 0.03 && x > edge - 0.1,
        "robot stopped at x = {x:.3}, top edge reached at {edge:.3}"
    );
}

#[test]
fn a_table_higher_than_the_robot_is_driven_under() {
    let high = room_toml("high_table", [8.0, 6.0], [2.0, 3.0, 0.0], [6.0, 3.0])
        + r#"
[[objects]]
type = "custom"
name = "bar_table"
pose = [4.0, 3.0, 0.0]
parts = [
  { name = "top", shape = "box", size = [0.8, 1.6], z = [1.25, 1.3] },
  { name = "leg0", shape = "circle", radius = 0.03, offset = [0.35, 0.75, 0.0], z = [0.0, 1.25] },
  { name = "leg1", shape = "circle", radius = 0.03, offset = [-0.35, 0.75, 0.0], z = [0.0, 1.25] },
  { name = "leg2", shape = "circle", radius = 0.03, offset = [0.35, -0.75, 0.0], z = [0.0, 1.25] },
  { name = "leg3", shape = "circle", radius = 0.03, offset = [-0.35, -0.75, 0.0], z = [0.0, 1.25] },
]
"#;
    let mut w = world_of(&high, "FB_L");
    for _ in 0..80 {
        w.step(0.6, 0.0, 0.1).expect("step");
    }
    assert!(
        w.contacts().is_empty(),
        "nothing to hit: {:?}",
        w.contacts()
    );
    assert!(
        w.true_pose().x > 5.0,
        "drove under the table to x = {}",
        w.true_pose().x
    );
}
