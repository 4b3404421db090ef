#!/usr/bin/env bash
# Sets up everything, then runs the main job on the built-in scenario (no downloads, no
# datasets): map the moderate office with all sensors (AS) and Enhanced GMapping, then
# localize with AMCL on that map and drive P0…P9. Tables, map and plots → results/mission/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/egm mission --scenario moderate --setup AS --mapper egm --out results/mission "$@"
