"""`egm view`: a recorded run (recording.npz) as a rerun recording (run.rrd) when rerun-sdk
is installed, or as static matplotlib figures. Both also write the trajectories of each
phase (truth and estimate) as TUM and KITTI files.

Rerun layout, all in the world frame (metres, z up) on the timeline `sim_time` (s; the
navigation phase follows the mapping phase, see `recording.phase_offsets`), per phase P:
`world/P/map` (the map snapshots as a textured quad), `world/P/scan` (the merged scan
placed with the estimate), `world/P/particles`, `world/P/truth` and `world/P/estimate`
(trajectories so far), `world/P/robot` (footprint circle of robot_radius at the true pose);
`error/position/P` (m) and `error/heading/P` (deg): estimate − truth at every tick. A
blueprint lays out the world view beside the two error plots.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from egm_py.recording import Phase, Recording, phase_offsets

TRUTH_COLOR = (40, 170, 60)
ESTIMATE_COLOR = (255, 140, 0)
SCAN_COLOR = (220, 30, 30)
PARTICLE_COLOR = (60, 110, 255)
#: The trajectories are re-logged this often (s of sim time): each log carries the whole
#: path so far, so logging every tick would grow the file with the square of its length.
TRAIL_PERIOD = 1.0


def have_rerun() -> bool:
    try:
        import rerun  # noqa: F401
    except ImportError:
        return False
    return True


def map_texture(cells: np.ndarray) -> np.ndarray:
    """Stored map cells (uint8 percent, 255 unknown) -> RGB image, image row 0 = map row 0:
    free white, occupied black, unknown light blue-grey."""
    known = cells != 255
    grey = np.where(known, 255 - np.rint(cells.astype(np.float32) * 2.55), 0).astype(np.uint8)
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    rgb[~known] = (190, 200, 215)
    return rgb


def map_quad(shape, resolution: float, origin) -> tuple[np.ndarray, np.ndarray]:
    """World corners (4, 3) of a map and their texture coordinates (4, 2). Rerun's UV
    origin is the image's top-left, so v = 0 is image row 0, which is map row 0 (the
    bottom, at the origin's side)."""
    h, w = shape
    x0, y0, th = origin
    c, s = math.cos(th), math.sin(th)
    local = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=np.float64) * resolution
    world = np.column_stack(
        [x0 + c * local[:, 0] - s * local[:, 1], y0 + s * local[:, 0] + c * local[:, 1], [0] * 4]
    )
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)
    return world.astype(np.float32), uv


def footprint(pose, radius: float, n: int = 32) -> np.ndarray:
    """Closed circle of `radius` around `pose` plus a heading stroke, as (n + 3, 3) points."""
    a = np.linspace(0, 2 * math.pi, n + 1)
    x, y, th = pose
    ring = np.column_stack([x + radius * np.cos(a), y + radius * np.sin(a), np.zeros(n + 1)])
    nose = [[x, y, 0.0], [x + radius * math.cos(th), y + radius * math.sin(th), 0.0]]
    return np.vstack([ring, nose[::-1]]).astype(np.float32)


def _xyz(xy: np.ndarray) -> np.ndarray:
    return np.column_stack([xy[:, 0], xy[:, 1], np.zeros(len(xy))]).astype(np.float32)


def write_rrd(rec: Recording, out: str | Path) -> Path:
    """Writes the rerun recording of `rec` to `out` (.rrd) without spawning a viewer."""
    import rerun as rr

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stream = rr.RecordingStream("egm", recording_id=str(rec.path.resolve()))
    stream.save(out)
    stream.set_log_time_enabled(False)
    stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    stream.send_blueprint(_blueprint())
    radius = float(rec.meta.get("robot_radius", 0.25))
    offsets = phase_offsets(rec)
    for name, ph in rec.phases.items():
        _log_phase(rr, stream, f"world/{name}", ph, offsets[name], radius)
        if len(ph):
            time = rr.TimeColumn("sim_time", duration=ph.t + offsets[name])
            for what, err in (("position", position_error(ph)), ("heading", heading_error(ph))):
                stream.send_columns(
                    f"error/{what}/{name}", indexes=[time], columns=rr.Scalars.columns(scalars=err)
                )
    stream.flush()
    stream.disconnect()
    return out


def _blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="world (m, z up)"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="error/position", name="position error (m)"),
                rrb.TimeSeriesView(origin="error/heading", name="heading error (deg)"),
            ),
            column_shares=[3, 2],
        )
    )


