"""The paper's experiments (§4.2–§5) as sweeps of missions, and their reports beside the
paper's printed numbers (`paper_data`).

| experiment | cells (× seeds) | tables | figure |
|---|---|---|---|
| `setups` | complex × {AS, FB_CL, LRFB_C, FB_L}, egm | 1, 2 | 9 |
| `environments` | 3 offices × {egm, gm, graph}, AS; egm: the L row too | 3, 4 | 11 |
| `hexagon` | hexagon × {egm, gm}, F_CL, 1000 SLAM particles, mapping | 5 | 10 |
| `conditions` | hexagon × CONDITIONS × {egm, gm}, 100 particles | conditions sweep | conditions |
| `paper` | all four | 1–5 | 9–11 |

Every cell is one `Mission` run by `egm_py.sweep.run_sweep` (local pool or Ray), appended
to `OUT/runs.csv` as it finishes; a rerun only runs the cells that are missing. Each cell
also leaves `OUT/runs/<mission>/run.npz` (true and estimated trajectories per
phase, and for the hexagon the SLAM particles at every filter update) for the figures.
Tables are Markdown (`OUT/tables.md`) and CSV (`OUT/tableN.csv`); values are the mean ±
95% confidence half-width over seeds with the number of runs, the paper's value and the
difference beside them, and egm vs gm comes with a paired test on the same seeds.
The hexagon is the paper's (segments 2.0, 2.5, 1.0, 1.5, 3.2, 3.8 m), driven by F_CL (one
RGB-D camera, one LiDAR) with the SLAM particles spread at the start.
`report.write_doc` (`egm experiment report --runs ... --doc docs/paper.md`) makes the
page.

Modules: `design` (names, cells, conditions), `task` (one cell: a mission and its
metrics, the paper's metrics), `localize` (the L row), `paper_data` (the paper's
numbers), `tables` (Tables 1–5, the sweep), `figures` (Figures 9–11), `report` (run,
report, docs/paper.md).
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
from egm_py.experiments.report import read_runs, report, run, write_doc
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
    "read_runs",
    "report",
    "run",
    "run_dir",
    "write_doc",
]
