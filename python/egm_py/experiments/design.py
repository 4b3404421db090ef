"""The experiments' design: their names, the cells (parameters × seeds) of each, and where
a cell leaves its artifacts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from egm_py.sweep import Cell

#: Bump when a change alters results: it goes into every cell's config hash.
VERSION = "6"
SETUPS = ("AS", "FB_CL", "LRFB_C", "FB_L")
ENVIRONMENTS = ("simple", "moderate", "complex")
#: The filters compared throughout, and the graph back end (the graph-based peer where the
#: paper ran RTAB-Map) in Tables 3-4.
MAPPERS = ("egm", "gm")
ENV_MAPPERS = ("egm", "gm", "graph")
#: The mappers whose maps Table 3's L row localizes on: EGM's (the paper's 0 m, from a
#: known pose) and the graph back end's, where the paper's RTAB-Map needed 3–13 m.
LOCALIZE_MAPPERS = ("egm", "graph")
NAMES = ("setups", "environments", "hexagon", "conditions")
#: The real Tiago of Table 5: one RGB-D camera and one LiDAR (egm_sim setup F_CL).
HEXAGON_SETUP = "F_CL"

#: The conditions sweep (where do adaptive resampling and low-weight jitter matter?): the
#: hexagon of Table 5 with fewer particles, all starting at the start pose (GMapping's
#: start: a random start offset is not observable in SLAM and would add a variance of
#: its own to every condition), and one thing changed per condition. Each is (name,
#: what it changes, MissionConfig overrides); "spread" takes Options.hexagon_spread.
CONDITIONS: tuple[tuple[str, str, dict], ...] = (
    ("base", "Table 5's hexagon, the sweep's particle count, all at the start pose", {}),
    ("spread", 'the particles start spread as in Table 5 ("initialised randomly")', {}),
    ("particles-30", "30 particles", {"particles": 30}),
    (
        "odometry-x10",
        "wheel odometry 10× noisier (variances α1…α4 ×10) and its scale errors ×4 (2 %)",
        {
            "world_config": {
                "odometry": {
                    "alpha1": 5e-3,
                    "alpha2": 2e-4,
                    "alpha3": 1e-3,
                    "alpha4": 1e-4,
                    "scale_trans": 0.02,
                    "scale_rot": 0.02,
                }
            }
        },
    ),
    (
        "feature-poor",
        "SLAM uses returns within 2.0 m only: on most of the hexagon's sides little is in"
        " range but the column and a wall",
        {"slam_config": {"usable_range": 2.0}},
    ),
    (
        "kidnap",
        "at t = 20 s the odometry SLAM receives jumps 0.3 m forward, 0.2 m left and 0.2 rad"
        " (the robot does not move so)",
        {"kidnap": [20.0, 0.3, 0.2, 0.2]},
    ),
)
CONDITION_NAMES = tuple(c[0] for c in CONDITIONS)


@dataclasses.dataclass
class Options:
    """What `egm experiment` may change about the cells."""

    seeds: int = 3
    first_seed: int = 0
    #: Drive only the first N waypoints (quick runs; None = all).
    waypoints: int | None = None
    #: SLAM particles of the hexagon experiment (Table 5).
    hexagon_particles: int = 1000
    #: The particles' initial spread in the hexagon (σ_xy m, σ_θ rad): Table 5's 1000
    #: particles "initialised randomly" (the paper gives no spread; this is ours).
    hexagon_spread: tuple[float, float] = (0.3, 0.1)
    #: SLAM particles of the conditions sweep (CPU: ~80 s per run at 1000).
    sweep_particles: int = 100
    #: The conditions to sweep (None = all of CONDITIONS).
    conditions: tuple[str, ...] | None = None
    #: The mappers of Tables 3-4.
    env_mappers: tuple[str, ...] = ENV_MAPPERS
    #: Also measure the time and distance AMCL needs to localize from an unknown start
    #: (Table 3's L row) in the environments experiment.
    localize: bool = True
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
            | ({"localize": True} if opt.localize and m in LOCALIZE_MAPPERS else {})
            for e in ENVIRONMENTS
            for m in opt.env_mappers
        ]
    elif name == "hexagon":
        grid = [hexagon_params(m, opt.hexagon_particles, opt) for m in MAPPERS]
    elif name == "conditions":
        chosen = opt.conditions or CONDITION_NAMES
        unknown = sorted(set(chosen) - set(CONDITION_NAMES))
        if unknown:
            raise ValueError(
                f"conditions = {', '.join(unknown)}: expected some of {', '.join(CONDITION_NAMES)}"
            )
        grid = []
        for cname, _what, over in CONDITIONS:
            if cname not in chosen:
                continue
            for m in MAPPERS:
                p = hexagon_params(m, opt.sweep_particles, opt)
                slam = dict(over.get("slam_config", {}))
                if cname != "spread":
                    slam.pop("initial_spread", None)
                else:
                    slam["initial_spread"] = p["slam_config"]["initial_spread"]
                grid.append({**p, **over, "slam_config": slam, "condition": cname})
    else:
        raise ValueError(f"experiment = {name!r}: expected paper or one of {', '.join(NAMES)}")
    seeds = range(opt.first_seed, opt.first_seed + opt.seeds)
    # Seed-major: an interrupted sweep leaves whole seeds (every method paired).
    return [Cell(name, {**g, **base}, s) for s in seeds for g in grid]


def hexagon_params(mapper: str, particles: int, opt: Options) -> dict:
    """Table 5 as the paper ran it: the hexagon mapped (no navigation phase) by the one
    camera + one LiDAR setup with `particles` spread at the start."""
    sxy, sth = opt.hexagon_spread
    return {
        "scenario": "hexagon",
        "setup": HEXAGON_SETUP,
        "mapper": mapper,
        "particles": particles,
        "navigate": False,
        "slam_config": {"initial_spread": {"sigma_xy": sxy, "sigma_theta": sth}},
    }


def run_dir(artifacts: str | Path, params: dict, seed: int) -> Path:
    """Where a cell leaves its run.npz (cells of the same mission share it)."""
    p = params
    wp = "" if p.get("waypoints") is None else f"-w{p['waypoints']}"
    cond = f"-{p['condition']}" if p.get("condition") else ""
    name = f"{p['scenario']}-{p['setup']}-{p['mapper']}-p{p['particles']}{wp}{cond}-s{seed}"
    return Path(artifacts) / name
