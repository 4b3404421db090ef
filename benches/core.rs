//! Criterion benchmarks of egm-core's hot paths.
use criterion::{criterion_group, criterion_main, Criterion};

fn placeholder(c: &mut Criterion) {
    c.bench_function("pose_compose", |b| {
        let p = egm_core::Pose2::new(1.0, 2.0, 0.3);
        b.iter(|| std::hint::black_box(p).compose(&p))
    });
}

criterion_group!(benches, placeholder);
criterion_main!(benches);
