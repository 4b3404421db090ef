"""`egm ros2 bringup --scenario moderate --setup AS`: a whole mapping mission over ROS 2.

Starts `sim` (autopilot along the mission's reference tour), `fuse` (every sensor of the
setup, the mission's height band and ranges) and `slam` (the mission's SLAM settings) as
three processes on one DDS domain (loopback), waits for the tour to end, stops SLAM (which
writes its map and trajectory) and scores the map against the world's true occupancy
(`map_quality`), beside the in-process mission's map with `--compare`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from egm_py.ros2 import core

CAMERA_RANGE = 4.5  # the mission's camera_range (m)
MERGED_RANGE = 25.0  # the mission's merged-scan range (m)


def register_args(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.splitlines()[0]
    p.add_argument("--scenario", default="moderate")
    p.add_argument("--setup", default="AS", choices=core.SENSOR_SETUPS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--waypoints", type=int, default=0, help="tour only the first N (0: all)")
    p.add_argument("--rtf", type=float, default=1.0, help="simulated s per wall s")
    p.add_argument("--out", default="out/ros2_bringup")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: env)")
    p.add_argument("--timeout", type=float, default=1800.0, help="wall s for the tour")
    p.add_argument(
        "--compare", action="store_true", help="also map in-process (the mission) and score it"
    )


def sensor_topics(world) -> tuple[list[str], list[str]]:
    """(LaserScan topics, PointCloud2 topics) the sim publishes for this world's setup."""
    from egm_py.ros2.sim import topic_name

    world.step(0.0, 0.0, 0.5)
    lasers, clouds = set(), set()
    for r in world.read_sensors():
        name = topic_name(r["sensor"])
        (lasers if r["type"] == "lidar" else clouds).add(
            f"/{name}/scan" if r["type"] == "lidar" else f"/{name}/points"
        )
    return sorted(lasers), sorted(clouds)


def _dilate(mask: np.ndarray, k: int) -> np.ndarray:
    out = mask.copy()
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            if dx * dx + dy * dy <= k * k:
                out |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    return out


def map_quality(slam_map, truth, anchor, tol: float = 0.1) -> dict:
    """How well a SLAM map (grid, res, origin in the SLAM frame) fits the true occupancy
    (grid, res, origin in the world), the SLAM frame placed at `anchor` (world pose):
    precision = occupied map cells within `tol` of a true obstacle; recall = true obstacle
    surface cells (with a free neighbour) seen in the map within `tol`, among those the
    map observed at all (known cells within `tol`)."""
    grid, res, origin = slam_map
    tgrid, tres, torigin = truth
    occ_t = np.asarray(tgrid) > 0.5
    k = max(1, int(math.ceil(tol / tres)))
    near_t = _dilate(occ_t, k)
    surface = occ_t & ~np.roll(occ_t, 1, 0) | occ_t & ~np.roll(occ_t, -1, 0)
    surface |= occ_t & ~np.roll(occ_t, 1, 1) | occ_t & ~np.roll(occ_t, -1, 1)

    def to_truth_cells(rows, cols, g_res, g_origin):
        # cell centres in the grid → the SLAM frame (origin pose) → world → truth cells
        lx, ly = (cols + 0.5) * g_res, (rows + 0.5) * g_res
        o = core.compose(anchor, g_origin)
        c, s = math.cos(o[2]), math.sin(o[2])
        wx, wy = o[0] + c * lx - s * ly, o[1] + s * lx + c * ly
        tc = np.floor((wx - torigin[0]) / tres).astype(int)
        tr = np.floor((wy - torigin[1]) / tres).astype(int)
        inside = (tr >= 0) & (tr < occ_t.shape[0]) & (tc >= 0) & (tc < occ_t.shape[1])
        return tr, tc, inside

    g = np.asarray(grid)
    rows, cols = np.nonzero(g > 0.5)
    tr, tc, inside = to_truth_cells(rows, cols, res, origin)
    hit = np.zeros(len(rows), dtype=bool)
    hit[inside] = near_t[tr[inside], tc[inside]]
    precision = float(hit.mean()) if len(hit) else 0.0
    # recall: rasterize the map's occupied and known cells onto the truth grid
    occ_m = np.zeros_like(occ_t)
    occ_m[tr[inside], tc[inside]] = True
    krows, kcols = np.nonzero(g >= 0)
    kr, kc, kin = to_truth_cells(krows, kcols, res, origin)
    known = np.zeros_like(occ_t)
    known[kr[kin], kc[kin]] = True
    seen = surface & _dilate(known, k)
    recall = float((_dilate(occ_m, k) & seen).sum() / max(seen.sum(), 1))
    return {"precision": precision, "recall": recall, "occupied_cells": int(len(rows))}


