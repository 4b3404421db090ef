//! One merge cycle of the paper's sensor set (issue 3): 2 LiDARs × 811 beams + 4 RGB-D
//! clouds of 320×240 points, including the projection of the clouds and a filter chain.
//! Target ≤ 3 ms on one core. Also the projection of one cloud alone.
use criterion::{criterion_group, criterion_main, Criterion};
use egm_core::fusion::{
    CloudProjector, FilterConfig, MergerConfig, NoMotion, ProjectionConfig, ScanMerger,
    SensorConfig,
};
use egm_core::geometry::Pose3;
use egm_core::LaserScan;
use std::f64::consts::{FRAC_PI_2, PI};
use std::hint::black_box;

/// A room x ∈ [-3.5, 4.2], y ∈ [-2.8, 3.1], floor z = 0, ceiling z = 2.6.
fn cast(o: [f64; 3], d: [f64; 3]) -> f64 {
    let mut t = f64::INFINITY;
    for (axis, lo, hi) in [(0, -3.5, 4.2), (1, -2.8, 3.1), (2, 0.0, 2.6)] {
        if d[axis] > 1e-12 {
            t = t.min((hi - o[axis]) / d[axis]);
        } else if d[axis] < -1e-12 {
            t = t.min((lo - o[axis]) / d[axis]);
        }
    }
    t
}

fn lidar(mount: &Pose3) -> LaserScan {
    let inc = 1.5 * PI / 810.0;
    let ranges = (0..811)
        .map(|i| {
            let a = mount.yaw - 0.75 * PI + inc * i as f64;
            cast([mount.x, mount.y, mount.z], [a.cos(), a.sin(), 0.0]) as f32
        })
        .collect();
    LaserScan {
        stamp: 0.0,
        angle_min: (-0.75 * PI) as f32,
        angle_increment: inc as f32,
        range_min: 0.05,
        range_max: 25.0,
        ranges,
    }
}

/// 320×240 depth image as points in the camera frame, 3 % invalid pixels.
fn cloud(mount: &Pose3) -> Vec<[f32; 3]> {
    let (w, h) = (320usize, 240usize);
    let iso = mount.to_isometry();
    let (tx, ty) = (
        (87f64.to_radians() / 2.0).tan(),
        (58f64.to_radians() / 2.0).tan(),
    );
    let mut pts = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            if (u * 7 + v * 13) % 33 == 0 {
                pts.push([f32::NAN; 3]);
                continue;
            }
            let dy = -((u as f64 + 0.5) / w as f64 - 0.5) * 2.0 * tx;
            let dz = -((v as f64 + 0.5) / h as f64 - 0.5) * 2.0 * ty;
            let ds = nalgebra::Vector3::new(1.0, dy, dz).normalize();
            let db = iso.rotation * ds;
            let p = ds * cast([mount.x, mount.y, mount.z], [db.x, db.y, db.z]);
            pts.push([p.x as f32, p.y as f32, p.z as f32]);
        }
    }
    pts
}

fn rig() -> (ScanMerger, Vec<LaserScan>, Vec<Vec<[f32; 3]>>) {
    let mut m = ScanMerger::new(MergerConfig::default()).expect("merger");
    let lidars = [("front", 0.25, 0.0), ("rear", -0.25, PI)];
    let mut scans = vec![];
    for (id, x, yaw) in lidars {
        let mount = Pose3 {
            x,
            z: 0.3,
            yaw,
            ..Pose3::default()
        };
        let mut cfg = SensorConfig::laser(id, mount);
        cfg.filters = vec![
            FilterConfig::RangeClip(Default::default()),
            FilterConfig::SpatialAverage(Default::default()),
        ];
        m.add_sensor(cfg).expect("lidar");
        scans.push(lidar(&mount));
    }
    let mut clouds = vec![];
    for (k, yaw) in [0.0, FRAC_PI_2, PI, -FRAC_PI_2].into_iter().enumerate() {
        let mount = Pose3 {
            z: 1.0,
            pitch: 0.3,
            yaw,
            ..Pose3::default()
        };
        let mut cfg = SensorConfig::cloud(format!("cam{k}"), mount, ProjectionConfig::default());
        cfg.filters = vec![FilterConfig::Median(Default::default())];
        m.add_sensor(cfg).expect("camera");
        clouds.push(cloud(&mount));
    }
    (m, scans, clouds)
}

