#!/usr/bin/env bash
# Whole-log benchmark: maps a CARMEN log with the Rust core only and prints wall time,
# real-time factor, peak memory and (with a relations file) the relations metric.
#   bash scripts/bench_log.sh ../shared/datasets/intel/intel.clf ../shared/datasets/intel/intel.relations --particles 30 --seed 1
# RAYON_NUM_THREADS=1 measures one core.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet -p egm-core --example map_log
exec ./target/release/examples/map_log "$@"
