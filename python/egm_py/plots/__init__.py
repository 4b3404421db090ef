"""Every figure egm draws, and the only package that imports matplotlib.

`style` holds what the figures share: the headless Agg backend (`pyplot()`), the colours
of truth, estimate, map, waypoints, paths, particles and collisions, the map raster and
`save(fig, path)`, which writes through `egm_py.atomic.replacing` so a figure is never
left half written. `runs` draws single runs (`egm demo`, `egm mission`, `egm view --static`),
`world` the simulated world from above (`egm world`), `experiments` the experiment
figures. The other modules gather the numbers and call these functions with plain arrays.
"""

from __future__ import annotations

from egm_py.plots.experiments import (
    desk_maps,
    environment_bars,
    paired_differences,
    particle_clouds,
    setups_heatmap,
    setups_trajectories,
)
from egm_py.plots.runs import (
    demo_trajectories,
    errors_over_time,
    mission_map,
    mission_trajectory,
    particle_snapshots,
    phase_map,
)
from egm_py.plots.style import save
from egm_py.plots.world import top_view, world_background

__all__ = [
    "demo_trajectories",
    "desk_maps",
    "environment_bars",
    "errors_over_time",
    "mission_map",
    "mission_trajectory",
    "paired_differences",
    "particle_clouds",
    "particle_snapshots",
    "phase_map",
    "save",
    "setups_heatmap",
    "setups_trajectories",
    "top_view",
    "world_background",
]
