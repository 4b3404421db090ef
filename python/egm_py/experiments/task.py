"""One cell of an experiment: a mission run and its metrics, with the overhang analysis
(collisions with parts above the LiDAR plane, and how much of them the map shows)."""

from __future__ import annotations

import functools
import json
import math

import numpy as np

from egm_py import atomic
from egm_py.experiments.design import run_dir


class _ParticleLog:
    """A recorder that keeps only the SLAM particle sets (Figure 10's clouds)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.sets: list[np.ndarray] = []

    def tick(self, *args) -> None:
        pass

    def particles(self, phase: str, t: float, particles) -> None:
        if phase == "mapping":
            self.t.append(t)
            self.sets.append(np.asarray(particles, dtype=np.float32))

    def wants_map(self, phase: str, t: float) -> bool:
        return False

    def map(self, *args) -> None:
        pass


#: Height (m) of the LiDARs' scan plane in every setup (egm_sim::setups::LIDAR_Z).
LIDAR_PLANE = 0.2


def _perimeter(outline: np.ndarray, step: float = 0.025) -> np.ndarray:
    """Points every `step` m along a closed polygon."""
    pts = []
    for a, b in zip(outline, np.roll(outline, -1, axis=0), strict=True):
        n = max(1, int(math.hypot(*(b - a)) / step))
        f = np.arange(n)[:, None] / n
        pts.append(a + f * (b - a))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


@functools.lru_cache(maxsize=8)
def _overhangs(scenario: str) -> tuple[list, list]:
    """The static solid parts wholly above the LiDAR plane, and those the plane cuts (read
    once per scenario: every run's metrics ask for them; callers do not modify them)."""
    from egm_py.sim import World, scenario_path

    world = World.from_file(str(scenario_path(scenario)), "AS", 0)
    static = [p for p in world.parts() if p["solid"] and not p["moving"] and p["appear_at"] is None]
    above = [p for p in static if p["z_min"] > LIDAR_PLANE]
    cut = [p for p in static if p["z_min"] <= LIDAR_PLANE <= p["z_max"]]
    return above, cut


def _collisions(segments):
    """(time, object, part) of each collision (a contact while driving) in `segments`."""
    for seg in segments:
        for c in seg.contacts:
            if c.driving:
                yield c.time, c.object, c.part


def overhang_collisions(scenario: str, segments) -> int:
    """Collisions with parts wholly above the LiDAR plane — the paper's LiDAR-only failure:
    planning between desk legs and hitting the top."""
    above = {(p["object"], p["part"]) for p in _overhangs(scenario)[0]}
    return sum((obj, part) in above for _t, obj, part in _collisions(segments))


def collision_points(scenario: str, segments, truth: np.ndarray) -> np.ndarray:
    """(k, 3): where the robot truly was at each collision (x, y), and 1 when it hit a part
    above the LiDAR plane; `truth` rows are (t, x, y, theta)."""
    above = {(p["object"], p["part"]) for p in _overhangs(scenario)[0]}
    out = np.zeros((0, 3))
    hits = list(_collisions(segments))
    if hits and len(truth):
        k = np.clip(np.searchsorted(truth[:, 0], [t for t, _, _ in hits]), 0, len(truth) - 1)
        flags = [float((obj, part) in above) for _t, obj, part in hits]
        out = np.column_stack([truth[k, 1], truth[k, 2], flags])
    return out


def overhang_recall(scenario: str, grid, resolution: float, origin) -> float:
    """The paper's reason for the LiDAR-only failure, measured: along the edges of the static
    parts the robot collides with that lie wholly above the LiDAR plane (desk tops, chair
    seats, torsos over legs), the fraction of edge points that the saved map marks occupied
    within 0.1 m — leaving out edge points within 0.15 m of a part the LiDAR plane cuts
    (a leg under the top would count as seeing the top)."""
    from egm_py.geometry import points_in_polygon

    above, cut = _overhangs(scenario)
    occ = np.asarray(grid) > 0.25  # the saved map's occupied threshold (GMapping occ_thresh)
    near = occ.copy()
    for _ in range(2):  # 2 cells: 0.1 m at 5 cm
        grown = near.copy()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            grown |= np.roll(np.roll(near, dr, axis=0), dc, axis=1)
        near = grown
    c, s = math.cos(origin[2]), math.sin(origin[2])
    cut_edges = np.concatenate([_perimeter(p["outline"]) for p in cut] or [np.zeros((0, 2))])
    hits = total = 0
    for p in above:
        pts = _perimeter(p["outline"])
        if len(cut_edges):
            d2 = ((pts[:, None, :] - cut_edges[None, :, :]) ** 2).sum(axis=2).min(axis=1)
            inside = np.zeros(len(pts), dtype=bool)
            for q in cut:
                inside |= points_in_polygon(pts, q["outline"])
            pts = pts[(d2 > 0.15**2) & ~inside]
        dx, dy = pts[:, 0] - origin[0], pts[:, 1] - origin[1]
        col = np.floor((c * dx + s * dy) / resolution).astype(int)
        row = np.floor((-s * dx + c * dy) / resolution).astype(int)
        ok = (row >= 0) & (row < occ.shape[0]) & (col >= 0) & (col < occ.shape[1])
        total += len(pts)
        hits += int(near[row[ok], col[ok]].sum())
    return hits / total if total else math.nan


#: DWA's angular speed limit in missions (rad/s; egm_py.mission.runner's max_vel_theta).
ANGULAR_LIMIT = 1.0


def paper_metrics(phase, max_speed: float) -> dict:
    """The paper's metrics of one phase, as it defines them (§4.2): distance Σ|v_x|Δt from
    odometry, the battery rule's charge and voltage decrease (%), CPU usage (% of one core:
    the stack's modules, not the simulator, over the simulated time) and the velocity
    stability criterion (egm_py.mission.metrics.velocity_stability)."""
    from egm_py.mission import metrics as mm

    d = mm.odometry_distance(phase.commands)
    charge, voltage = mm.battery_rule(d)
    cpu = sum(v for k, v in phase.cpu.items() if k != "sim")
    out = {
        "odom_distance": d,
        "rule_charge_pct": charge,
        "rule_voltage_pct": voltage,
        "cpu_pct": mm.cpu_usage_percent(cpu, phase.totals()["time"]),
    }
    out.update(mm.velocity_stability(phase.commands, max_speed, ANGULAR_LIMIT))
    return out


def experiment_task(params: dict, seed: int) -> dict:
    """One cell: runs the mission, writes its run.npz, returns flat metrics (the totals of
    each phase as map_* / nav_*, per segment distance/time/reached of the phase the tables
    report, energy, CPU per module)."""
    from egm_py.battery import BatteryModel
    from egm_py.mission import Mission
    from egm_py.sweep_tasks import mission_config, mission_metrics

    params = dict(params)
    artifacts = params.pop("_artifacts", None)
    run_params = dict(params)  # for run_dir (names the condition)
    params.pop("condition", None)
    localize = bool(params.pop("localize", False))
    cfg = mission_config(params, seed)
    rec = _ParticleLog() if not cfg.navigate else None
    mission = Mission(cfg, recorder=rec)
    mapping, nav = mission.run()
    battery = BatteryModel()
    out = mission_metrics(mapping, nav)
    for prefix, ph in (("map", mapping), ("nav", nav)):
        if ph is None:
            continue
        t = ph.totals()
        cpu = sum(ph.cpu.values())
        # Driving energy depends on the run only; compute energy on the machine (cpu_*).
        wh = battery.energy_wh(ph.commands, t["time"], 0.0)
        out[f"{prefix}_energy_wh"] = wh
        out[f"cpu_{prefix}_energy_wh"] = battery.energy_wh(np.zeros((0, 5)), 0.0, cpu)
        out[f"cpu_{prefix}_battery_pct"] = battery.percent(wh + out[f"cpu_{prefix}_energy_wh"])
        out[f"cpu_{prefix}_s"] = cpu
        out[f"{prefix}_v_std"] = float(np.nanmean([s.v_std for s in ph.segments]))
        out[f"{prefix}_w_std"] = float(np.nanmean([s.w_std for s in ph.segments]))
        out.update({f"{prefix}_{k}": v for k, v in paper_metrics(ph, cfg.max_speed).items()})
        for i, s in enumerate(ph.segments):
            out[f"{prefix}_seg{i}_distance"] = s.distance
            out[f"{prefix}_seg{i}_time"] = s.time
            out[f"{prefix}_seg{i}_reached"] = int(s.reached)
            out[f"{prefix}_seg{i}_overlap"] = s.overlap_mean
            out[f"{prefix}_seg{i}_loc_error"] = s.loc_error_mean
    grid, res, origin = mission.slam_map
    out["map_overhang_recall"] = overhang_recall(cfg.scenario, grid, res, origin)
    if nav is not None:
        out["nav_overhang_collisions"] = overhang_collisions(cfg.scenario, nav.segments)
    if localize:
        from egm_py.experiments.localize import localize_from_unknown_start

        out.update(localize_from_unknown_start(mission))
    if artifacts:
        d = run_dir(artifacts, run_params, seed)
        d.mkdir(parents=True, exist_ok=True)
        arrays = {"meta": np.array(json.dumps({**params, "seed": seed}))}
        for ph in (mapping, nav):
            if ph is not None:
                arrays[f"{ph.phase}.truth"] = ph.truth
                arrays[f"{ph.phase}.estimate"] = ph.estimate
                arrays[f"{ph.phase}.segment_names"] = np.array([s.name for s in ph.segments])
                arrays[f"{ph.phase}.collisions"] = collision_points(
                    cfg.scenario, ph.segments, ph.truth
                )
        from egm_py.recording import encode_grid

        arrays["map_cells"] = encode_grid(grid)
        arrays["map_resolution"] = np.array(res)
        arrays["map_origin"] = np.asarray(origin, dtype=float)
        if rec is not None and rec.sets:
            arrays["particle_t"] = np.asarray(rec.t)
            arrays["particle_start"] = np.cumsum([0] + [len(s) for s in rec.sets])
            arrays["particles"] = np.concatenate(rec.sets)
        with atomic.replacing(d / "run.npz") as tmp, tmp.open("wb") as f:
            np.savez_compressed(f, **arrays)
    return out
