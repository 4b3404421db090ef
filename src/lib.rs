//! Host package for the workspace benchmarks (see `benches/`) and the parsers' mutation
//! fuzzer ([`fuzz`], long run: `cargo run --release --example fuzz_parsers`).

pub mod fuzz;
