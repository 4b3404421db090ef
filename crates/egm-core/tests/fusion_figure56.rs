//! The paper's Figures 5/6 built by hand: a table (four legs, a top at 0.75 m), a floor
//! lamp (thin pole, wide head) and a person (two legs, a torso). A LiDAR 0.3 m up sees
//! only legs and the pole; fusing an RGB-D cloud adds the table top's edge, the lamp head
//! and the body as continuous boundaries.
#![allow(clippy::unwrap_used)] // tests may panic

use egm_core::fusion::{
    AngleBins, MergerConfig, NoMotion, ProjectionConfig, ScanMerger, SensorConfig,
};
use egm_core::geometry::Pose3;
use egm_core::LaserScan;
use std::f64::consts::PI;

/// A vertical cylinder (leg, pole, person's leg) or a box (table top, torso).
enum Shape {
    Cyl {
        x: f64,
        y: f64,
        r: f64,
        z0: f64,
        z1: f64,
    },
    Box {
        x0: f64,
        x1: f64,
        y0: f64,
        y1: f64,
        z0: f64,
        z1: f64,
    },
}

const TABLE: (f64, f64, f64, f64) = (1.6, 2.4, -0.6, 0.6); // top x0, x1, y0, y1
const TOP_Z: (f64, f64) = (0.72, 0.76);
const LAMP: (f64, f64) = (1.6, 1.2); // pole position
const LAMP_HEAD_R: f64 = 0.3;
const PERSON: (f64, f64) = (1.4, -1.0); // centre between the legs

fn scene() -> Vec<Shape> {
    let (x0, x1, y0, y1) = TABLE;
    let mut s = vec![Shape::Box {
        x0,
        x1,
        y0,
        y1,
        z0: TOP_Z.0,
        z1: TOP_Z.1,
    }];
    for (lx, ly) in [
        (x0 + 0.05, y0 + 0.05),
        (x0 + 0.05, y1 - 0.05),
        (x1 - 0.05, y0 + 0.05),
        (x1 - 0.05, y1 - 0.05),
    ] {
        s.push(Shape::Cyl {
            x: lx,
            y: ly,
            r: 0.025,
            z0: 0.0,
            z1: TOP_Z.0,
        });
    }
    let (lx, ly) = LAMP;
    s.push(Shape::Cyl {
        x: lx,
        y: ly,
        r: 0.015,
        z0: 0.0,
        z1: 1.5,
    });
    s.push(Shape::Cyl {
        x: lx,
        y: ly,
        r: LAMP_HEAD_R,
        z0: 1.3,
        z1: 1.5,
    });
    let (px, py) = PERSON;
    for dy in [-0.12, 0.12] {
        s.push(Shape::Cyl {
            x: px,
            y: py + dy,
            r: 0.06,
            z0: 0.0,
            z1: 0.85,
        });
    }
    s.push(Shape::Box {
        x0: px - 0.12,
        x1: px + 0.12,
        y0: py - 0.25,
        y1: py + 0.25,
        z0: 0.85,
        z1: 1.65,
    });
    s
}

