//! Six sensors (two 270° LiDARs, four RGB-D cameras) in a room; one LiDAR dies mid-stream
//! (silent, then sending NaN), later comes back; a camera briefly sends truncated clouds.
//! The merged stream never stops, the status names the failing sensor, and once it is
//! back the output is what it was before the failure.
#![allow(clippy::unwrap_used)] // tests may panic

use egm_core::fusion::{
    GarbageReason, MergerConfig, NoMotion, ProjectionConfig, ScanMerger, SensorConfig, SensorState,
};
use egm_core::geometry::Pose3;
use egm_core::LaserScan;
use std::f64::consts::{FRAC_PI_2, PI};

/// Room walls in base_link: x from -3.5 to 4.2, y from -2.8 to 3.1; floor at z = 0.
const WALLS: (f64, f64, f64, f64) = (-3.5, 4.2, -2.8, 3.1);

/// Distance along a ray (origin o, direction d, 3D) to the first wall or the floor.
fn cast(o: [f64; 3], d: [f64; 3]) -> f64 {
    let (x0, x1, y0, y1) = WALLS;
    let mut t = f64::INFINITY;
    for (axis, lo, hi) in [(0, x0, x1), (1, y0, y1)] {
        if d[axis] > 1e-12 {
            t = t.min((hi - o[axis]) / d[axis]);
        } else if d[axis] < -1e-12 {
            t = t.min((lo - o[axis]) / d[axis]);
        }
    }
    if d[2] < -1e-12 {
        t = t.min(-o[2] / d[2]);
    }
    t
}

fn lidar(mount: &Pose3, stamp: f64) -> LaserScan {
    let n = 811;
    let amin = -0.75 * PI;
    let inc = 1.5 * PI / 810.0;
    let ranges = (0..n)
        .map(|i| {
            let a = mount.yaw + amin + inc * i as f64;
            cast([mount.x, mount.y, mount.z], [a.cos(), a.sin(), 0.0]) as f32
        })
        .collect();
    LaserScan {
        stamp,
        angle_min: amin as f32,
        angle_increment: inc as f32,
        range_min: 0.05,
        range_max: 25.0,
        ranges,
    }
}

/// A w×h depth camera (87°×58°), points in the camera frame (x forward), every 20th
/// pixel invalid (NaN) as real depth cameras have.
fn camera(mount: &Pose3, w: usize, h: usize) -> Vec<[f32; 3]> {
    let iso = mount.to_isometry();
    let (hf, vf) = (87f64.to_radians(), 58f64.to_radians());
    let mut pts = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            if (u + v * w).is_multiple_of(20) {
                pts.push([f32::NAN; 3]);
                continue;
            }
            let dy = -((u as f64 + 0.5) / w as f64 - 0.5) * 2.0 * (hf / 2.0).tan();
            let dz = -((v as f64 + 0.5) / h as f64 - 0.5) * 2.0 * (vf / 2.0).tan();
            let dir_s = nalgebra::Vector3::new(1.0, dy, dz).normalize();
            let dir_b = iso.rotation * dir_s;
            let t = cast([mount.x, mount.y, mount.z], [dir_b.x, dir_b.y, dir_b.z]);
            let p = dir_s * t;
            pts.push([p.x as f32, p.y as f32, p.z as f32]);
        }
    }
    pts
}

