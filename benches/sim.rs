//! Simulator benchmarks: the whole complex world with setup AS (2 LiDARs 811 beams 15 Hz,
//! 4 cameras 160×120 10 Hz), and its parts, to show where the time goes.
//! Prints the real-time factor (simulated seconds per wall second).

use criterion::{criterion_group, criterion_main, Criterion};
use egm_sim::scenario::scenarios_dir;
use egm_sim::World;
use rand::SeedableRng;
use std::time::Instant;

fn complex(setup: &str) -> World {
    World::from_file(scenarios_dir().join("complex.toml"), setup, 0).expect("complex world")
}

/// Drives a gentle S-curve through the main aisle for `secs` simulated seconds.
fn run(w: &mut World, secs: f64) -> usize {
    let dt = 0.05;
    let mut n = 0;
    let steps = (secs / dt).round() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        w.step(0.4, 0.3 * (0.5 * t).sin(), dt).expect("step");
        n += w.read_sensors().len();
    }
    n
}

fn real_time_factor() {
    for setup in ["AS", "FB_L"] {
        let mut w = complex(setup);
        let secs = 20.0;
        let t0 = Instant::now();
        let readings = run(&mut w, secs);
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "complex + {setup}: {secs} s simulated in {wall:.3} s wall = {:.1}x real time ({readings} readings)",
            secs / wall
        );
    }
}

fn bench(c: &mut Criterion) {
    real_time_factor();
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    g.bench_function("complex_AS_1s", |b| {
        let mut w = complex("AS");
        b.iter(|| run(&mut w, 1.0))
    });
    g.bench_function("complex_physics_only_1s", |b| {
        let mut w = World::new(
            egm_sim::Scenario::from_file(scenarios_dir().join("complex.toml")).expect("load"),
            egm_sim::SensorSetup::none(),
            egm_sim::WorldConfig::default(),
            0,
        )
        .expect("world");
        b.iter(|| run(&mut w, 1.0))
    });
    g.bench_function("complex_FB_L_1s", |b| {
        let mut w = complex("FB_L");
        b.iter(|| run(&mut w, 1.0))
    });
    g.bench_function("complex_LRFB_C_1s", |b| {
        let mut w = complex("LRFB_C");
        b.iter(|| run(&mut w, 1.0))
    });
    // One sensor frame alone, from the home pose of the complex world.
    let mut w = complex("FB_L");
    let geoms = w.geoms().to_vec();
    let pose = w.scenario().home;
    let setup = egm_sim::SensorSetup::by_name("AS").expect("AS");
    let rng = || rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut cam = egm_sim::camera::Camera::new(setup.cameras[0].clone(), rng()).expect("camera");
    g.bench_function("camera_frame_160x120", |b| {
        b.iter(|| cam.capture(&geoms, &pose).len())
    });
    let quiet = egm_sim::CameraConfig {
        depth_noise_k: 0.0,
        invalid_prob: 0.0,
        ..setup.cameras[0].clone()
    };
    let mut cam = egm_sim::camera::Camera::new(quiet, rng()).expect("camera");
    g.bench_function("camera_frame_160x120_noiseless", |b| {
        b.iter(|| cam.capture(&geoms, &pose).len())
    });
    let mut lidar = egm_sim::lidar::Lidar::new(setup.lidars[0].clone(), rng()).expect("lidar");
    g.bench_function("lidar_scan_811", |b| {
        b.iter(|| lidar.capture(&geoms, &pose, 0.0).len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
