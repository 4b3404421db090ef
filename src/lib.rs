//! Host package for the workspace benchmarks (see `benches/`).
