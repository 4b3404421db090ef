"""The experiments' design: their names, the cells (parameters × seeds) of each, and where
a cell leaves its artifacts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from egm_py.sweep import Cell

#: Bump when a change alters results: it goes into every cell's config hash.
VERSION = "5"
SETUPS = ("AS", "FB_CL", "LRFB_C", "FB_L")
ENVIRONMENTS = ("simple", "moderate", "complex")
MAPPERS = ("egm", "gm")
NAMES = ("setups", "environments", "hexagon")


@dataclasses.dataclass
class Options:
    """What `egm experiment` may change about the cells."""

    seeds: int = 3
    first_seed: int = 0
    #: Drive only the first N waypoints (quick runs; None = all).
    waypoints: int | None = None
    #: SLAM particles of the hexagon experiment (Table 5).
    hexagon_particles: int = 1000
    #: Environment of the sensor-setup experiment (Tables 1, 2).
    setups_scenario: str = "complex"


def cells(name: str, opt: Options, artifacts: Path) -> list[Cell]:
    """The cells of one experiment (`setups`, `environments` or `hexagon`)."""
    base = {"waypoints": opt.waypoints, "_artifacts": str(artifacts)}
    if name == "setups":
        grid = [
            {"scenario": opt.setups_scenario, "setup": s, "mapper": "egm", "particles": 30}
            for s in SETUPS
        ]
    elif name == "environments":
        grid = [
            {"scenario": e, "setup": "AS", "mapper": m, "particles": 30}
            for e in ENVIRONMENTS
            for m in MAPPERS
        ]
    elif name == "hexagon":
        grid = [
            {
                "scenario": "hexagon",
                "setup": "AS",
                "mapper": m,
                "particles": opt.hexagon_particles,
                "navigate": False,
            }
            for m in MAPPERS
        ]
    else:
        raise ValueError(f"experiment = {name!r}: expected paper or one of {', '.join(NAMES)}")
    seeds = range(opt.first_seed, opt.first_seed + opt.seeds)
    return [Cell(name, {**g, **base}, s) for g in grid for s in seeds]


def run_dir(artifacts: str | Path, params: dict, seed: int) -> Path:
    """Where a cell leaves its run.npz (cells of the same mission share it)."""
    p = params
    wp = "" if p.get("waypoints") is None else f"-w{p['waypoints']}"
    name = f"{p['scenario']}-{p['setup']}-{p['mapper']}-p{p['particles']}{wp}-s{seed}"
    return Path(artifacts) / name
