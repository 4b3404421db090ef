"""The paper's experiments (§4.2–§5) as sweeps of missions, and their reports.

| experiment | cells (× seeds) | tables | figure |
|---|---|---|---|
| `setups` | complex × {AS, FB_CL, LRFB_C, FB_L}, egm | 1 distance, 2 time | 9 |
| `environments` | {simple, moderate, complex} × {egm, gm}, AS | 3 distance, 4 time/CPU | 11 |
| `hexagon` | hexagon × {egm, gm}, 1000 SLAM particles, mapping | 5 | 10 |
| `paper` | all three | 1–5 | 9–11 |

Every cell is one `Mission` run by `egm_py.sweep.run_sweep` (local pool or Ray), appended
to `OUT/runs.csv` as it finishes; a rerun only runs the cells that are missing. Each cell
also leaves `OUT/runs/<mission>/run.npz` (true and estimated trajectories per
phase, and for the hexagon the SLAM particles at every filter update) for the figures.
Tables are Markdown (`OUT/tables.md`) and CSV (`OUT/tableN.csv`); values are the mean ±
95% confidence half-width over seeds with the number of runs, and egm vs gm comes with a
paired test on the same seeds.

Modules: `design` (names, cells), `task` (one cell: a mission and its metrics), `tables`
(Tables 1–5), `figures` (Figures 9–11), `report` (run + report).
"""

from egm_py.experiments.design import (
    ENVIRONMENTS,
    MAPPERS,
    NAMES,
    SETUPS,
    VERSION,
    Options,
    cells,
    run_dir,
)
from egm_py.experiments.report import report, run
from egm_py.experiments.task import (
    LIDAR_PLANE,
    collision_points,
    experiment_task,
    overhang_collisions,
    overhang_recall,
)

__all__ = [
    "ENVIRONMENTS",
    "LIDAR_PLANE",
    "MAPPERS",
    "NAMES",
    "SETUPS",
    "VERSION",
    "Options",
    "cells",
    "collision_points",
    "experiment_task",
    "overhang_collisions",
    "overhang_recall",
    "report",
    "run",
    "run_dir",
]