/// Nearest hit of a horizontal ray from (ox, oy) at height z, direction (dx, dy).
fn cast_2d(shapes: &[Shape], ox: f64, oy: f64, z: f64, dx: f64, dy: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    let mut take = |t: f64| {
        if t > 0.0 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    for s in shapes {
        match *s {
            Shape::Cyl { x, y, r, z0, z1 } if z >= z0 && z <= z1 => {
                let (fx, fy) = (ox - x, oy - y);
                let b = fx * dx + fy * dy;
                let c = fx * fx + fy * fy - r * r;
                let disc = b * b - c;
                if disc >= 0.0 {
                    take(-b - disc.sqrt());
                }
            }
            Shape::Box {
                x0,
                x1,
                y0,
                y1,
                z0,
                z1,
            } if z >= z0 && z <= z1 => {
                // Slab test.
                let (mut tmin, mut tmax) = (f64::NEG_INFINITY, f64::INFINITY);
                for (o, d, lo, hi) in [(ox, dx, x0, x1), (oy, dy, y0, y1)] {
                    if d.abs() < 1e-12 {
                        if o < lo || o > hi {
                            tmax = f64::NEG_INFINITY;
                        }
                    } else {
                        let (a, b) = ((lo - o) / d, (hi - o) / d);
                        tmin = tmin.max(a.min(b));
                        tmax = tmax.min(a.max(b));
                    }
                }
                if tmin <= tmax {
                    take(tmin);
                }
            }
            _ => {}
        }
    }
    best
}

/// A 270° LiDAR with 811 beams at the given mount (level, 0.3 m up).
fn lidar_scan(shapes: &[Shape], mount: &Pose3, stamp: f64) -> LaserScan {
    let n = 811;
    let angle_min = -0.75 * PI;
    let inc = 1.5 * PI / (n - 1) as f64;
    let ranges = (0..n)
        .map(|i| {
            let a = mount.yaw + angle_min + inc * i as f64;
            cast_2d(shapes, mount.x, mount.y, mount.z, a.cos(), a.sin())
                .map_or(f32::INFINITY, |r| r as f32)
        })
        .collect();
    LaserScan {
        stamp,
        angle_min: angle_min as f32,
        angle_increment: inc as f32,
        range_min: 0.05,
        range_max: 25.0,
        ranges,
    }
}

/// An RGB-D cloud: every shape's surface sampled densely (plus the floor), kept when
/// inside the camera's field of view, in the camera frame. Hidden surfaces may stay: the
/// projection keeps the nearest point per bearing anyway.
fn camera_cloud(shapes: &[Shape], mount: &Pose3, hfov: f64) -> Vec<[f32; 3]> {
    let iso = mount.to_isometry();
    let mut pts = Vec::new();
    let mut push = |x: f64, y: f64, z: f64| {
        let p = iso.inverse_transform_point(&nalgebra::Point3::new(x, y, z));
        if p.x > 0.1 && p.y.atan2(p.x).abs() <= hfov / 2.0 && p.z.atan2(p.x).abs() <= 0.5 {
            pts.push([p.x as f32, p.y as f32, p.z as f32]);
        }
    };
    let step = 0.01;
    for s in shapes {
        match *s {
            Shape::Cyl { x, y, r, z0, z1 } => {
                let na = ((2.0 * PI * r / step).ceil() as usize).max(16);
                let mut z = z0;
                while z <= z1 {
                    for k in 0..na {
                        let a = 2.0 * PI * k as f64 / na as f64;
                        push(x + r * a.cos(), y + r * a.sin(), z);
                    }
                    z += 0.05;
                }
            }
            Shape::Box {
                x0,
                x1,
                y0,
                y1,
                z0,
                z1,
            } => {
                let mut z = z0;
                while z <= z1 + 1e-9 {
                    let mut u = x0;
                    while u <= x1 + 1e-9 {
                        push(u, y0, z);
                        push(u, y1, z);
                        u += step;
                    }
                    let mut v = y0;
                    while v <= y1 + 1e-9 {
                        push(x0, v, z);
                        push(x1, v, z);
                        v += step;
                    }
                    z += 0.02;
                }
            }
        }
    }
    // The floor in front of the robot (must be cut by min_height).
    let mut x = 0.3;
    while x < 3.0 {
        let mut y = -2.5;
        while y < 2.5 {
            push(x, y, 0.0);
            y += 0.05;
        }
        x += 0.05;
    }
    // Invalid depth pixels.
    pts.extend(std::iter::repeat_n([f32::NAN; 3], 500));
    pts
}

fn bearing_span(points: &[(f64, f64)]) -> (f64, f64) {
    let b: Vec<f64> = points.iter().map(|p| p.1.atan2(p.0)).collect();
    (
        b.iter().cloned().fold(f64::INFINITY, f64::min),
        b.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// Output bins whose centre lies strictly inside (lo, hi), with a margin of one bin.
fn bins_in(bins: &AngleBins, lo: f64, hi: f64) -> Vec<usize> {
    (0..bins.n)
        .filter(|&k| {
            let a = bins.angle(k);
            a > lo + bins.increment && a < hi - bins.increment
        })
        .collect()
}

struct Setup {
    merger: ScanMerger,
    shapes: Vec<Shape>,
    lidar: Pose3,
    camera: Pose3,
    bins: AngleBins,
}

fn setup(with_camera: bool) -> Setup {
    let shapes = scene();
    let lidar = Pose3 {
        x: 0.2,
        z: 0.3,
        ..Pose3::default()
    };
    let camera = Pose3 {
        x: 0.1,
        z: 1.1,
        pitch: 0.25,
        ..Pose3::default()
    };
    let mut merger = ScanMerger::new(MergerConfig::default()).unwrap();
    merger
        .add_sensor(SensorConfig::laser("lidar", lidar))
        .unwrap();
    if with_camera {
        let proj = ProjectionConfig {
            min_height: 0.05,
            max_height: 1.8,
            ..ProjectionConfig::default()
        };
        merger
            .add_sensor(SensorConfig::cloud("camera", camera, proj))
            .unwrap();
    }
    let bins = AngleBins::full(-PI, PI / 360.0, "t").unwrap();
    Setup {
        merger,
        shapes,
        lidar,
        camera,
        bins,
    }
}

fn merged(s: &mut Setup, with_camera: bool) -> LaserScan {
    let scan = lidar_scan(&s.shapes, &s.lidar, 1.0);
    s.merger.add_scan("lidar", &scan).unwrap();
    if with_camera {
        let cloud = camera_cloud(&s.shapes, &s.camera, 100f64.to_radians());
        s.merger.add_cloud("camera", &cloud, 1.0).unwrap();
    }
    let out = s.merger.merge(1.0, &NoMotion).unwrap().clone();
    assert!(s.merger.status().sensors.iter().all(|st| st.used));
    out
}

/// Groups consecutive finite bins among `ks` into runs (returns run lengths).
fn runs(out: &LaserScan, ks: &[usize]) -> Vec<usize> {
    let mut runs = vec![];
    let mut cur = 0;
    let mut prev: Option<usize> = None;
    for &k in ks {
        let contiguous = prev.is_some_and(|p| p + 1 == k);
        if out.ranges[k].is_finite() {
            if contiguous && cur > 0 {
                cur += 1
            } else {
                if cur > 0 {
                    runs.push(cur)
                }
                cur = 1
            }
        } else if cur > 0 {
            runs.push(cur);
            cur = 0;
        }
        prev = Some(k);
    }
    if cur > 0 {
        runs.push(cur);
    }
    runs
}

fn table_span() -> (f64, f64) {
    let (x0, _, y0, y1) = TABLE;
    bearing_span(&[(x0, y0), (x0, y1)])
}

#[test]
fn lidar_alone_sees_only_legs_and_pole() {
    let mut s = setup(false);
    let out = merged(&mut s, false);
    // Table: across its whole bearing span, only the four legs (each a few bins wide).
    let (lo, hi) = table_span();
    let ks = bins_in(&s.bins, lo, hi);
    let r = runs(&out, &ks);
    assert_eq!(r.len(), 4, "leg runs {r:?}");
    assert!(r.iter().all(|&n| n <= 5), "legs must be narrow: {r:?}");
    let finite = ks.iter().filter(|&&k| out.ranges[k].is_finite()).count();
    assert!(finite * 3 < ks.len(), "{finite} of {} bins hit", ks.len());
    // Everything else is +inf ("looked, nothing there"), except the few bins right next
    // to a leg that the LiDAR (0.2 m ahead of base_link) cannot see behind the leg from
    // base_link's viewpoint: those are NaN (unknown), never a made-up range.
    for &k in &ks {
        let r = out.ranges[k];
        if r.is_nan() {
            let near_leg = (k.saturating_sub(3)..=k + 3).any(|j| out.ranges[j].is_finite());
            assert!(near_leg, "bin {k} is NaN away from any leg");
        } else {
            assert!(r.is_finite() || r == f32::INFINITY);
        }
    }
    let inf = ks
        .iter()
        .filter(|&&k| out.ranges[k] == f32::INFINITY)
        .count();
    assert!(inf * 4 > ks.len() * 3, "{inf} of {} bins free", ks.len());
    // Lamp: only the pole, at most 3 bins, under the head's span.
    let (lx, ly) = LAMP;
    let d = lx.hypot(ly);
    let half = (LAMP_HEAD_R / d).asin();
    let c = ly.atan2(lx);
    let ks = bins_in(&s.bins, c - half, c + half);
    let r = runs(&out, &ks);
    assert_eq!(r.len(), 1, "pole run {r:?}");
    assert!(r[0] <= 3, "pole must be narrow: {r:?}");
    // Person: two legs with free space between them.
    let (px, py) = PERSON;
    let (lo, hi) = bearing_span(&[(px, py - 0.25), (px, py + 0.25)]);
    let ks = bins_in(&s.bins, lo, hi);
    let r = runs(&out, &ks);
    assert_eq!(r.len(), 2, "two legs expected: {r:?}");
}

#[test]
fn fused_cloud_adds_top_edge_lamp_head_and_body() {
    let mut s = setup(true);
    let out = merged(&mut s, true);
    // Table top: every bin of its span is hit, at the near edge (x = 1.6 in base_link).
    let (lo, hi) = table_span();
    let ks = bins_in(&s.bins, lo, hi);
    assert!(ks.len() > 60);
    for &k in &ks {
        let a = s.bins.angle(k);
        let edge = TABLE.0 / a.cos();
        let r = out.ranges[k] as f64;
        assert!(
            (r - edge).abs() < 0.03,
            "bin {k} at {a:.3} rad: {r} vs top edge {edge}"
        );
    }
    // Lamp head: a continuous boundary across its span, nearer than the pole.
    let (lx, ly) = LAMP;
    let d = lx.hypot(ly);
    let half = (LAMP_HEAD_R / d).asin() * 0.8;
    let c = ly.atan2(lx);
    let ks = bins_in(&s.bins, c - half, c + half);
    assert_eq!(runs(&out, &ks), vec![ks.len()]);
    for &k in &ks {
        assert!(
            (out.ranges[k] as f64) < d - 0.05,
            "head nearer than pole at bin {k}"
        );
    }
    // Person: the torso closes the gap between the legs.
    let (px, py) = PERSON;
    let (lo, hi) = bearing_span(&[(px, py - 0.25), (px, py + 0.25)]);
    let ks = bins_in(&s.bins, lo, hi);
    assert_eq!(runs(&out, &ks), vec![ks.len()]);
    for &k in &ks {
        let r = out.ranges[k] as f64;
        assert!(r < (px - 0.11).hypot(py.abs() + 0.26) && r > px - 0.13);
    }
    // The floor never shows: every return lies on the bearing of an object.
    let spans = [
        table_span(),
        (c - half / 0.8, c + half / 0.8),
        bearing_span(&[(px - 0.12, py - 0.25), (px + 0.12, py + 0.25)]),
    ];
    let mut finite = 0;
    for k in 0..s.bins.n {
        if out.ranges[k].is_finite() {
            finite += 1;
            let a = s.bins.angle(k);
            assert!(
                spans.iter().any(|&(lo, hi)| a > lo - 0.04 && a < hi + 0.04),
                "return at {a:.3} rad ({} m) belongs to no object",
                out.ranges[k]
            );
        }
    }
    assert!(finite > 100);
}