struct Rig {
    lidars: Vec<(&'static str, Pose3)>,
    cams: Vec<(&'static str, Pose3)>,
}

fn rig() -> Rig {
    let l = |x: f64, yaw: f64| Pose3 {
        x,
        z: 0.3,
        yaw,
        ..Pose3::default()
    };
    let c = |yaw: f64| Pose3 {
        z: 1.0,
        pitch: 0.3,
        yaw,
        ..Pose3::default()
    };
    Rig {
        lidars: vec![("lidar_front", l(0.25, 0.0)), ("lidar_rear", l(-0.25, PI))],
        cams: vec![
            ("cam_front", c(0.0)),
            ("cam_left", c(FRAC_PI_2)),
            ("cam_back", c(PI)),
            ("cam_right", c(-FRAC_PI_2)),
        ],
    }
}

const W: usize = 240;
const H: usize = 40;

fn merger(rig: &Rig) -> ScanMerger {
    let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
    for (id, mount) in &rig.lidars {
        m.add_sensor(SensorConfig::laser(*id, *mount)).unwrap();
    }
    for (id, mount) in &rig.cams {
        let mut cfg = SensorConfig::cloud(*id, *mount, ProjectionConfig::default());
        cfg.expected_size = Some(W * H);
        m.add_sensor(cfg).unwrap();
    }
    m
}

#[test]
fn killing_one_of_six_sensors_never_stops_the_stream() {
    let rig = rig();
    let mut m = merger(&rig);
    let clouds: Vec<Vec<[f32; 3]>> = rig.cams.iter().map(|(_, p)| camera(p, W, H)).collect();
    let mut before: Option<Vec<f32>> = None;
    let mut outputs = 0;
    for step in 0..80 {
        let t = step as f64 * 0.1;
        for (id, mount) in &rig.lidars {
            let mut scan = lidar(mount, t);
            if *id == "lidar_front" {
                if (2.0..4.0).contains(&t) {
                    continue; // dead: silent
                }
                if (4.0..5.0).contains(&t) {
                    scan.ranges.fill(f32::NAN); // dead: garbage
                }
            }
            m.add_scan(id, &scan).unwrap();
        }
        for ((id, _), cloud) in rig.cams.iter().zip(&clouds) {
            let pts = if *id == "cam_back" && (6.0..6.5).contains(&t) {
                &cloud[..100] // a truncated frame
            } else {
                &cloud[..]
            };
            m.add_cloud(id, pts, t - 0.02).unwrap();
        }
        let out = m.merge(t, &NoMotion).unwrap().clone();
        outputs += 1;
        assert_eq!(out.ranges.len(), 720);
        assert!((out.stamp - t).abs() < 1e-12, "stamp = newest input");
        let st = m.status().clone();
        let front = st.get("lidar_front").unwrap();
        let back_cam = st.get("cam_back").unwrap();
        let finite = out.ranges.iter().filter(|r| r.is_finite()).count();
        let all_ok_but = |ids: &[&str]| {
            st.sensors
                .iter()
                .all(|s| ids.contains(&s.id.as_str()) || s.state == SensorState::Ok)
        };
        if t < 2.0 - 1e-9 || (5.0 - 1e-9..6.0).contains(&t) || t > 6.5 + 1e-9 {
            assert!(all_ok_but(&[]), "t={t}: {:?}", st.failed());
            assert_eq!(st.used, 6);
            assert_eq!(finite, 720, "t={t}: full coverage with all six");
            match &before {
                None => before = Some(out.ranges.clone()),
                // Back to health: the same scene gives the same scan.
                Some(b) => assert_eq!(b, &out.ranges, "t={t}"),
            }
        }
        if (2.65..4.0).contains(&t) {
            assert!(
                matches!(front.state, SensorState::Stale { age } if age > 0.5),
                "t={t}"
            );
            assert!(!front.used);
            assert_eq!(st.failed(), vec!["lidar_front"]);
            assert!(all_ok_but(&["lidar_front"]));
        }
        if (4.0..5.0 - 1e-9).contains(&t) {
            assert_eq!(
                front.state,
                SensorState::Garbage {
                    reason: GarbageReason::AllNan
                },
                "t={t}"
            );
        }
        if (2.65..5.0 - 1e-9).contains(&t) {
            // The rest keeps the scan going: the rear LiDAR covers |bearing| ≥ 45°, the
            // front camera about ±43.5°: only the slivers between them may lose their
            // return (NaN, or +inf where the camera saw only floor there).
            assert_eq!(st.used, 5);
            assert!(finite >= 700, "t={t}: only {finite} bins");
            let healthy = before.as_ref().expect("recorded before the failure");
            for (k, r) in out.ranges.iter().enumerate() {
                let a = (-PI + k as f64 * PI / 360.0).abs().to_degrees();
                if !(42.5..46.5).contains(&a) {
                    assert!(r.is_finite(), "t={t}: bin {k} ({a:.1}°) lost");
                }
                // Fewer sensors can only remove returns, never add nearer ones.
                if r.is_finite() {
                    assert!(
                        *r >= healthy[k] - 1e-6,
                        "t={t}: bin {k}: {r} < {}",
                        healthy[k]
                    );
                }
            }
        }
        if (6.0 + 1e-9..6.5 - 1e-9).contains(&t) {
            assert!(matches!(
                back_cam.state,
                SensorState::Garbage { reason: GarbageReason::Size { expected, got: 100 } }
                    if expected == W * H
            ));
            // The LiDARs cover behind: still complete.
            assert_eq!(finite, 720);
        }
    }
    assert_eq!(outputs, 80);
    let st = m.status();
    assert_eq!(st.get("lidar_front").unwrap().rejected, 10);
    assert_eq!(st.get("lidar_front").unwrap().messages, 60);
}

#[test]
fn a_sensor_that_never_speaks_is_reported_and_the_rest_merge() {
    let rig = rig();
    let mut m = merger(&rig);
    let (id, mount) = rig.lidars[1];
    m.add_scan(id, &lidar(&mount, 0.0)).unwrap();
    let out = m.merge(0.0, &NoMotion).unwrap();
    assert!(out.ranges.iter().filter(|r| r.is_finite()).count() > 500);
    let st = m.status();
    assert_eq!(st.used, 1);
    assert_eq!(st.get("lidar_front").unwrap().state, SensorState::NoData);
    assert_eq!(st.failed().len(), 5);
}
