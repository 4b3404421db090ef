"""How much room each leg's reference path (the shortest collision-free path, the
denominator of distance / shortest) leaves, on the true world and on the maps a robot
plans on: per leg, the least clearance beyond the robot's disc along it on the true
footprints, on the true world rasterized at the given cell sizes (a perfect map), and,
with `--maps`, on each saved SLAM map (`DIR/seed*/map.yaml`, as `nav_seeds.py --maps`
writes them). A negative figure means the map's occupied cells overlap the disc there: no
planner on that map can take the reference's way.

    python scripts/reference_gaps.py --scenario complex --maps /tmp/maps_as
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from egm_py import read_map
from egm_py.mission import Mission, MissionConfig, grid_clearance, narrowest, shortest_paths
from egm_py.mission.reference import densify, path_length


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="complex")
    p.add_argument("--maps", type=Path, help="folder of seed*/map.yaml")
    p.add_argument("--resolutions", default="0.05,0.025", help="perfect maps' cell sizes (m)")
    a = p.parse_args(argv)
    mission = Mission(MissionConfig(scenario=a.scenario, setup="AS"))
    world = mission.make_world(0)
    r = world.robot_size[0]
    goals = mission.goals(world)
    paths = shortest_paths(world, goals)
    names = ["home→P0"] + [f"P{i}→P{i + 1}" for i in range(len(goals) - 1)]
    points = [None if q is None else densify(q) for q in paths]
    try:
        resolutions = [float(x) for x in a.resolutions.split(",")]
    except ValueError:
        p.error(f"--resolutions: not a list of numbers: {a.resolutions!r}")
    perfect = [world.occupancy(resolution=res) for res in resolutions]
    maps = []
    if a.maps is not None:
        files = sorted(a.maps.glob("seed*/map.yaml"))
        if not files:
            p.error(f"--maps {a.maps}: no seed*/map.yaml in it")
        maps = [read_map(f) for f in files]
    head = ["leg", "length (m)", "true (cm)"]
    head += [f"perfect {x * 100:g} cm cells" for x in resolutions]
    if maps:
        head += [f"SLAM maps: median [min, max] (cm) of {len(maps)}", "maps < 0"]
    print("Least clearance beyond the robot's disc along each leg's reference path")
    print("| " + " | ".join(head) + " |")
    print("|---|" + "---:|" * (len(head) - 1))
    for name, path, pts in zip(names, paths, points, strict=True):
        if pts is None:
            print(f"| {name} | no path |" + " |" * (len(head) - 2))
            continue
        cells = [f"{path_length(path):.2f}", f"{narrowest(world, path) * 100:+.1f}"]
        cells += [f"{(grid_clearance(m, pts).min() - r) * 100:+.1f}" for m in perfect]
        if maps:
            v = [(grid_clearance(m, pts).min() - r) * 100 for m in maps]
            cells.append(f"{statistics.median(v):+.1f} [{min(v):+.1f}, {max(v):+.1f}]")
            cells.append(f"{sum(x < 0 for x in v)}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
