"""`egm ros2 bringup --scenario moderate --setup AS`: a whole mapping mission over ROS 2.

Phase 1, mapping: starts `sim` (autopilot along the mission's reference tour), `fuse`
(every sensor of the setup, the mission's height band and ranges) and `slam` (the mission's
SLAM settings) as three processes on one DDS domain (loopback), waits for the tour to end,
stops SLAM (which writes its map and trajectory) and scores the map against the world's true
occupancy (`map_quality`), beside the in-process mission's map with `--compare`.

Phase 2, localization (as the mission's navigation phase; off with `--no-localize`): a fresh
`sim` at home and `fuse` again, and `localize` (AMCL with the mission's settings) on the map
just saved, started where the map started, as a user sets `initialpose` by hand; the tour is
driven again and AMCL's `amcl_pose` is scored against the ground truth.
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
CAMERA_CLEAR_FROM = 1.3  # the mission's camera_clear_from (m)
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
    p.add_argument(
        "--localize",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="phase 2: drive the tour again with AMCL (localize) on the saved map",
    )


#: The mission's AMCL settings (mission/runner.py AMCL_CONFIG) in nav2_amcl's names.
AMCL_PARAMS = {
    "update_min_d": 0.1,
    "update_min_a": 0.15,
    "max_beams": 90,
    "sigma_hit": 0.1,
    "alpha1": 0.1,
    "alpha2": 0.1,
    "alpha3": 0.1,
    "alpha4": 0.1,
    "recovery_alpha_slow": 0.001,
    "recovery_alpha_fast": 0.1,
    "min_particles": 100,
    "max_particles": 1000,
}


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


def _processes(args, world, env) -> tuple[dict, dict]:
    """The sim's and fuse's parameters for this world's setup."""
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
    return sim_p, fuse_p


def _tour(args, env, domain, out: Path, consumers: dict, sim_p: dict, listen: dict, log):
    """Starts the consumer nodes (name → (node, params)), then the sim; waits for the end of
    the tour and stops them all (sim first, so the consumers write their outputs last).
    Returns what `listen` (key → (type, topic, qos)) received and the wall time."""
    from std_msgs.msg import Bool

    from egm_py.ros2 import harness
    from egm_py.ros2.base import LATCHED

    procs = {}
    t0 = time.monotonic()
    try:
        with harness.Session("egm_bringup", domain) as s:
            done = s.listen(Bool, "/egm_sim/done", LATCHED)
            got = {k: s.listen(*v) for k, v in listen.items()}
            for name, (node, params) in consumers.items():
                procs[name] = harness.spawn(node, params, env, out / f"{name}.log")
            time.sleep(2.0)  # the consumers subscribe before the world starts moving
            procs["sim"] = harness.spawn("sim", sim_p, env, out / "sim.log")
            s.wait_until(lambda: bool(done), args.timeout, "the end of the tour")
            time.sleep(1.0)
            for name in ["sim", *consumers]:
                harness.stop(procs.pop(name))
            got = {k: list(v) for k, v in got.items()}
    finally:
        for p in procs.values():
            harness.stop(p)
    return got, time.monotonic() - t0


def localization_error(poses: list, truth: list, anchor) -> dict:
    """AMCL's error against the ground truth: each `amcl_pose` (map frame, placed in the
    world at `anchor`) against the truth stamped nearest it; median, max and the last."""
    from egm_py.ros2.msgs import to_sec, yaw_of

    errs = []
    for _, m in poses:
        t = to_sec(m.header.stamp)
        p = m.pose.pose
        est = core.compose(anchor, (p.position.x, p.position.y, yaw_of(p.orientation)))
        g = pose_at(truth, t)
        errs.append((math.hypot(est[0] - g[0], est[1] - g[1]), abs(core.wrap(est[2] - g[2]))))
    if not errs:
        return {"updates": 0}
    d = np.array([e[0] for e in errs])
    a = np.degrees([e[1] for e in errs])
    return {
        "updates": len(errs),
        "error_median": float(np.median(d)),
        "error_max": float(d.max()),
        "error_last": float(d[-1]),
        "yaw_error_median_deg": float(np.median(a)),
    }


def run(args, log=print) -> dict:
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import OccupancyGrid, Odometry

    from egm_py.ros2 import harness
    from egm_py.ros2.base import LATCHED

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", 0))
    env = harness.ros_env(domain)
    world = core.open_world(args.scenario, args.setup, args.seed)
    sim_p, fuse_p = _processes(args, world, env)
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
        slam_p["clear_from"] = CAMERA_CLEAR_FROM
    n_in = len(fuse_p["laser_inputs"]), len(fuse_p["cloud_inputs"])
    log(f"bringup, mapping: sim + fuse ({n_in[0]} LiDARs, {n_in[1]} cameras) + slam")
    got, wall = _tour(
        args, env, domain, out,
        {"fuse": ("fuse", fuse_p), "slam": ("slam", slam_p)}, sim_p,
        {"maps": (OccupancyGrid, "/map", LATCHED),
         "truth": (Odometry, "/egm_sim/ground_truth", 100)},
        log,
    )  # fmt: skip
    slam_map = core.read_map(out / "map.yaml")
    occupancy = core.world_occupancy(world)
    # SLAM's frame starts at the robot's pose at its first scan: place it at the truth then
    t_first = float(np.loadtxt(out / "trajectory.tum", ndmin=2)[0, 0])
    anchor = pose_at(got["truth"], t_first) or world.home
    quality = map_quality(slam_map, occupancy, anchor)
    result = {
        "scenario": args.scenario,
        "setup": args.setup,
        "seed": args.seed,
        "wall_s": wall,
        "maps_published": len(got["maps"]),
        "map": quality,
    }
    log(
        f"bringup: map precision {quality['precision']:.3f}, recall {quality['recall']:.3f}"
        f" ({quality['occupied_cells']} occupied cells) in {wall:.0f} s"
    )
    if args.localize:
        amcl_p = {
            **AMCL_PARAMS,
            "use_sim_time": True,
            "yaml_filename": str(out / "map.yaml"),
            "base_frame_id": "base_link",
            "seed": args.seed,
            # where the map started (SLAM's origin): the robot is back at home
            "set_initial_pose": True,
        }
        log("bringup, localization: sim + fuse + localize on the saved map")
        loc, loc_wall = _tour(
            args, env, domain, out,
            {"fuse": ("fuse", fuse_p), "localize": ("localize", amcl_p)}, sim_p,
            {"poses": (PoseWithCovarianceStamped, "/amcl_pose", LATCHED),
             "truth": (Odometry, "/egm_sim/ground_truth", 100)},
            log,
        )  # fmt: skip
        # the map's frame lies in the world where phase 1 placed it (`anchor`)
        result["localization"] = {
            **localization_error(loc["poses"], loc["truth"], anchor),
            "wall_s": loc_wall,
        }
        e = {"error_median": math.nan, "error_max": math.nan, **result["localization"]}
        log(
            f"bringup: AMCL on the saved map: {e['updates']} updates, error median"
            f" {e['error_median']:.3f} m, max {e['error_max']:.3f} m"
        )
    if args.compare:
        ref = in_process_map(args.scenario, args.setup, args.seed, args.waypoints)
        result["in_process_map"] = map_quality(ref, occupancy, (0.0, 0.0, 0.0))
        q = result["in_process_map"]
        log(f"in-process mission: map precision {q['precision']:.3f}, recall {q['recall']:.3f}")
    (out / "bringup.json").write_text(json.dumps(result, indent=1))
    log(f"bringup: results in {out}/bringup.json")
    return result


def main(args, ros_argv) -> int:
    run(args)
    return 0
