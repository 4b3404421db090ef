//! Property tests of the fusion layer (issue 3, "Done when").
#![allow(clippy::unwrap_used)] // tests may panic

use egm_core::fusion::{
    project_cloud, AngleBins, CloudProjector, MergerConfig, NoMotion, ProjectionConfig, ScanMerger,
    SensorConfig,
};
use egm_core::geometry::Pose3;
use egm_core::LaserScan;
use proptest::prelude::*;
use std::f64::consts::{PI, TAU};

fn mount3(x: f64, y: f64, z: f64, pitch: f64, yaw: f64) -> Pose3 {
    Pose3 {
        x,
        y,
        z,
        roll: 0.0,
        pitch,
        yaw,
    }
}

/// A base_link point expressed in the sensor frame (inverse mount), as f32 for a cloud.
fn to_sensor(m: &Pose3, p: [f64; 3]) -> [f32; 3] {
    let q = m
        .to_isometry()
        .inverse_transform_point(&nalgebra::Point3::new(p[0], p[1], p[2]));
    [q.x as f32, q.y as f32, q.z as f32]
}

fn range_strategy() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => 0.1f32..19.0,
        1 => Just(f32::INFINITY),
        1 => Just(f32::NAN),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// A scan on the merger's own grid, merged alone with an identity mount, comes back
    /// unchanged: hits equal (up to the trig round trip), +inf stays +inf, NaN stays NaN.
    #[test]
    fn single_scan_identity_mount_round_trips(ranges in prop::collection::vec(range_strategy(), 720)) {
        let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
        m.add_sensor(SensorConfig::laser("l", Pose3::default())).unwrap();
        let scan = LaserScan {
            stamp: 3.0,
            angle_min: -PI as f32,
            angle_increment: (PI / 360.0) as f32,
            range_min: 0.05,
            range_max: 20.0,
            ranges: ranges.clone(),
        };
        m.add_scan("l", &scan).unwrap();
        let out = m.merge(3.0, &NoMotion).unwrap();
        prop_assert_eq!(out.ranges.len(), 720);
        prop_assert_eq!(out.stamp, 3.0);
        for (i, (&a, &b)) in ranges.iter().zip(&out.ranges).enumerate() {
            if a.is_nan() {
                prop_assert!(b.is_nan(), "beam {}: {} -> {}", i, a, b);
            } else if a.is_infinite() {
                prop_assert_eq!(b, f32::INFINITY, "beam {}", i);
            } else {
                prop_assert!((a - b).abs() <= 1e-5 * a, "beam {}: {} -> {}", i, a, b);
            }
        }
    }

    /// A scan on any other grid: every hit shows up in the output bin nearest its bearing,
    /// and every output hit is the nearest of the input hits binned there.
    #[test]
    fn single_scan_other_grid_within_binning(
        angle_min in -PI..PI,
        inc in 0.002f64..0.02,
        ranges in prop::collection::vec(range_strategy(), 1..300),
    ) {
        let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
        m.add_sensor(SensorConfig::laser("l", Pose3::default())).unwrap();
        let scan = LaserScan {
            stamp: 0.0,
            angle_min: angle_min as f32,
            angle_increment: inc as f32,
            range_min: 0.05,
            range_max: 20.0,
            ranges: ranges.clone(),
        };
        m.add_scan("l", &scan).unwrap();
        let out = m.merge(0.0, &NoMotion).unwrap().clone();
        let bins = AngleBins::full(-PI, PI / 360.0, "t").unwrap();
        let mut want = vec![f32::INFINITY; 720];
        for (i, &r) in ranges.iter().enumerate() {
            if scan.is_hit(r) {
                let k = bins.index(scan.angle(i) as f64).unwrap();
                want[k] = want[k].min(r);
            }
        }
        for (k, (&w, &got)) in want.iter().zip(&out.ranges).enumerate() {
            if w.is_finite() {
                prop_assert!((got - w).abs() <= 1e-5 * w, "bin {}: {} vs {}", k, got, w);
            } else {
                prop_assert!(!got.is_finite(), "bin {} got {}", k, got);
            }
        }
    }

    /// The merged scan does not depend on the order sensors were registered or fed in.
    #[test]
    fn merging_is_order_independent(
        mounts in prop::collection::vec((-0.5f64..0.5, -0.5f64..0.5, -PI..PI), 3),
        scans in prop::collection::vec(prop::collection::vec(range_strategy(), 200), 3),
        stamps in prop::collection::vec(0.0f64..0.05, 3),
        perm in Just(vec![0usize, 1, 2]).prop_shuffle(),
    ) {
        let build = |order: &[usize]| {
            let mut m = ScanMerger::new(MergerConfig::default()).unwrap();
            for &i in order {
                let (x, y, yaw) = mounts[i];
                m.add_sensor(SensorConfig::laser(format!("s{i}"), mount3(x, y, 0.3, 0.0, yaw)))
                    .unwrap();
            }
            for &i in order.iter().rev() {
                let s = LaserScan {
                    stamp: stamps[i],
                    angle_min: -2.0,
                    angle_increment: 0.02,
                    range_min: 0.05,
                    range_max: 20.0,
                    ranges: scans[i].clone(),
                };
                m.add_scan(&format!("s{i}"), &s).unwrap();
            }
            // Odometry: the robot turns and drives, so compensation is exercised too.
            let odom = |t: f64| Some(egm_core::Pose2::new(0.8 * t, 0.1 * t, 0.5 * t));
            let out = m.merge(0.05, &odom).unwrap();
            (out.stamp, out.ranges.iter().map(|r| r.to_bits()).collect::<Vec<_>>())
        };
        let a = build(&[0, 1, 2]);
        let b = build(&perm);
        prop_assert_eq!(a.0, b.0);
        prop_assert!(a.1 == b.1, "outputs differ");
    }

    /// A cylindrical wall at distance d around base_link reads d in every covered bin,
    /// whatever the camera's mounting (height, tilt, yaw, offset).
    #[test]
    fn wall_projects_to_its_distance(
        d in 1.0f64..6.0,
        (mx, my, mz) in (-0.3f64..0.3, -0.3f64..0.3, 0.2f64..1.5),
        pitch in -0.5f64..0.5,
        yaw in -PI..PI,
        from in -PI..PI,
        width in 0.3f64..3.0,
    ) {
        let mount = mount3(mx, my, mz, pitch, yaw);
        let cfg = ProjectionConfig::default();
        let mut pts = Vec::new();
        let steps = (width / 0.002) as usize;
        for i in 0..steps {
            let a = from + width * i as f64 / steps as f64;
            for z in [0.2, 0.6, 1.2] {
                pts.push(to_sensor(&mount, [d * a.cos(), d * a.sin(), z]));
            }
        }
        let s = project_cloud(&pts, mount, cfg, 0.0).unwrap();
        let bins = AngleBins::span(cfg.angle_min, cfg.angle_max, cfg.angle_increment, "p").unwrap();
        let mut covered = 0;
        for i in 0..steps {
            let a = from + width * i as f64 / steps as f64;
            let k = bins.index(a).unwrap();
            // Points within 1e-4 rad of a bin border may fall either side (fast atan2).
            let frac = ((a - bins.angle(k) + PI).rem_euclid(TAU) - PI).abs() / bins.increment;
            if frac < 0.49 {
                covered += 1;
                prop_assert!((s.ranges[k] as f64 - d).abs() < 1e-4 * d.max(1.0),
                    "bin {} reads {} for wall at {}", k, s.ranges[k], d);
            }
        }
        prop_assert!(covered > 0);
        for r in &s.ranges {
            prop_assert!(!r.is_finite() || (*r as f64 - d).abs() < 1e-4 * d.max(1.0));
        }
    }

    /// Points outside [min_height, max_height] (in base_link) never appear: projecting a
    /// cloud gives exactly what projecting only its in-band points gives.
    #[test]
    fn points_outside_the_height_band_never_appear(
        pts in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -1.0f64..3.0), 1..400),
        mz in 0.1f64..1.5,
        pitch in -0.6f64..0.6,
        yaw in -PI..PI,
        (lo, span) in (0.0f64..0.5, 0.2f64..1.5),
    ) {
        let hi = lo + span;
        let mount = mount3(0.1, -0.05, mz, pitch, yaw);
        let cfg = ProjectionConfig { min_height: lo, max_height: hi, ..ProjectionConfig::default() };
        // Keep 1 cm away from the band edges so f32 rounding cannot flip a point.
        let pts: Vec<[f64; 3]> = pts
            .into_iter()
            .filter(|p| (p.2 - lo).abs() > 0.01 && (p.2 - hi).abs() > 0.01)
            .map(|p| [p.0, p.1, p.2])
            .collect();
        let all: Vec<[f32; 3]> = pts.iter().map(|p| to_sensor(&mount, *p)).collect();
        let inside: Vec<[f32; 3]> = pts
            .iter()
            .filter(|p| p[2] > lo && p[2] < hi)
            .map(|p| to_sensor(&mount, *p))
            .collect();
        let outside: Vec<[f32; 3]> = pts
            .iter()
            .filter(|p| !(p[2] > lo && p[2] < hi))
            .map(|p| to_sensor(&mount, *p))
            .collect();
        let mut proj = CloudProjector::new(cfg, mount).unwrap();
        let a = proj.project(&all, 0.0);
        let b = proj.project(&inside, 0.0);
        // Same returns; out-of-band points may only turn "unseen" (NaN) into "empty" (inf).
        for (ra, rb) in a.ranges.iter().zip(&b.ranges) {
            prop_assert!(ra == rb || (!ra.is_finite() && !rb.is_finite()), "{} vs {}", ra, rb);
        }
        let c = proj.project(&outside, 0.0);
        prop_assert!(c.ranges.iter().all(|r| !r.is_finite()));
    }
}
