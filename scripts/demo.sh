#!/usr/bin/env bash
# Sets up everything, then runs the main job on built-in data (no downloads, no datasets).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/egm demo --out results/demo "$@"
