//! The long fuzz run of every parser (issue 15): `cargo run --release --example
//! fuzz_parsers -- [INPUTS_PER_PARSER (100000)] [SEED (1)] [EXTRA SEED FILES...]`.
//! Prints per parser the inputs, accepted/rejected counts, panics and the slowest input;
//! saves panicking inputs under target/fuzz-findings/. Exit status 1 on any panic, 3 on a
//! hang (an input running longer than 10 s).

use egm_benches::fuzz::{fuzz, targets};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut extra: Vec<PathBuf> = ["simple", "moderate", "complex", "hexagon"]
        .iter()
        .map(|s| repo.join("scenarios").join(format!("{s}.toml")))
        .collect();
    extra.extend(args.iter().skip(2).map(PathBuf::from));
    let findings = repo.join("target").join("fuzz-findings");
    std::panic::set_hook(Box::new(|_| {}));
    let mut total_panics = 0;
    println!("parser          inputs  accepted  rejected  panics  slowest_ms  wall_s");
    for t in targets(&extra) {
        let t0 = Instant::now();
        let r = fuzz(&t, n, seed, Duration::from_secs(10), Some(&findings));
        println!(
            "{:<14} {:>7} {:>9} {:>9} {:>7} {:>11.2} {:>7.1}",
            t.name,
            r.inputs,
            r.accepted,
            r.rejected,
            r.panics,
            r.slowest_s * 1e3,
            t0.elapsed().as_secs_f64()
        );
        for f in &r.findings {
            println!("    {f}");
        }
        total_panics += r.panics;
    }
    println!(
        "seeds per parser: built-in + {} extra files; seed {seed}",
        extra.len()
    );
    if total_panics > 0 {
        std::process::exit(1);
    }
}