def _log_phase(rr, stream, root: str, ph: Phase, off: float, radius: float) -> None:
    for k, t in enumerate(ph.map_t):
        stream.set_time("sim_time", duration=float(t) + off)
        cells = ph.map_cells(k)
        corners, uv = map_quad(cells.shape, float(ph.map_resolution[k]), ph.map_origin[k])
        stream.log(
            f"{root}/map",
            rr.Mesh3D(
                vertex_positions=corners,
                triangle_indices=[[0, 1, 2], [0, 2, 3]],
                vertex_texcoords=uv,
                albedo_texture=map_texture(cells),
            ),
        )
    for k, t in enumerate(ph.particle_t):
        stream.set_time("sim_time", duration=float(t) + off)
        p = ph.particles(k)
        stream.log(
            f"{root}/particles",
            rr.Points3D(_xyz(p[:, :2]), colors=PARTICLE_COLOR, radii=0.02),
        )
    last_trail = -math.inf
    for i, t in enumerate(ph.t):
        stream.set_time("sim_time", duration=float(t) + off)
        stream.log(
            f"{root}/scan", rr.Points3D(_xyz(ph.scan_points(i)), colors=SCAN_COLOR, radii=0.02)
        )
        stream.log(
            f"{root}/robot",
            rr.LineStrips3D([footprint(ph.truth[i], radius)], colors=TRUTH_COLOR, radii=0.01),
        )
        if t - last_trail >= TRAIL_PERIOD or i == len(ph.t) - 1:
            last_trail = t
            for what, poses, color in (
                ("truth", ph.truth, TRUTH_COLOR),
                ("estimate", ph.estimate, ESTIMATE_COLOR),
            ):
                stream.log(
                    f"{root}/{what}",
                    rr.LineStrips3D([_xyz(poses[: i + 1, :2])], colors=color, radii=0.015),
                )


# ----- static figures -----
def position_error(ph: Phase) -> np.ndarray:
    """|estimate − truth| in the plane at every tick (m)."""
    return np.hypot(ph.estimate[:, 0] - ph.truth[:, 0], ph.estimate[:, 1] - ph.truth[:, 1])


def heading_error(ph: Phase) -> np.ndarray:
    """Estimate − truth heading, wrapped to (−180, 180] degrees."""
    d = ph.estimate[:, 2] - ph.truth[:, 2]
    return np.degrees((d + np.pi) % (2 * np.pi) - np.pi)


def write_static(rec: Recording, out_dir: str | Path) -> list[Path]:
    """PNG figures in `out_dir` (drawn by `egm_py.plots`): per phase the final map with the
    true and estimated trajectories, the error over time, and the last particle snapshot
    of each phase."""
    from egm_py import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    title = _title(rec)
    written = []
    for name, ph in rec.phases.items():
        final = ph.map() if len(ph.map_t) else None
        path = out_dir / f"{name}_map.png"
        written.append(plots.phase_map(path, name, final, ph.truth, ph.estimate, title))
    offsets = phase_offsets(rec)
    series = {
        name: (ph.t + offsets[name], position_error(ph), heading_error(ph))
        for name, ph in rec.phases.items()
    }
    written.append(plots.errors_over_time(out_dir / "error.png", series, title))
    panels = [_particle_panel(ph) for ph in rec.phases.values() if len(ph.particle_t)]
    if panels:
        written.append(plots.particle_snapshots(out_dir / "particles.png", panels, title))
    return written


def _particle_panel(ph: Phase) -> dict:
    """The last particle snapshot of a phase with the true and estimated pose at its time."""
    t = float(ph.particle_t[-1])
    i = int(np.clip(np.searchsorted(ph.t, t), 0, len(ph.t) - 1)) if len(ph.t) else None
    return {
        "name": ph.name,
        "t": t,
        "particles": ph.particles(len(ph.particle_t) - 1),
        "snapshot": ph.map() if len(ph.map_t) else None,
        "truth": ph.truth[i] if i is not None else None,
        "estimate": ph.estimate[i] if i is not None else None,
    }


def _title(rec: Recording) -> str:
    keys = ("scenario", "setup", "mapper", "seed")
    parts = [f"{k} {rec.meta[k]}" for k in keys if k in rec.meta]
    return ", ".join(parts) if parts else str(rec.path.parent)


def write_trajectories(rec: Recording, out_dir: str | Path) -> list[Path]:
    """Per phase, `P_truth` and `P_estimate` as .tum and .kitti files in `out_dir`."""
    from egm_py import write_kitti, write_tum

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, ph in rec.phases.items():
        for what, poses in (("truth", ph.truth), ("estimate", ph.estimate)):
            if not len(poses):
                continue
            stamped = np.column_stack([ph.t, poses])
            for ext, write in (("tum", write_tum), ("kitti", write_kitti)):
                written.append(out_dir / f"{name}_{what}.{ext}")
                write(str(written[-1]), stamped)
    return written
