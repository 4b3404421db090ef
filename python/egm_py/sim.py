"""The simulated world (egm-sim) from Python, and its top view.

`World.from_file(path, setup="AS", seed=0)` loads a scenario; `step(v, w, dt)` drives;
`read_sensors()` returns the readings produced meanwhile (dicts: a LiDAR's `scan` is a
`LaserScan`, a camera's `points` an (n, 3) array in the camera frame with x forward, y left,
z up); `true_pose`, `odom_pose`, `contacts` (`Contact` records), `time` tell the rest;
`occupancy()` is a `GridMap`.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from egm_py._egm import SENSOR_SETUPS, World

__all__ = ["SENSOR_SETUPS", "Contact", "World", "WorldState", "render_top_view", "scenario_path"]


class Contact(NamedTuple):
    """A contact the robot started: at `time` (s), with `part` of `object` of type `kind`;
    `approach` (m/s) is the robot's speed toward the part then (0 or less: it stood or
    moved away, and a walker closed the gap)."""

    time: float
    object: str
    kind: str
    part: str
    approach: float = 0.0


class WorldState(NamedTuple):
    """`World.state`: the clock (s) and the robot's true and wheel-odometry poses (x, y, θ),
    read in one call."""

    time: float
    true_pose: tuple[float, float, float]
    odom_pose: tuple[float, float, float]


#: The shipped scenarios: package data (the repository's `scenarios/` links here), so an
#: installed wheel finds its worlds.
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


def scenario_path(name_or_path: str) -> Path:
    """A scenario by name (simple, moderate, complex) or by path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.toml"


def render_top_view(world: World, out: str | Path, dpi: int = 110) -> Path:
    """Draws the world from above into the image file `out` (`egm_py.plots.top_view`: parts
    coloured by the top of their height band, walls dark, objects that appear later
    hatched, walkers with their current place, home and P0..P9)."""
    from egm_py import plots

    return plots.top_view(world, out, dpi=dpi)
