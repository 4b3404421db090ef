//! Sensor behaviour: the analytic sensor view agrees with rapier's colliders, REP 117
//! semantics, depth noise growing with distance, determinism with parallel cameras,
//! walkers walking and objects appearing.

mod common;

use common::{room_toml, scenario, world};
use egm_core::geometry::Pose3;
use egm_core::Pose2;
use egm_sim::scenario::scenarios_dir;
use egm_sim::{CameraConfig, LidarConfig, Reading, Scenario, SensorSetup, World};

fn quiet_lidar() -> LidarConfig {
    LidarConfig {
        name: "l".into(),
        mount: Pose3 {
            x: 0.2,
            z: 0.2,
            ..Pose3::default()
        },
        noise_sigma: 0.0,
        dropout_prob: 0.0,
        ..LidarConfig::default()
    }
}

fn world_with(
    sc: Scenario,
    lidars: Vec<LidarConfig>,
    cameras: Vec<CameraConfig>,
    seed: u64,
) -> World {
    let setup = SensorSetup {
        name: "test".into(),
        lidars,
        cameras,
    };
    world(sc, setup, seed)
}

#[test]
fn lidar_agrees_with_rapier_colliders_in_the_complex_world() {
    let sc = Scenario::from_file(scenarios_dir().join("complex.toml")).expect("complex");
    let mut w = world_with(sc.clone(), vec![quiet_lidar()], vec![], 0);
    let mut checked = 0;
    for (i, p) in sc.waypoints.iter().enumerate() {
        w.teleport(Pose2::new(p[0], p[1], i as f64 * 0.7))
            .expect("teleport");
        w.read_sensors();
        // Single physics steps until the next scan: it is taken at the state rapier now holds.
        let mut readings = Vec::new();
        while readings.is_empty() {
            w.step(0.0, 0.0, 0.01).expect("step");
            readings = w.read_sensors();
        }
        let Some(Reading::Lidar(l)) = readings.last() else {
            continue;
        };
        let pose = l.true_pose;
        let o = pose.compose(&Pose2::new(l.mount.x, l.mount.y, l.mount.yaw));
        for (k, &r) in l.scan.ranges.iter().enumerate().step_by(7) {
            let a = o.theta + l.scan.angle(k) as f64;
            let phys = w.physics_ray_cast(o.x, o.y, a, l.mount.z, l.scan.range_max as f64);
            match phys {
                Some((d, obj, part)) => {
                    assert!(
                        (d - r as f64).abs() < 2e-3,
                        "P{i} beam {k}: lidar {r}, rapier {d} ({obj}/{part})"
                    );
                }
                None => assert!(
                    r.is_infinite() && r > 0.0,
                    "P{i} beam {k}: lidar {r}, rapier none"
                ),
            }
            checked += 1;
        }
    }
    assert!(checked > 1000);
}

#[test]
fn rep117_no_return_is_inf_dropout_is_nan() {
    let text = room_toml("hall", [30.0, 6.0], [3.0, 3.0, 0.0], [5.0, 3.0]);
    let sc = scenario(&text, "hall.toml");
    let lidar = LidarConfig {
        range_max: 10.0,
        dropout_prob: 0.1,
        ..quiet_lidar()
    };
    let mut w = world_with(sc, vec![lidar], vec![], 5);
    w.step(0.0, 0.0, 2.0).expect("step");
    let (mut inf, mut nan, mut hit, mut n) = (0, 0, 0, 0);
    for r in w.read_sensors() {
        let Reading::Lidar(l) = r else { continue };
        for (k, &v) in l.scan.ranges.iter().enumerate() {
            n += 1;
            if v.is_nan() {
                nan += 1;
            } else if v == f32::INFINITY {
                inf += 1;
                // Only beams along the hall (towards the far east wall) have no return.
                assert!(
                    l.scan.angle(k).abs() < 0.6,
                    "beam at {} has no return",
                    l.scan.angle(k)
                );
            } else {
                assert!(v > 0.0 && v < 10.0);
                hit += 1;
            }
        }
    }
    assert!(inf > 0 && hit > 0);
    let frac = nan as f64 / (nan + hit) as f64;
    assert!(
        (frac - 0.1).abs() < 0.02,
        "dropout fraction {frac} of {n} beams"
    );
}

