#!/usr/bin/env bash
# Sets up everything, then runs every check and test: fmt, clippy, cargo test, ruff, pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source .venv/bin/activate
echo "== cargo fmt";    cargo fmt --all -- --check
echo "== cargo clippy"; cargo clippy --release --workspace --all-targets --quiet -- -D warnings
echo "== cargo test";   cargo test --release --quiet
echo "== ruff";         ruff check python tests scripts && ruff format --check python tests scripts
echo "== pytest";       python -m pytest -q tests
