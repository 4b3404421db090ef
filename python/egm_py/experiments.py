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
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
from pathlib import Path

import numpy as np

from egm_py import stats
from egm_py.mission import REFERENCE_CLEARANCE
from egm_py.sweep import Cell, run_sweep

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
    from matplotlib.path import Path as Polygon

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
                inside |= Polygon(q["outline"]).contains_points(pts)
            pts = pts[(d2 > 0.15**2) & ~inside]
        dx, dy = pts[:, 0] - origin[0], pts[:, 1] - origin[1]
        col = np.floor((c * dx + s * dy) / resolution).astype(int)
        row = np.floor((-s * dx + c * dy) / resolution).astype(int)
        ok = (row >= 0) & (row < occ.shape[0]) & (col >= 0) & (col < occ.shape[1])
        total += len(pts)
        hits += int(near[row[ok], col[ok]].sum())
    return hits / total if total else math.nan


def experiment_task(params: dict, seed: int) -> dict:
    """One cell: runs the mission, writes its run.npz, returns flat metrics (the totals of
    each phase as map_* / nav_*, per segment distance/time/reached of the phase the tables
    report, energy, CPU per module)."""
    from egm_py.battery import BatteryModel
    from egm_py.mission import Mission
    from egm_py.sweep_tasks import mission_config, mission_metrics

    params = dict(params)
    artifacts = params.pop("_artifacts", None)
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
        for i, s in enumerate(ph.segments):
            out[f"{prefix}_seg{i}_distance"] = s.distance
            out[f"{prefix}_seg{i}_time"] = s.time
            out[f"{prefix}_seg{i}_reached"] = int(s.reached)
    grid, res, origin = mission.slam_map
    out["map_overhang_recall"] = overhang_recall(cfg.scenario, grid, res, origin)
    if nav is not None:
        out["nav_overhang_collisions"] = overhang_collisions(cfg.scenario, nav.segments)
    if artifacts:
        d = run_dir(artifacts, params, seed)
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
        np.savez_compressed(d / "run.npz", **arrays)
    return out


def run(
    name: str,
    out: str | Path,
    opt: Options,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, list[dict]]:
    """Runs `name` (`paper` = all) into `out`; returns {experiment: rows} and writes the
    report (tables.md, tableN.csv, figures)."""
    out = Path(out)
    names = NAMES if name == "paper" else (name,)
    all_cells = [c for n in names for c in cells(n, opt, out / "runs")]
    rows = run_sweep(
        all_cells,
        "egm_py.experiments:experiment_task",
        out / "runs.csv",
        executor=executor,
        workers=workers,
        address=address,
        progress=progress,
        salt=VERSION,
    )
    by_exp = {n: [r for r in rows if r["experiment"] == n] for n in names}
    report(by_exp, out, opt)
    return by_exp


# ----- report -----


def _seg_names(n: int, prefix: str = "P") -> list[str]:
    return [("home" if i == 0 else f"{prefix}{i - 1}") + f"→{prefix}{i}" for i in range(n)]


def _n_segments(rows: list[dict], phase: str) -> int:
    n = 0
    while any(f"{phase}_seg{n}_distance" in r for r in rows):
        n += 1
    return n


def _cell(rows: list[dict], metric: str, digits: int = 2) -> tuple[str, dict]:
    s = stats.summarize(rows, [], [metric])[0] if rows else None
    if s is None:
        return "–", {}
    return stats.mean_ci(s["mean"], s["ci"], s["n"], digits), s


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def _ok(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "ok"]


def _errors(rows: list[dict]) -> list[str]:
    return [
        f"- {r['experiment']} {r.get('scenario')}/{r.get('setup')}/{r.get('mapper')} seed"
        f" {r['seed']}: {r.get('error')}"
        for r in rows
        if r.get("status") != "ok"
    ]


def _accumulated(r: dict, what: str, i: int) -> float:
    """Segment 0..i of `what` (distance, time) summed: the paper's accumulated figures."""
    return sum(r.get(f"nav_seg{k}_{what}", math.nan) for k in range(i + 1))


