"""Figures 9–11 of the experiments (PNG files beside tables.md): the numbers gathered from
the runs here, drawn by `egm_py.plots`; each function returns the Markdown lines that show
its figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from egm_py import plots
from egm_py.experiments.design import ENV_MAPPERS, ENVIRONMENTS, SETUPS, run_dir
from egm_py.experiments.tables import n_segments, ok_rows


def _load(r: dict) -> dict | None:
    """The run.npz of a row (None if it is missing)."""

    artifacts = r.get("_artifacts")
    if not artifacts:
        return None
    keys = ("scenario", "setup", "mapper", "particles", "waypoints", "condition")
    params = {k: r.get(k) for k in keys}
    p = run_dir(artifacts, params, int(r["seed"])) / "run.npz"
    if not p.exists():
        return None
    with np.load(p) as z:
        return {k: z[k] for k in z.files}


def _world(scenario: str):
    """The true world of a scenario (what the robot collides with)."""
    from egm_py.sim import World, scenario_path

    return World.from_file(str(scenario_path(scenario)), "AS", 0)


def _segment_matrix(rows, key: str, setups, nseg: int) -> np.ndarray:
    m = np.full((len(setups), nseg), np.nan)
    for i, s in enumerate(setups):
        rs = [r for r in rows if r["setup"] == s]
        for k in range(nseg):
            v = [r.get(f"nav_seg{k}_{key}") for r in rs]
            v = [x for x in v if isinstance(x, (int, float)) and math.isfinite(x)]
            m[i, k] = np.mean(v) if v else np.nan
    return m


def figure_setups(rows, out: Path) -> list[str]:
    """Figure 9: per-segment distance and time of the four setups as heatmaps (goal missed
    = hatched), and the navigation trajectories of the first seed on the true world."""

    rows = ok_rows(rows)
    if not rows:
        return []
    nseg = n_segments(rows, "nav")
    setups = [s for s in SETUPS if any(r["setup"] == s for r in rows)]
    reached = _segment_matrix(rows, "reached", setups, nseg)
    panels = [
        (key, unit, cmap, _segment_matrix(rows, key, setups, nseg), reached)
        for key, unit, cmap in (("distance", "m", "viridis"), ("time", "s", "magma"))
    ]
    plots.setups_heatmap(out / "fig9_setups_heatmap.png", setups, nseg, panels)

    first = min(int(r["seed"]) for r in rows)
    traces = []
    for s in setups:
        r = next((r for r in rows if r["setup"] == s and int(r["seed"]) == first), None)
        d = _load(r) if r else None
        if d is None or "navigation.truth" not in d:
            continue
        goals, coll = int(r.get("nav_reached", 0)), r.get("nav_collisions", 0)
        label = f"{s}: {goals}/{nseg} goals, {coll} collisions"
        hits = d.get("navigation.collisions", np.zeros((0, 3)))
        traces.append((s, d["navigation.truth"][:, 1:3], label, hits))
    world = _world(rows[0]["scenario"])
    plots.setups_trajectories(out / "fig9_setups_trajectories.png", world, traces, first)
    lines = [
        "![Figure 9: segment distance and time per setup](fig9_setups_heatmap.png)",
        "",
        "![Figure 9: trajectories of the four setups](fig9_setups_trajectories.png)",
        "",
    ]
    if _overhang_maps(rows, setups, first, out):
        lines += [
            "![Why LiDAR-only fails: the maps around a desk](fig9_setups_desk_maps.png)",
            "",
        ]
    return lines


def _overhang_maps(rows, setups, seed: int, out: Path) -> bool:
    """Each setup's saved map around the first desk on the route, with the true outline of
    its top (red) and legs (blue): a LiDAR-only map has the legs, not the top."""
    from egm_py.recording import decode_grid

    parts = _world(rows[0]["scenario"]).parts()
    desk = next((p["object"] for p in parts if p["object"] == "aisle_desk"), None)
    desk = desk or next((p["object"] for p in parts if p["type"] == "desk"), None)
    if desk is None:
        return False
    mine = [p for p in parts if p["object"] == desk]
    pts = np.concatenate([p["outline"] for p in mine])
    bounds = (pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0)
    panels = []
    for s in setups:
        r = next((r for r in rows if r["setup"] == s and int(r["seed"]) == seed), None)
        d = _load(r) if r else None
        if d is None or "map_cells" not in d:
            panels.append((s, None, math.nan))
            continue
        saved = (decode_grid(d["map_cells"]), float(d["map_resolution"]), d["map_origin"])
        panels.append((s, saved, r.get("map_overhang_recall", math.nan)))
    outlines = [(np.asarray(p["outline"]), p["z_min"] > 0.2) for p in mine]
    plots.desk_maps(out / "fig9_setups_desk_maps.png", panels, outlines, bounds, desk, seed)
    return True


def figure_environments(rows, out: Path) -> list[str]:
    """Figure 11: distance, time and goals per environment, egm vs gm, with 95% CIs."""
    from egm_py import stats

    rows = ok_rows(rows)
    if not rows:
        return []
    envs = [e for e in ENVIRONMENTS if any(r["scenario"] == e for r in rows)]
    mappers = [m for m in ENV_MAPPERS if any(r["mapper"] == m for r in rows)]
    panels = []
    for key, label in (
        ("nav_distance", "distance (m)"),
        ("nav_time", "time (s)"),
        ("nav_reached", "goals"),
    ):
        bars = {}
        for m in mappers:
            means, cis = [], []
            for e in envs:
                s = stats.summarize(
                    [r for r in rows if r["scenario"] == e and r["mapper"] == m], [], [key]
                )
                means.append(s[0]["mean"] if s else np.nan)
                ci = s[0]["ci"] if s else np.nan
                cis.append(0.0 if not math.isfinite(ci) else ci)
            bars[m] = (means, cis)
        panels.append((label, bars))
    title = f"Navigation on the map built by {' / '.join(mappers)} (setup AS); bars: mean, 95% CI"
    plots.environment_bars(out / "fig11_environments.png", envs, mappers, panels, title)
    return ["![Figure 11: environments, per mapper](fig11_environments.png)", ""]


def figure_hexagon(rows, out: Path) -> list[str]:
    """Figure 10: SLAM particle clouds at five times t1…t5 along the hexagon, egm (top) vs
    gm (bottom), first seed, with the true pose."""
    rows = ok_rows(rows)
    if not rows:
        return []
    first = min(int(r["seed"]) for r in rows)
    runs = {}
    for m in ("egm", "gm"):
        r = next((r for r in rows if r["mapper"] == m and int(r["seed"]) == first), None)
        d = _load(r) if r else None
        if d is not None and "particles" in d:
            runs[m] = d
    line = "![Figure 10: particle clouds along the hexagon](fig10_hexagon_particles.png)"
    if not runs:
        # A page rewritten from runs.csv alone keeps the drawing it has (write_doc).
        return [line, "", "(Not redrawn: the runs' folders (`_artifacts`) are not at hand.)", ""]
    grid = []
    for m, d in runs.items():
        t, start, parts = d["particle_t"], d["particle_start"], d["particles"]
        truth = d["mapping.truth"]
        picks = np.linspace(0, len(t) - 1, 7)[1:-1].round().astype(int)[:5]
        panels = []
        for col, k in enumerate(picks):
            p = parts[start[k] : start[k + 1]]
            j = int(np.argmin(np.abs(truth[:, 0] - t[k])))
            tx, ty = truth[j, 1], truth[j, 2]
            inside = np.mean(np.hypot(p[:, 0] - tx, p[:, 1] - ty) <= 0.5)
            name = f"{m}, t{col + 1} = {t[k]:.0f} s: {inside * 100:.0f}% within 0.5 m"
            panels.append((m, name, p, (tx, ty)))
        grid.append(panels)
    n = len(parts[start[0] : start[1]]) if len(start) > 1 else 0
    title = f"SLAM particle clouds ({n} particles) along the hexagon, seed {first}; dashed: 0.5 m"
    plots.particle_clouds(out / "fig10_hexagon_particles.png", grid, title)
    return [line, ""]


def figure_conditions(rows, out: Path) -> list[str]:
    """The conditions sweep: egm − gm (overlap ratio, mean error) per condition, paired
    on seed, with 95% CIs."""
    from egm_py import stats
    from egm_py.experiments.design import CONDITION_NAMES

    rows = ok_rows(rows)
    names = [c for c in CONDITION_NAMES if any(r.get("condition") == c for r in rows)]
    if not names:
        return []
    panels = []
    for key, label in (
        ("map_overlap_mean", "overlap ratio, egm − gm"),
        ("map_loc_error_mean", "mean error (m), egm − gm"),
    ):
        d, lo, hi = [], [], []
        for c in names:
            t = stats.paired_test(
                [r for r in rows if r.get("condition") == c], "mapper", "egm", "gm", ["seed"], key
            )
            d.append(t["mean_diff"])
            ok = math.isfinite(t.get("ci", math.nan))
            lo.append(t["mean_diff"] - t["ci_low"] if ok else 0.0)
            hi.append(t["ci_high"] - t["mean_diff"] if ok else 0.0)
        panels.append((label, d, lo, hi))
    title = "Conditions sweep on the hexagon: egm − gm paired on seed, mean and 95% CI"
    plots.paired_differences(out / "fig_conditions.png", names, panels, title)
    return ["![Conditions sweep: egm − gm per condition](fig_conditions.png)", ""]
