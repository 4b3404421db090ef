#!/usr/bin/env bash
# Sets up a local virtualenv (.venv) with pinned tools and builds the egm extension into it.
# Idempotent: rerunning only rebuilds what changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
source .venv/bin/activate
stamp=.venv/.requirements-installed
if [ ! -f "$stamp" ] || [ requirements-dev.txt -nt "$stamp" ]; then
  python -m pip install --quiet --upgrade pip==24.3.1
  python -m pip install --quiet -r requirements-dev.txt
  touch "$stamp"
fi
# The optional ROS 2 part (Python 3.11 only; skipped with a message otherwise or with EGM_ROS2=0).
bash scripts/setup_ros2.sh .venv
# One profile (release) for the extension, the Rust tests and the benchmarks.
maturin develop --release --quiet 2>&1 | grep -v "^📦\|^🔗\|^🐍" || true
python -c "import egm_py._egm" # fails loudly if the build did not land