#[test]
fn depth_noise_grows_with_distance_squared() {
    let text = room_toml("wall", [12.0, 12.0], [6.0, 6.0, 0.0], [5.0, 6.0]);
    let sc = scenario(&text, "wall.toml");
    let cam = CameraConfig {
        name: "c".into(),
        mount: Pose3 {
            z: 1.0,
            ..Pose3::default()
        },
        max_depth: 8.0,
        depth_noise_k: 0.01,
        invalid_prob: 0.0,
        organized: true,
        ..CameraConfig::default()
    };
    let spread = |x: f64| {
        let mut w = world_with(sc.clone(), vec![], vec![cam.clone()], 1);
        w.teleport(Pose2::new(x, 6.0, 0.0)).expect("teleport");
        w.step(0.0, 0.0, 0.01).expect("step");
        let Some(Reading::Camera(c)) = w.read_sensors().pop() else {
            panic!("no frame");
        };
        assert_eq!(
            c.len(),
            c.width * c.height,
            "organized cloud keeps every pixel"
        );
        // Pixels above the horizon see the east wall (inner face at x = 12) square on.
        let d: Vec<f64> = c
            .points
            .chunks_exact(3)
            .filter(|p| p[2] > 0.05 && p[0].is_finite())
            .map(|p| p[0] as f64)
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64;
        (mean, var.sqrt())
    };
    let (m_near, s_near) = spread(12.0 - 1.5);
    let (m_far, s_far) = spread(12.0 - 5.0);
    assert!(
        (m_near - 1.5).abs() < 0.02 && (m_far - 5.0).abs() < 0.1,
        "{m_near} {m_far}"
    );
    assert!(
        (s_near - 0.01 * 1.5 * 1.5).abs() < 0.01,
        "σ at 1.5 m: {s_near}"
    );
    assert!((s_far - 0.01 * 25.0).abs() < 0.05, "σ at 5 m: {s_far}");
    assert!(s_far > 6.0 * s_near);
}

#[test]
fn all_setups_are_deterministic_per_seed() {
    let path = scenarios_dir().join("complex.toml");
    let run = |seed: u64| {
        let mut w = World::from_file(&path, "AS", seed).expect("world");
        for k in 0..10 {
            w.step(0.4, 0.2 * (k as f64).sin(), 0.1).expect("step");
        }
        w.read_sensors()
            .into_iter()
            .map(|r| match r {
                Reading::Lidar(l) => l
                    .scan
                    .ranges
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>(),
                Reading::Camera(c) => c.points.iter().map(|v| v.to_bits()).collect(),
            })
            .collect::<Vec<_>>()
    };
    let a = run(9);
    assert_eq!(a, run(9));
    assert_ne!(a, run(10));
    for name in ["FB_CL", "LRFB_C", "FB_L"] {
        let mut w = World::from_file(&path, name, 0).expect("world");
        w.step(0.0, 0.0, 0.2).expect("step");
        let r = w.read_sensors();
        let lid = r.iter().filter(|r| matches!(r, Reading::Lidar(_))).count();
        let cam = r.len() - lid;
        let s = w.setup();
        assert_eq!(
            (lid > 0, cam > 0),
            (!s.lidars.is_empty(), !s.cameras.is_empty()),
            "{name}"
        );
    }
}

#[test]
fn walkers_walk_and_obstacles_appear_on_time() {
    let sc = Scenario::from_file(scenarios_dir().join("complex.toml")).expect("complex");
    let mut w = world(sc, SensorSetup::none(), 0);
    let names = w.part_names();
    let find = |obj: &str, part: &str| {
        names
            .iter()
            .position(|(o, _, p)| o == obj && p == part)
            .expect("part")
    };
    let (torso, cart) = (find("walker2", "torso"), find("cart", "body"));
    let g0 = w.geoms()[torso];
    assert!(!w.geoms()[cart].active, "the cart is not there at t = 0");
    // Nothing blocks a ray towards the cart's place before it appears.
    let before = w.physics_ray_cast(9.8, 0.3, std::f64::consts::FRAC_PI_2, 0.5, 1.0);
    assert!(before.is_none(), "{before:?}");
    w.step(0.0, 0.0, 14.9).expect("step");
    assert!(!w.geoms()[cart].active);
    w.step(0.0, 0.0, 0.2).expect("step");
    assert!(w.geoms()[cart].active, "the cart appears at 15 s");
    let after = w.physics_ray_cast(9.8, 0.3, std::f64::consts::FRAC_PI_2, 0.5, 1.0);
    assert_eq!(after.map(|h| h.1), Some("cart".to_string()));
    let g1 = w.geoms()[torso];
    let moved = (g1.cx - g0.cx).hypot(g1.cy - g0.cy);
    assert!(moved > 1.0, "walker2 walked {moved} m in 15 s");
}

