//! Criterion benchmarks of egm-core's hot paths, on the built-in synthetic world:
//! scan matching, one filter update at 30 and 1000 particles, resampling.
//! (The whole-log benchmark is `scripts/bench_log.sh`.)

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use egm_core::matching::{HillClimbMatcher, PreparedScan, ScanMatcher};
use egm_core::slam::{resample, ResamplingScheme, Slam, SlamConfig};
use egm_core::synthetic::drive;
use egm_core::Pose2;
use rand::SeedableRng;

/// A filter that has mapped the first `scans` scans of the synthetic drive.
fn warmed_filter(particles: usize, scans: usize) -> (Slam, egm_core::synthetic::Drive) {
    let d = drive(1);
    let mut cfg = SlamConfig::preset("egm").expect("preset");
    cfg.particles = particles;
    let mut slam = Slam::new(cfg).expect("config");
    for i in 0..scans {
        slam.process(d.odom[i], &d.scans[i], &Pose2::IDENTITY)
            .expect("process");
    }
    (slam, d)
}

fn scan_matching(c: &mut Criterion) {
    let (slam, d) = warmed_filter(1, 300);
    let grid = &slam.particles()[0].map;
    let scan = PreparedScan::new(&d.scans[300], &Pose2::IDENTITY, 30.0, 0.05, 0, 0.0);
    let matcher = HillClimbMatcher::default();
    let guess = slam.best_pose().compose(&Pose2::new(0.03, -0.02, 0.01));
    c.bench_function("scan_match/hill_climb_180_beams", |b| {
        b.iter(|| matcher.refine(grid, &scan, guess))
    });
}

fn filter_update(c: &mut Criterion) {
    let mut g = c.benchmark_group("filter_update");
    g.sample_size(10);
    for particles in [30, 1000] {
        let (slam, d) = warmed_filter(particles, 300);
        // Travel far enough from scan 300 that the next scan triggers an update.
        let k = (301..d.scans.len())
            .find(|&k| d.odom[k].relative_to(&d.odom[300]).translation_norm() > 1.05)
            .expect("a scan 1 m on");
        g.bench_function(format!("{particles}_particles"), |b| {
            b.iter_batched(
                || slam.clone(),
                |mut s| {
                    s.process(d.odom[k], &d.scans[k], &Pose2::IDENTITY)
                        .expect("update")
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn resampling(c: &mut Criterion) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let w: Vec<f64> = (0..1000)
        .map(|i| ((i * 7919) % 1000) as f64 + 1.0)
        .collect();
    let sum: f64 = w.iter().sum();
    let w: Vec<f64> = w.iter().map(|x| x / sum).collect();
    for scheme in [
        ResamplingScheme::Systematic,
        ResamplingScheme::Multinomial,
        ResamplingScheme::Residual,
    ] {
        c.bench_function(&format!("resample/{scheme:?}_1000"), |b| {
            b.iter(|| resample(scheme, &w, 1000, &mut rng))
        });
    }
}

criterion_group!(benches, scan_matching, filter_update, resampling);
criterion_main!(benches);