def pose_at(odometry: list, t: float):
    """The (x, y, yaw) of the Odometry message (as (time, msg) pairs) stamped nearest t."""
    from egm_py.ros2.msgs import to_sec, yaw_of

    if not odometry:
        return None
    _, m = min(odometry, key=lambda e: abs(to_sec(e[1].header.stamp) - t))
    p = m.pose.pose
    return (p.position.x, p.position.y, yaw_of(p.orientation))


def in_process_map(scenario: str, setup: str, seed: int, waypoints: int):
    """The in-process mission's phase-1 map (grid, res, origin in the world frame)."""
    from egm_py.mission import Mission, MissionConfig

    cfg = MissionConfig(
        scenario=scenario, setup=setup, seed=seed, navigate=False, waypoints=waypoints or None
    )
    m = Mission(cfg)
    m.run_mapping()
    return m.slam_map


def run(args, log=print) -> dict:
    from nav_msgs.msg import OccupancyGrid, Odometry
    from std_msgs.msg import Bool

    from egm_py.ros2 import harness
    from egm_py.ros2.base import LATCHED

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", 0))
    env = harness.ros_env(domain)
    world = core.open_world(args.scenario, args.setup, args.seed)
    lasers, clouds = sensor_topics(world)
    band = (0.05, world.robot_size[1] + 0.05)
    sim_p = {
        "use_sim_time": False,
        "scenario": args.scenario,
        "setup": args.setup,
        "seed": args.seed,
        "autopilot": True,
        "autopilot_waypoints": args.waypoints,
        "real_time_factor": args.rtf,
        "autopilot_delay": 3.0,  # the consumers see the robot stand at home first
    }
    fuse_p = {
        "use_sim_time": True,
        "laser_inputs": lasers or [""],
        "cloud_inputs": clouds or [""],
        "min_height": band[0],
        "max_height": band[1],
        "range_max": CAMERA_RANGE,
        "output_range_max": MERGED_RANGE,
    }
    slam_p = {
        "use_sim_time": True,
        "maxUrange": 30.0,  # egm's default usable range, as the mission maps
        # the merged scan is stamped with its newest input, up to a merge period before the
        # odometry received last: take the odometry at its stamp
        "odom_lookup": "interpolate",
        "seed": args.seed,
        "trajectory_out": str(out / "trajectory.tum"),
        "map_out": str(out / "map.yaml"),
    }
    if args.setup == "LRFB_C":
        slam_p["no_return_range"] = CAMERA_RANGE
    procs = {}
    t0 = time.monotonic()
    try:
        with harness.Session("egm_bringup", domain) as s:
            done = s.listen(Bool, "/egm_sim/done", LATCHED)
            maps = s.listen(OccupancyGrid, "/map", LATCHED)
            truth = s.listen(Odometry, "/egm_sim/ground_truth", 100)
            procs["slam"] = harness.spawn("slam", slam_p, env, out / "slam.log")
            procs["fuse"] = harness.spawn("fuse", fuse_p, env, out / "fuse.log")
            time.sleep(2.0)  # the consumers subscribe before the world starts moving
            procs["sim"] = harness.spawn("sim", sim_p, env, out / "sim.log")
            log(f"bringup: sim + fuse ({len(lasers)} LiDARs, {len(clouds)} cameras) + slam")
            s.wait_until(lambda: bool(done), args.timeout, "the end of the tour")
            time.sleep(1.0)
            for name in ("sim", "fuse", "slam"):
                harness.stop(procs.pop(name))
            n_maps = len(maps)
    finally:
        for p in procs.values():
            harness.stop(p)
    wall = time.monotonic() - t0
    slam_map = core.read_map(out / "map.yaml")
    occupancy = core.world_occupancy(world)
    # SLAM's frame starts at the robot's pose at its first scan: place it at the truth then
    t_first = float(np.loadtxt(out / "trajectory.tum", ndmin=2)[0, 0])
    anchor = pose_at(truth, t_first) or world.home
    quality = map_quality(slam_map, occupancy, anchor)
    result = {
        "scenario": args.scenario,
        "setup": args.setup,
        "seed": args.seed,
        "wall_s": wall,
        "maps_published": n_maps,
        "map": quality,
    }
    if args.compare:
        ref = in_process_map(args.scenario, args.setup, args.seed, args.waypoints)
        result["in_process_map"] = map_quality(ref, occupancy, (0.0, 0.0, 0.0))
    (out / "bringup.json").write_text(json.dumps(result, indent=1))
    if args.compare:
        q = result["in_process_map"]
        log(f"in-process mission: map precision {q['precision']:.3f}, recall {q['recall']:.3f}")
    log(
        f"bringup: map precision {quality['precision']:.3f}, recall {quality['recall']:.3f}"
        f" ({quality['occupied_cells']} occupied cells) in {wall:.0f} s -> {out}/"
    )
    return result


def main(args, ros_argv) -> int:
    run(args)
    return 0
