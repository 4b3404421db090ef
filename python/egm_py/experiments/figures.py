"""Figures 9–11 of the experiments (PNG files beside tables.md); each function returns the
Markdown lines that show its figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from egm_py.experiments.design import ENV_MAPPERS, ENVIRONMENTS, SETUPS, run_dir
from egm_py.experiments.tables import n_segments, ok_rows

SETUP_COLORS = {"AS": "tab:green", "FB_CL": "tab:blue", "LRFB_C": "tab:purple", "FB_L": "tab:red"}
MAPPER_COLORS = {"egm": "tab:green", "gm": "tab:orange", "graph": "tab:blue"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


def _world_background(ax, scenario: str) -> None:
    """The true world (what the robot collides with) in grey, with home and waypoints."""
    from egm_py.sim import World, scenario_path

    w = World.from_file(str(scenario_path(scenario)), "AS", 0)
    grid, res, origin = w.occupancy(resolution=0.05)
    h, wd = grid.shape
    ext = (origin[0], origin[0] + wd * res, origin[1], origin[1] + h * res)
    ax.imshow(1.0 - 0.6 * grid, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
    ax.plot(*w.home[:2], "ks", ms=7)
    for i, (x, y) in enumerate(w.waypoints):
        ax.plot(x, y, "o", color="crimson", ms=5)
        ax.annotate(f"P{i}", (x + 0.12, y + 0.12), color="crimson", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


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

    plt = _plt()
    rows = ok_rows(rows)
    if not rows:
        return []
    nseg = n_segments(rows, "nav")
    setups = [s for s in SETUPS if any(r["setup"] == s for r in rows)]
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), dpi=110)
    for ax, (key, unit, cmap) in zip(
        axes, (("distance", "m", "viridis"), ("time", "s", "magma")), strict=True
    ):
        m = _segment_matrix(rows, key, setups, nseg)
        reached = _segment_matrix(rows, "reached", setups, nseg)
        im = ax.imshow(m, aspect="auto", cmap=cmap)
        for i in range(len(setups)):
            for k in range(nseg):
                if np.isfinite(m[i, k]):
                    miss = reached[i, k] < 1
                    ax.text(
                        k,
                        i,
                        f"{m[i, k]:.1f}" + ("✗" if miss else ""),
                        ha="center",
                        va="center",
                        fontsize=8,
                        color="white" if m[i, k] < np.nanmean(m) else "black",
                    )
        ax.set_yticks(range(len(setups)), setups)
        ax.set_xticks(range(nseg), [f"→P{k}" for k in range(nseg)])
        ax.set_title(f"Segment {key} ({unit}) per sensor setup, egm; ✗ = goal missed (mean)")
        fig.colorbar(im, ax=ax, label=f"{key} ({unit})")
    fig.tight_layout()
    fig.savefig(out / "fig9_setups_heatmap.png")
    plt.close(fig)

    first = min(int(r["seed"]) for r in rows)
    fig, ax = plt.subplots(figsize=(10, 7), dpi=110)
    _world_background(ax, rows[0]["scenario"])
    for s in setups:
        r = next((r for r in rows if r["setup"] == s and int(r["seed"]) == first), None)
        d = _load(r) if r else None
        if d is None or "navigation.truth" not in d:
            continue
        tr = d["navigation.truth"]
        goals, coll = int(r.get("nav_reached", 0)), r.get("nav_collisions", 0)
        label = f"{s}: {goals}/{nseg} goals, {coll} collisions"
        ax.plot(tr[:, 1], tr[:, 2], "-", color=SETUP_COLORS.get(s), lw=1.4, label=label)
        ax.plot(tr[-1, 1], tr[-1, 2], "x", color=SETUP_COLORS.get(s), ms=9, mew=2)
        hits = d.get("navigation.collisions", np.zeros((0, 3)))
        for over, marker in ((0.0, "o"), (1.0, "*")):
            h = hits[hits[:, 2] == over] if len(hits) else hits
            if len(h):
                ax.plot(
                    h[:, 0], h[:, 1], marker, mfc="none", mec=SETUP_COLORS.get(s), ms=13, mew=1.6
                )
    ax.plot([], [], "*", mfc="none", mec="k", ms=13, label="collision under an overhang")
    ax.plot([], [], "o", mfc="none", mec="k", ms=11, label="other collision")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Navigation trajectories (truth) of the four setups, seed {first}; × = end")
    fig.tight_layout()
    fig.savefig(out / "fig9_setups_trajectories.png")
    plt.close(fig)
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
    from egm_py.sim import World, scenario_path

    plt = _plt()
    scenario = rows[0]["scenario"]
    parts = World.from_file(str(scenario_path(scenario)), "AS", 0).parts()
    desk = next((p["object"] for p in parts if p["object"] == "aisle_desk"), None)
    desk = desk or next((p["object"] for p in parts if p["type"] == "desk"), None)
    if desk is None:
        return False
    mine = [p for p in parts if p["object"] == desk]
    pts = np.concatenate([p["outline"] for p in mine])
    (x0, y0), (x1, y1) = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    fig, axes = plt.subplots(1, len(setups), figsize=(3.6 * len(setups), 3.6), dpi=110)
    axes = np.atleast_1d(axes)
    for ax, s in zip(axes, setups, strict=True):
        r = next((r for r in rows if r["setup"] == s and int(r["seed"]) == seed), None)
        d = _load(r) if r else None
        if d is None or "map_cells" not in d:
            ax.set_axis_off()
            continue
        g = decode_grid(d["map_cells"])
        res, o = float(d["map_resolution"]), d["map_origin"]
        h, w = g.shape
        img = np.where(g < 0, 0.75, 1.0 - np.clip(g, 0, 1))
        ax.imshow(
            img,
            origin="lower",
            cmap="gray",
            vmin=0,
            vmax=1,
            extent=(o[0], o[0] + w * res, o[1], o[1] + h * res),
        )
        for p in mine:
            q = np.vstack([p["outline"], p["outline"][:1]])
            top = p["z_min"] > 0.2
            ax.plot(q[:, 0], q[:, 1], "-", color="red" if top else "tab:blue", lw=1.2)
        recall = r.get("map_overhang_recall", math.nan)
        ax.set_title(f"{s}: overhang edges in map {recall * 100:.0f}%", fontsize=9)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.suptitle(f"Saved SLAM maps around {desk} (seed {seed}): red = top, blue = legs")
    fig.tight_layout()
    fig.savefig(out / "fig9_setups_desk_maps.png")
    plt.close(fig)
    return True


def figure_environments(rows, out: Path) -> list[str]:
    """Figure 11: distance, time and goals per environment, egm vs gm, with 95% CIs."""
    from egm_py import stats

    plt = _plt()
    rows = ok_rows(rows)
    if not rows:
        return []
    envs = [e for e in ENVIRONMENTS if any(r["scenario"] == e for r in rows)]
    mappers = [m for m in ENV_MAPPERS if any(r["mapper"] == m for r in rows)]
    width = 0.8 / max(len(mappers), 1)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), dpi=110)
    for ax, (key, label) in zip(
        axes,
        (("nav_distance", "distance (m)"), ("nav_time", "time (s)"), ("nav_reached", "goals")),
        strict=True,
    ):
        for j, m in enumerate(mappers):
            means, cis = [], []
            for e in envs:
                s = stats.summarize(
                    [r for r in rows if r["scenario"] == e and r["mapper"] == m], [], [key]
                )
                means.append(s[0]["mean"] if s else np.nan)
                ci = s[0]["ci"] if s else np.nan
                cis.append(0.0 if not math.isfinite(ci) else ci)
            x = np.arange(len(envs)) + (j - (len(mappers) - 1) / 2) * width
            ax.bar(x, means, width, yerr=cis, capsize=3, color=MAPPER_COLORS[m], label=m)
        ax.set_xticks(range(len(envs)), envs)
        ax.set_ylabel(label)
        ax.set_title(label.split(" ")[0].capitalize() + " per environment")
        ax.legend(fontsize=8)
    fig.suptitle(
        f"Navigation on the map built by {' / '.join(mappers)} (setup AS); bars: mean, 95% CI"
    )
    fig.tight_layout()
    fig.savefig(out / "fig11_environments.png")
    plt.close(fig)
    return ["![Figure 11: environments, per mapper](fig11_environments.png)", ""]


def figure_hexagon(rows, out: Path) -> list[str]:
    """Figure 10: SLAM particle clouds at five times t1…t5 along the hexagon, egm (top) vs
    gm (bottom), first seed, with the true pose."""
    plt = _plt()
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
    if not runs:
        return []
    fig, axes = plt.subplots(len(runs), 5, figsize=(15, 3.3 * len(runs)), dpi=100, squeeze=False)
    for row, (m, d) in enumerate(runs.items()):
        t, start, parts = d["particle_t"], d["particle_start"], d["particles"]
        truth = d["mapping.truth"]
        picks = np.linspace(0, len(t) - 1, 7)[1:-1].round().astype(int)[:5]
        for col, k in enumerate(picks):
            ax = axes[row, col]
            p = parts[start[k] : start[k + 1]]
            j = int(np.argmin(np.abs(truth[:, 0] - t[k])))
            tx, ty = truth[j, 1], truth[j, 2]
            ax.scatter(p[:, 0], p[:, 1], s=2, alpha=0.4, color=MAPPER_COLORS.get(m))
            ax.plot(tx, ty, "k+", ms=12, mew=2, label="truth")
            ax.add_patch(plt.Circle((tx, ty), 0.5, fill=False, ls="--", color="0.4"))
            inside = np.mean(np.hypot(p[:, 0] - tx, p[:, 1] - ty) <= 0.5)
            ax.set_xlim(tx - 0.8, tx + 0.8)
            ax.set_ylim(ty - 0.8, ty + 0.8)
            ax.set_aspect("equal")
            ax.set_title(
                f"{m}, t{col + 1} = {t[k]:.0f} s: {inside * 100:.0f}% within 0.5 m", fontsize=9
            )
            ax.set_xlabel("x (m)")
            if col == 0:
                ax.set_ylabel("y (m)")
    n = len(parts[start[0] : start[1]]) if len(start) > 1 else 0
    fig.suptitle(
        f"SLAM particle clouds ({n} particles) along the hexagon, seed {first}; dashed: 0.5 m"
    )
    fig.tight_layout()
    fig.savefig(out / "fig10_hexagon_particles.png")
    plt.close(fig)
    return ["![Figure 10: particle clouds along the hexagon](fig10_hexagon_particles.png)", ""]


def figure_conditions(rows, out: Path) -> list[str]:
    """The conditions sweep: egm − gm (overlap ratio, mean error) per condition, paired
    on seed, with 95% CIs."""
    from egm_py import stats
    from egm_py.experiments.design import CONDITION_NAMES

    plt = _plt()
    rows = ok_rows(rows)
    names = [c for c in CONDITION_NAMES if any(r.get("condition") == c for r in rows)]
    if not names:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), dpi=110)
    for ax, (key, label) in zip(
        axes,
        (
            ("map_overlap_mean", "overlap ratio, egm − gm"),
            ("map_loc_error_mean", "mean error (m), egm − gm"),
        ),
        strict=True,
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
        y = np.arange(len(names))
        ax.errorbar(d, y, xerr=[lo, hi], fmt="o", color="tab:green", capsize=4)
        ax.axvline(0.0, color="0.4", lw=1)
        ax.set_yticks(y, names)
        ax.invert_yaxis()
        ax.set_xlabel(label)
    fig.suptitle("Conditions sweep on the hexagon: egm − gm paired on seed, mean and 95% CI")
    fig.tight_layout()
    fig.savefig(out / "fig_conditions.png")
    plt.close(fig)
    return ["![Conditions sweep: egm − gm per condition](fig_conditions.png)", ""]