def table_setups(rows: list[dict], out: Path) -> list[str]:
    """Tables 1 and 2: accumulated distance / time per segment for each sensor setup."""
    rows = _ok(rows)
    nseg = _n_segments(rows, "nav")
    names = _seg_names(nseg)
    lines: list[str] = []
    csv_rows: list[dict] = []
    for num, (what, unit) in ((1, ("distance", "m")), (2, ("time", "s"))):
        lines += [
            f"### Table {num}: accumulated {what} ({unit}) per segment, four sensor setups, egm",
            "",
            "| segment | " + " | ".join(SETUPS) + " |",
            "|---|" + "---:|" * len(SETUPS),
        ]
        for i, seg in enumerate([*names, "total"]):
            cells_ = []
            for setup in SETUPS:
                rs = [r for r in rows if r["setup"] == setup]
                if seg == "total":
                    metric_rows = [{**r, "_v": r.get(f"nav_{what}")} for r in rs]
                else:
                    metric_rows = [{**r, "_v": _accumulated(r, what, i)} for r in rs]
                text, s = _cell(metric_rows, "_v", 1)
                cells_.append(text)
                if s:
                    csv_rows.append(
                        {"table": num, "segment": seg, "setup": setup, "metric": what, **s}
                    )
            label = f"**{seg}**" if seg == "total" else seg
            lines.append(f"| {label} | " + " | ".join(cells_) + " |")
        lines.append("")
    # goals, collisions and errors beside the accumulated figures
    lines += [
        "| setup | goals reached | collisions | of them under overhangs | loc. error (m)"
        " | overlap | drive energy (Wh) | overhangs in the map |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for setup in SETUPS:
        rs = [r for r in rows if r["setup"] == setup]
        lines.append(
            f"| {setup} | {_cell(rs, 'nav_reached', 1)[0]} / {nseg}"
            f" | {_cell(rs, 'nav_collisions', 1)[0]}"
            f" | {_cell(rs, 'nav_overhang_collisions', 1)[0]}"
            f" | {_cell(rs, 'nav_loc_error_mean', 3)[0]}"
            f" | {_cell(rs, 'nav_overlap_mean', 3)[0]} | {_cell(rs, 'nav_energy_wh', 2)[0]}"
            f" | {_cell(rs, 'map_overhang_recall', 2)[0]} |"
        )
    lines += [
        "",
        "Under overhangs: collisions with parts wholly above the LiDAR plane (a desk top"
        " over the gap between its legs).",
        "Overhangs in the map: along the edges of the static parts the robot hits that lie"
        f" wholly above the LiDAR plane ({LIDAR_PLANE} m: desk tops, chair seats, torsos), the"
        " fraction the saved map marks occupied (within 0.1 m; edges near legs left out) —"
        " the paper's reason why LiDAR-only navigation plans under table tops.",
        "",
    ]
    _write_csv(out / "table1_2.csv", csv_rows)
    return lines


def table_environments(rows: list[dict], out: Path) -> list[str]:
    """Tables 3 and 4: three environments × {egm, gm}; RTAB-Map cannot run here."""
    rows = _ok(rows)
    lines = [
        "### Table 3: distance (m) and goals reached per environment (navigation phase, AS)",
        "",
        "| environment | egm distance | gm distance | RTAB-Map | egm goals | gm goals"
        " | shortest path (m) |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
    csv_rows = []
    metrics = {
        "nav_distance": 2,
        "nav_time": 1,
        "nav_reached": 1,
        "nav_collisions": 1,
        "nav_loc_error_mean": 3,
        "nav_overlap_mean": 3,
        "map_loc_error_mean": 3,
        "cpu_slam": 2,
        "cpu_nav_s": 2,
        "nav_energy_wh": 2,
    }
    for env in ENVIRONMENTS:
        e = {m: [r for r in rows if r["scenario"] == env and r["mapper"] == m] for m in MAPPERS}
        if not e["egm"] and not e["gm"]:
            continue
        n = _n_segments(e["egm"] or e["gm"], "nav")
        lines.append(
            f"| {env} | {_cell(e['egm'], 'nav_distance')[0]} | {_cell(e['gm'], 'nav_distance')[0]}"
            f" | not run (no RTAB-Map here) | {_cell(e['egm'], 'nav_reached', 1)[0]} / {n}"
            f" | {_cell(e['gm'], 'nav_reached', 1)[0]} / {n}"
            f" | {_cell(e['egm'] or e['gm'], 'nav_shortest')[0]} |"
        )
        for m in MAPPERS:
            for s in stats.summarize(e[m], [], list(metrics)):
                csv_rows.append({"environment": env, "mapper": m, **s})
    lines += [
        "",
        "Shortest path: per leg, the shortest path along which the robot's disc keeps"
        f" {REFERENCE_CLEARANCE * 100:.0f} cm from every true footprint present at the start"
        " (egm_py.mission.shortest_paths); the robot also drives round people and the objects"
        " that appear later.",
        "",
        "### Table 4: time (s), collisions, SLAM and localization error, CPU and energy",
        "",
        "| environment | mapper | time (s) | collisions | SLAM error (m) | loc. error (m)"
        " | overlap | SLAM CPU (s) | nav. CPU (s) | drive energy (Wh) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for env in ENVIRONMENTS:
        for m in MAPPERS:
            rs = [r for r in rows if r["scenario"] == env and r["mapper"] == m]
            if not rs:
                continue
            vals = [_cell(rs, k, metrics[k])[0] for k in TABLE4_COLUMNS]
            lines.append(f"| {env} | {m} | " + " | ".join(vals) + " |")
    lines.append("")
    tests = _paired(rows, ["scenario", "seed"], list(metrics))
    if tests:
        lines += ["egm vs gm over all environments, paired on environment and seed:", "", tests, ""]
    for env in ENVIRONMENTS:
        key = [
            "nav_distance",
            "nav_time",
            "nav_reached",
            "map_loc_error_mean",
            "nav_loc_error_mean",
        ]
        tests = _paired([r for r in rows if r["scenario"] == env], ["seed"], key)
        if tests:
            lines += [f"egm vs gm in the {env} environment, paired on seed:", "", tests, ""]
    _write_csv(out / "table3_4.csv", csv_rows)
    return lines


#: Table 4's value columns, in the order of its header.
TABLE4_COLUMNS = (
    "nav_time",
    "nav_collisions",
    "map_loc_error_mean",
    "nav_loc_error_mean",
    "nav_overlap_mean",
    "cpu_slam",
    "cpu_nav_s",
    "nav_energy_wh",
)


def _paired(rows: list[dict], pair_on: list[str], metrics: list[str]) -> str:
    tests = []
    for m in metrics:
        t = stats.paired_test(rows, "mapper", "egm", "gm", pair_on, m)
        if t["n"] >= 2:
            tests.append(t)
    return stats.paired_markdown(tests) if tests else ""


def table_hexagon(rows: list[dict], out: Path) -> list[str]:
    """Table 5: the hexagon with 1000 SLAM particles, egm vs gm (mapping phase)."""
    rows = _ok(rows)
    metrics = [
        ("map_distance", "distance (m)", 2),
        ("map_time", "time (s)", 1),
        ("map_reached", "goals reached", 1),
        ("map_overlap_mean", "overlap ratio (SLAM particles within 0.5 m)", 3),
        ("map_loc_error_mean", "average error (m)", 3),
        ("map_collisions", "collisions", 1),
        ("cpu_slam", "SLAM CPU (s)", 1),
    ]
    particles = rows[0]["particles"] if rows else "?"
    lines = [
        f"### Table 5: hexagon of six segments, {particles} SLAM particles, egm vs gm",
        "",
        "| metric | egm | gm |",
        "|---|---:|---:|",
    ]
    csv_rows = []
    for key, label, d in metrics:
        e = [r for r in rows if r["mapper"] == "egm"]
        g = [r for r in rows if r["mapper"] == "gm"]
        lines.append(f"| {label} | {_cell(e, key, d)[0]} | {_cell(g, key, d)[0]} |")
        for m, rs in (("egm", e), ("gm", g)):
            for s in stats.summarize(rs, [], [key]):
                csv_rows.append({"mapper": m, **s})
    lines.append("")
    tests = _paired(rows, ["seed"], [k for k, _, _ in metrics])
    if tests:
        lines += ["egm vs gm, paired on seed:", "", tests, ""]
    _write_csv(out / "table5.csv", csv_rows)
    return lines


def report(by_exp: dict[str, list[dict]], out: Path, opt: Options) -> Path:
    """Writes tables.md, the table CSVs and the figures for the experiments in `by_exp`."""
    from egm_py import experiment_figures as figs

    lines = [
        "# egm: the paper's experiments",
        "",
        f"Seeds {opt.first_seed}–{opt.first_seed + opt.seeds - 1} ({opt.seeds} per cell);"
        " each value is the mean ± 95% confidence half-width over seeds (runs in brackets)."
        " One row per run is in runs.csv. Distances are ∫|v|dt from wheel odometry. Drive"
        " energy is the battery model's idle + motion share (egm_py.battery; compute energy,"
        " which depends on the machine, is in runs.csv as cpu_*_energy_wh).",
        "",
    ]
    errors = [e for rows in by_exp.values() for e in _errors(rows)]
    if errors:
        lines += ["**Failed cells** (rerun the command to retry them):", "", *errors, ""]
    if "setups" in by_exp:
        lines += table_setups(by_exp["setups"], out)
        lines += figs.figure_setups(by_exp["setups"], out)
    if "environments" in by_exp:
        lines += table_environments(by_exp["environments"], out)
        lines += figs.figure_environments(by_exp["environments"], out)
    if "hexagon" in by_exp:
        lines += table_hexagon(by_exp["hexagon"], out)
        lines += figs.figure_hexagon(by_exp["hexagon"], out)
    path = out / "tables.md"
    path.write_text("\n".join(lines) + "\n")
    return path
