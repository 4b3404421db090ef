"""The experiment figures (9–11 and the conditions sweep). `egm_py.experiments.figures`
gathers the numbers from the runs; the functions here only draw them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egm_py.plots import style
from egm_py.plots.world import world_background


def setups_heatmap(path: str | Path, setups, nseg: int, panels) -> Path:
    """Figure 9, top: per-segment means per setup as heatmaps, one panel per entry of
    `panels`: (key, unit, colormap, means (setups × nseg), reached (same shape, mean))."""
    plt = style.pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 6.5), dpi=style.DPI)
    for ax, (key, unit, cmap, m, reached) in zip(np.atleast_1d(axes), panels, strict=True):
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
    return style.save(fig, path)


def setups_trajectories(path: str | Path, world, traces, seed: int) -> Path:
    """Figure 9, bottom: each setup's navigation trajectory (truth) on the true `world`.
    `traces`: (setup, truth (n, ≥2) x, y, label, collisions (k, 3) x, y, under-overhang flag)."""
    plt = style.pyplot()
    fig, ax = plt.subplots(figsize=(10, 7), dpi=style.DPI)
    world_background(ax, world)
    for setup, tr, label, hits in traces:
        color = style.SETUP_COLORS.get(setup)
        ax.plot(tr[:, 0], tr[:, 1], "-", color=color, lw=1.4, label=label)
        ax.plot(tr[-1, 0], tr[-1, 1], "x", color=color, ms=9, mew=2)
        for over, marker in ((0.0, "o"), (1.0, "*")):
            h = hits[hits[:, 2] == over] if len(hits) else hits
            if len(h):
                ax.plot(h[:, 0], h[:, 1], marker, mfc="none", mec=color, ms=13, mew=1.6)
    ax.plot([], [], "*", mfc="none", mec="k", ms=13, label="collision under an overhang")
    ax.plot([], [], "o", mfc="none", mec="k", ms=11, label="other collision")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Navigation trajectories (truth) of the four setups, seed {seed}; × = end")
    fig.tight_layout()
    return style.save(fig, path)


def desk_maps(path: str | Path, panels, outlines, bounds, desk: str, seed: int) -> Path:
    """Each setup's saved map around a desk with the desk's true outlines. `panels`: (setup,
    map triple (grid, resolution, origin) or None, overhang recall); `outlines`: (outline
    (k, 2), is a top) per part; `bounds`: ((x0, y0), (x1, y1))."""
    plt = style.pyplot()
    (x0, y0), (x1, y1) = bounds
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.6), dpi=style.DPI)
    axes = np.atleast_1d(axes)
    for ax, (setup, saved, recall) in zip(axes, panels, strict=True):
        if saved is None:
            ax.set_axis_off()
            continue
        g, res, o = saved
        ext = style.map_extent(g.shape, res, o)
        ax.imshow(style.map_image(g), origin="lower", cmap="gray", vmin=0, vmax=1, extent=ext)
        for outline, top in outlines:
            q = np.vstack([outline, outline[:1]])
            ax.plot(q[:, 0], q[:, 1], "-", color="red" if top else "tab:blue", lw=1.2)
        ax.set_title(f"{setup}: overhang edges in map {recall * 100:.0f}%", fontsize=9)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.suptitle(f"Saved SLAM maps around {desk} (seed {seed}): red = top, blue = legs")
    fig.tight_layout()
    return style.save(fig, path)


def environment_bars(path: str | Path, envs, mappers, panels, title: str) -> Path:
    """Figure 11: grouped bars per environment and mapper with error bars. `panels`: (label,
    {mapper: (means per environment, CI half-widths)})."""
    plt = style.pyplot()
    width = 0.8 / max(len(mappers), 1)
    fig, axes = plt.subplots(1, len(panels), figsize=(12, 4), dpi=style.DPI)
    for ax, (label, bars) in zip(np.atleast_1d(axes), panels, strict=True):
        for j, m in enumerate(mappers):
            means, cis = bars[m]
            x = np.arange(len(envs)) + (j - (len(mappers) - 1) / 2) * width
            ax.bar(x, means, width, yerr=cis, capsize=3, color=style.MAPPER_COLORS[m], label=m)
        ax.set_xticks(range(len(envs)), envs)
        ax.set_ylabel(label)
        ax.set_title(label.split(" ")[0].capitalize() + " per environment")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return style.save(fig, path)


def particle_clouds(path: str | Path, rows, title: str) -> Path:
    """Figure 10: SLAM particle clouds around the true pose. `rows`: one list per mapper of
    panels (mapper, title, particles (n, ≥2), true (x, y)); a dashed circle of 0.5 m."""
    plt = style.pyplot()
    ncol = max(len(r) for r in rows)
    fig, axes = plt.subplots(
        len(rows), ncol, figsize=(3 * ncol, 3.3 * len(rows)), dpi=100, squeeze=False
    )
    for row, panels in enumerate(rows):
        for col, (mapper, name, p, (tx, ty)) in enumerate(panels):
            ax = axes[row, col]
            ax.scatter(p[:, 0], p[:, 1], s=2, alpha=0.4, color=style.MAPPER_COLORS.get(mapper))
            ax.plot(tx, ty, "k+", ms=12, mew=2, label="truth")
            ax.add_patch(plt.Circle((tx, ty), 0.5, fill=False, ls="--", color="0.4"))
            ax.set_xlim(tx - 0.8, tx + 0.8)
            ax.set_ylim(ty - 0.8, ty + 0.8)
            ax.set_aspect("equal")
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("x (m)")
            if col == 0:
                ax.set_ylabel("y (m)")
    fig.suptitle(title)
    fig.tight_layout()
    return style.save(fig, path)


def paired_differences(path: str | Path, names, panels, title: str) -> Path:
    """The conditions sweep: a paired difference per condition with its CI. `panels`:
    (x label, differences, CI below, CI above), one value per name."""
    plt = style.pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(12, 4), dpi=style.DPI)
    for ax, (label, d, lo, hi) in zip(np.atleast_1d(axes), panels, strict=True):
        y = np.arange(len(names))
        ax.errorbar(d, y, xerr=[lo, hi], fmt="o", color="tab:green", capsize=4)
        ax.axvline(0.0, color="0.4", lw=1)
        ax.set_yticks(y, names)
        ax.invert_yaxis()
        ax.set_xlabel(label)
    fig.suptitle(title)
    fig.tight_layout()
    return style.save(fig, path)