const CAMS: [&str; 4] = ["cam0", "cam1", "cam2", "cam3"];

fn cycle(m: &mut ScanMerger, scans: &mut [LaserScan], clouds: &[Vec<[f32; 3]>], t: f64) {
    for (scan, id) in scans.iter_mut().zip(["front", "rear"]) {
        scan.stamp = t;
        m.add_scan(id, scan).expect("scan");
    }
    for (cl, id) in clouds.iter().zip(CAMS) {
        m.add_cloud(id, cl, t - 0.01).expect("cloud");
    }
    let out = m.merge(t, &NoMotion).expect("merge");
    black_box(out.ranges[0]);
}

/// CPU time of this thread (ns): unlike wall time it does not count the time other
/// processes on a shared machine hold the core.
fn thread_cpu_ns() -> Option<u64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes the timespec we own.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

fn merge_cycle(c: &mut Criterion) {
    let (mut m, mut scans, clouds) = rig();
    let mut t = 0.0;
    cycle(&mut m, &mut scans, &clouds, t);
    let used = m.status().used;
    assert_eq!(used, 6, "all six sensors must be in the benchmarked merge");
    c.bench_function("fusion/merge_cycle_2x811_4x320x240", |b| {
        b.iter(|| {
            t += 0.1;
            cycle(&mut m, &mut scans, &clouds, t);
        })
    });
    if thread_cpu_ns().is_some() {
        c.bench_function("fusion/merge_cycle_2x811_4x320x240_cpu_time", |b| {
            b.iter_custom(|iters| {
                let start = thread_cpu_ns().unwrap_or(0);
                for _ in 0..iters {
                    t += 0.1;
                    cycle(&mut m, &mut scans, &clouds, t);
                }
                std::time::Duration::from_nanos(thread_cpu_ns().unwrap_or(0).saturating_sub(start))
            })
        });
    }
}

/// CPU-time figure of a closure (see [`thread_cpu_ns`]).
fn bench_cpu(c: &mut Criterion, name: &str, mut f: impl FnMut()) {
    if thread_cpu_ns().is_none() {
        return;
    }
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let start = thread_cpu_ns().unwrap_or(0);
            for _ in 0..iters {
                f();
            }
            std::time::Duration::from_nanos(thread_cpu_ns().unwrap_or(0).saturating_sub(start))
        })
    });
}

/// The union step alone (six sensors' data already in, filtered and projected).
fn merge_only(c: &mut Criterion) {
    let (mut m, mut scans, clouds) = rig();
    cycle(&mut m, &mut scans, &clouds, 1.0);
    bench_cpu(c, "fusion/merge_only_6_sensors_cpu_time", || {
        black_box(m.merge(1.0, &NoMotion).expect("merge").ranges[0]);
    });
}

fn projection_only(c: &mut Criterion) {
    let mount = Pose3 {
        z: 1.0,
        pitch: 0.3,
        ..Pose3::default()
    };
    let pts = cloud(&mount);
    let mut p = CloudProjector::new(ProjectionConfig::default(), mount).expect("projector");
    let mut out = p.project(&pts, 0.0);
    c.bench_function("fusion/project_320x240", |b| {
        b.iter(|| {
            p.project_into(black_box(&pts), 0.0, &mut out);
            black_box(out.ranges[0]);
        })
    });
    bench_cpu(c, "fusion/project_320x240_cpu_time", || {
        p.project_into(black_box(&pts), 0.0, &mut out);
        black_box(out.ranges[0]);
    });
}

criterion_group!(benches, merge_cycle, merge_only, projection_only);
criterion_main!(benches);