/// An object due to appear beside the robot waits until the robot has moved off: nothing
/// is put down on it, and no contact is counted against it.
#[test]
fn objects_do_not_appear_on_the_robot() {
    let toml = room_toml("room", [8.0, 4.0], [2.0, 2.0, 0.0], [6.0, 2.0])
        + r#"
[[objects]]
type = "box"
name = "suitcase"
pose = [2.0, 2.5, 0.0]
size = [0.5, 0.3]
height = 0.7
appear_at = 1.0
"#;
    let mut w = world(scenario(&toml, "room.toml"), SensorSetup::none(), 0);
    let names = w.part_names();
    let body = names
        .iter()
        .position(|(o, _, _)| o == "suitcase")
        .expect("part");
    // Its near edge is 0.35 m from the centre, 8 cm from the base: it waits.
    w.step(0.0, 0.0, 2.0).expect("step");
    assert!(!w.geoms()[body].active, "put down on the robot");
    // The robot drives 1 m away (east); then it appears, with no contact.
    for _ in 0..40 {
        w.step(0.4, 0.0, 0.1).expect("step");
    }
    assert!(w.true_pose().x > 2.8, "{:?}", w.true_pose());
    assert!(w.geoms()[body].active, "appears once there is room");
    assert!(w.contacts().is_empty(), "{:?}", w.contacts());
}

/// A walker whose path runs through the standing robot waits in front of it, then turns
/// back; one told not to yield walks into it (the contact is recorded, the robot pushed).
#[test]
fn walkers_yield_to_the_robot_unless_told_not_to() {
    let run = |yields: bool| {
        let toml = room_toml("corridor", [8.0, 4.0], [4.0, 2.0, 0.0], [1.0, 2.0])
            + &format!(
                r#"
[[objects]]
type = "person"
name = "walker"
path = [[1.0, 2.0], [7.0, 2.0]]
speed = 0.8
loop = false
yields = {yields}
"#
            );
        let mut w = world(scenario(&toml, "corridor.toml"), SensorSetup::none(), 0);
        let torso = w
            .part_names()
            .iter()
            .position(|(o, _, p)| o == "walker" && p == "torso")
            .expect("torso");
        let mut nearest = f64::INFINITY;
        let mut gap = Vec::new();
        for _ in 0..100 {
            w.step(0.0, 0.0, 0.1).expect("step");
            let (g, r) = (w.geoms()[torso], w.true_pose());
            gap.push((g.cx - r.x).hypot(g.cy - r.y));
            nearest = nearest.min(gap[gap.len() - 1]);
        }
        let pushed = (w.true_pose().x - 4.0).hypot(w.true_pose().y - 2.0);
        (w.contacts().len(), nearest, pushed, gap)
    };
    let (contacts, nearest, pushed, gap) = run(true);
    assert_eq!(contacts, 0);
    assert!(
        nearest > 0.27 + 0.23,
        "waited {nearest:.2} m from the centre"
    );
    assert!(pushed < 1e-6);
    // It walks 3 m (3.75 s) to the robot, waits 4 s, then walks away.
    assert!((gap[50] - nearest).abs() < 1e-9, "waiting at 5 s");
    assert!(
        gap[99] > nearest + 1.0,
        "gone back after its patience ran out"
    );
    let (contacts, _, pushed, _) = run(false);
    assert!(contacts > 0, "a blind walker walks into the robot");
    assert!(pushed > 0.05, "and pushes it {pushed:.3} m");
}

/// A contact tells how fast the robot moved toward the part: driving into a box, about
/// its speed; a walker catching up with it from behind, less than nothing.
#[test]
fn a_contact_records_the_robots_approach_speed() {
    let run = |extra: &str, v: f64| {
        let toml = room_toml("corridor", [10.0, 4.0], [4.0, 2.0, 0.0], [9.0, 2.0]) + extra;
        let mut w = world(scenario(&toml, "corridor.toml"), SensorSetup::none(), 0);
        for _ in 0..60 {
            w.step(v, 0.0, 0.1).expect("step");
            if !w.contacts().is_empty() {
                break;
            }
        }
        w.contacts().first().cloned().expect("a contact")
    };
    let box_ahead = r#"
[[objects]]
type = "box"
name = "crate"
pose = [5.5, 2.0, 0.0]
size = [0.4, 0.4]
height = 0.5
"#;
    let c = run(box_ahead, 0.3);
    assert_eq!(c.object, "crate");
    assert!((c.approach - 0.3).abs() < 0.05, "{c:?}");
    let walker_behind = r#"
[[objects]]
type = "person"
name = "runner"
path = [[1.0, 2.0], [9.5, 2.0]]
speed = 1.2
loop = false
yields = false
"#;
    let c = run(walker_behind, 0.2);
    assert_eq!(c.object, "runner");
    assert!(c.approach < 0.0, "moving away from them: {c:?}");
}
