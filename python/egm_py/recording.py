"""What a run records for `egm view` and `egm export`: per phase, every control tick's poses
and merged scan, particle snapshots and map snapshots, saved as one compressed
`recording.npz` in the run directory.

Layout of the .npz (all arrays, no pickles): `meta` (JSON text) and, per phase P,
`P.t` (n,), `P.truth`/`P.estimate`/`P.odom` (n, 3), `P.scan_angles` (n, 2: angle_min,
angle_increment), `P.ranges` (n, beams) float32, `P.particle_t` (k,), `P.particle_start`
(k + 1,) row offsets into `P.particles` (sum N, 4) float32, `P.map_t` (m,), `P.map_shape`
(m, 2), `P.map_start` (m + 1,) offsets into `P.map_cells` (uint8: 0..100 = occupancy
percent, 255 = unknown, row 0 = bottom), `P.map_resolution` (m,), `P.map_origin` (m, 3).
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PHASES = ("mapping", "navigation")
FILE_NAME = "recording.npz"
#: Map cell value of an unknown cell; known cells hold the occupancy in percent.
UNKNOWN = 255


def encode_grid(grid: np.ndarray) -> np.ndarray:
    """Occupancy probabilities (0..1, negative = unknown) -> uint8 percent, 255 unknown."""
    g = np.asarray(grid, dtype=np.float32)
    known = g >= 0  # False for negative and NaN
    out = np.full(g.shape, UNKNOWN, dtype=np.uint8)
    out[known] = np.rint(np.minimum(g[known], 1.0) * 100.0)
    return out


def decode_grid(cells: np.ndarray) -> np.ndarray:
    """uint8 percent (255 unknown) -> float32 probabilities with -1 unknown."""
    out = cells.astype(np.float32) / 100.0
    out[cells == UNKNOWN] = -1.0
    return out


def _pose(name: str, phase: str, t: float, value) -> tuple[float, float, float]:
    try:
        x, y, th = (float(v) for v in value)
    except (TypeError, ValueError) as e:
        raise ValueError(f"recording {phase} t={t}: {name} = {value!r}: expected (x, y, θ)") from e
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
        raise ValueError(f"recording {phase} t={t}: {name} = {value!r}: must be finite")
    return x, y, th


class _PhaseLog:
    """What one phase collects while running (lists; arrays are built at save)."""

    def __init__(self) -> None:
        self.ticks: list[tuple[float, ...]] = []  # t, truth, estimate, odom (10 numbers)
        self.angles: list[tuple[float, float]] = []
        self.ranges: list[np.ndarray] = []
        self.particle_t: list[float] = []
        self.particles: list[np.ndarray] = []
        self.map_t: list[float] = []
        self.maps: list[np.ndarray] = []
        self.map_res: list[float] = []
        self.map_origin: list[tuple[float, float, float]] = []

    def arrays(self, p: str) -> dict[str, np.ndarray]:
        ticks = np.asarray(self.ticks, dtype=np.float64).reshape(-1, 10)
        beams = len(self.ranges[0]) if self.ranges else 0
        sizes = np.array([len(a) for a in self.particles], dtype=np.int64)
        shapes = np.array([m.shape for m in self.maps], dtype=np.int64).reshape(-1, 2)
        return {
            f"{p}.t": ticks[:, 0],
            f"{p}.truth": ticks[:, 1:4],
            f"{p}.estimate": ticks[:, 4:7],
            f"{p}.odom": ticks[:, 7:10],
            f"{p}.scan_angles": np.asarray(self.angles, dtype=np.float64).reshape(-1, 2),
            f"{p}.ranges": (
                np.stack(self.ranges) if self.ranges else np.zeros((0, beams), np.float32)
            ),
            f"{p}.particle_t": np.asarray(self.particle_t, dtype=np.float64),
            f"{p}.particle_start": np.concatenate([[0], np.cumsum(sizes)]),
            f"{p}.particles": (
                np.concatenate(self.particles) if self.particles else np.zeros((0, 4), np.float32)
            ),
            f"{p}.map_t": np.asarray(self.map_t, dtype=np.float64),
            f"{p}.map_shape": shapes,
            f"{p}.map_start": np.concatenate([[0], np.cumsum(shapes.prod(axis=1))]),
            f"{p}.map_cells": (
                np.concatenate([m.ravel() for m in self.maps])
                if self.maps
                else np.zeros(0, np.uint8)
            ),
            f"{p}.map_resolution": np.asarray(self.map_res, dtype=np.float64),
            f"{p}.map_origin": np.asarray(self.map_origin, dtype=np.float64).reshape(-1, 3),
        }


class Recorder:
    """Collects a run tick by tick (see the module docstring for what); `save()` writes it."""

    def __init__(self, map_period: float = 5.0):
        if not (math.isfinite(map_period) and map_period >= 0):
            raise ValueError(f"recording: map_period = {map_period!r}: must be finite and >= 0")
        self.map_period = float(map_period)
        self._phases: dict[str, _PhaseLog] = {}
        self._meta: dict = {}

    def _phase(self, phase: str) -> _PhaseLog:
        if phase not in PHASES:
            raise ValueError(f"recording: phase = {phase!r}: expected one of {', '.join(PHASES)}")
        return self._phases.setdefault(phase, _PhaseLog())

    @staticmethod
    def _time(phase: str, t: float, last: list[float], what: str) -> float:
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"recording {phase}: {what} time {t!r} is not finite")
        if last and t < last[-1]:
            raise ValueError(
                f"recording {phase}: {what} time {t} runs backwards (previous {last[-1]})"
            )
        return t

    def tick(self, phase: str, t: float, truth, estimate, odom, scan) -> None:
        """One control tick: poses (x, y, θ) and the merged scan (an `egm_py.LaserScan`)
        in base_link (NaN invalid, +inf no return)."""
        log = self._phase(phase)
        t = self._time(phase, t, [row[0] for row in log.ticks[-1:]], "tick")
        poses = [_pose(n, phase, t, v) for n, v in (("truth", truth), ("estimate", estimate))]
        poses.append(_pose("odom", phase, t, odom))
        try:
            amin, ainc, ranges = scan.angle_min, scan.angle_increment, scan.ranges
        except AttributeError as e:
            raise ValueError(f"recording {phase} t={t}: scan: expected a LaserScan") from e
        r = np.array(ranges, dtype=np.float32)
        if r.ndim != 1:
            raise ValueError(f"recording {phase} t={t}: scan ranges shape {r.shape}: expected (n,)")
        if log.ranges and len(r) != len(log.ranges[0]):
            raise ValueError(
                f"recording {phase} t={t}: scan has {len(r)} beams, earlier scans of this"
                f" phase {len(log.ranges[0])} (the merged scan's layout must stay fixed)"
            )
        log.ticks.append((t, *poses[0], *poses[1], *poses[2]))
        log.angles.append((float(amin), float(ainc)))
        log.ranges.append(r)

    def particles(self, phase: str, t: float, particles) -> None:
        """A particle snapshot: (N, 4) x, y, θ, weight."""
        log = self._phase(phase)
        t = self._time(phase, t, log.particle_t[-1:], "particles")
        p = np.array(particles, dtype=np.float32)
        if p.ndim != 2 or p.shape[1] != 4 or len(p) == 0:
            raise ValueError(
                f"recording {phase} t={t}: particles shape {p.shape}: expected (N >= 1, 4)"
            )
        log.particle_t.append(t)
        log.particles.append(p)

    def wants_map(self, phase: str, t: float) -> bool:
        """True when no map of `phase` was recorded yet or `map_period` s have passed."""
        log = self._phase(phase)
        return not log.map_t or float(t) - log.map_t[-1] >= self.map_period

    def map(self, phase: str, t: float, grid, resolution: float, origin) -> None:
        """A map snapshot: probabilities (H, W) 0..1, -1 unknown, row 0 = bottom."""
        log = self._phase(phase)
        t = self._time(phase, t, log.map_t[-1:], "map")
        g = np.asarray(grid)
        if g.ndim != 2 or g.size == 0:
            raise ValueError(f"recording {phase} t={t}: map grid shape {g.shape}: expected (H, W)")
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"recording {phase} t={t}: map resolution {resolution!r}: must be > 0")
        log.map_t.append(t)
        log.maps.append(encode_grid(g))
        log.map_res.append(float(resolution))
        log.map_origin.append(_pose("map origin", phase, t, origin))

    def meta(self, **kv) -> None:
        """Run facts as JSON-able values: robot_radius (m, the footprint `egm view` draws),
        scenario, setup, mapper, seed (figure titles), range_min/range_max (m, the merged
        scan's, for the exported LaserScan headers), anything else worth keeping."""
        try:
            json.dumps(kv)
        except TypeError as e:
            raise ValueError(f"recording meta: {e}") from e
        self._meta.update(kv)

    def save(self, path: str | Path) -> Path:
        """Writes `path/recording.npz` (or `path` itself if it ends in .npz); returns it."""
        p = Path(path)
        if p.suffix != ".npz":
            p.mkdir(parents=True, exist_ok=True)
            p = p / FILE_NAME
        arrays = {"meta": np.array(json.dumps(self._meta))}
        arrays["phases"] = np.array(list(self._phases))
        for name, log in self._phases.items():
            arrays.update(log.arrays(name))
        _write_npz(p, arrays)
        return p

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        """Reads a saved recording (a run directory or the .npz)."""
        return Recording.load(path)


def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Like np.savez_compressed, but with zlib level 1: float32 ranges hardly compress
    better at higher levels, and level 1 is several times faster."""
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for key, a in arrays.items():
            with z.open(key + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    tmp.replace(path)


@dataclass(frozen=True)
class MapSnapshot:
    t: float
    grid: np.ndarray  # float32 (H, W): probability 0..1, -1 unknown, row 0 = bottom
    resolution: float
    origin: tuple[float, float, float]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres (for matplotlib's imshow)."""
        h, w = self.grid.shape
        x0, y0 = self.origin[0], self.origin[1]
        return (x0, x0 + w * self.resolution, y0, y0 + h * self.resolution)


class Phase:
    """One phase of a recording, read-only: tick arrays plus particle and map snapshots."""

    def __init__(self, name: str, data, path: Path):
        def get(key: str) -> np.ndarray:
            full = f"{name}.{key}"
            if full not in data:
                raise ValueError(f"{path}: recording has no array {full!r}")
            a = data[full]
            a.setflags(write=False)
            return a

        self.name = name
        self.t = get("t")
        self.truth = get("truth")
        self.estimate = get("estimate")
        self.odom = get("odom")
        self.scan_angles = get("scan_angles")
        self.ranges = get("ranges")
        self.particle_t = get("particle_t")
        self._pstart = get("particle_start")
        self._particles = get("particles")
        self.map_t = get("map_t")
        self._mshape = get("map_shape")
        self._mstart = get("map_start")
        self._cells = get("map_cells")
        self.map_resolution = get("map_resolution")
        self.map_origin = get("map_origin")
        n = len(self.t)
        for key, a in (("truth", self.truth), ("estimate", self.estimate), ("ranges", self.ranges)):
            if len(a) != n:
                raise ValueError(f"{path}: {name}.{key} has {len(a)} rows, {name}.t has {n}")

    def __len__(self) -> int:
        return len(self.t)

    def particles(self, i: int) -> np.ndarray:
        """Particle snapshot `i`: (N, 4) float32 x, y, θ, weight."""
        return self._particles[self._pstart[i] : self._pstart[i + 1]]

    def map(self, i: int = -1) -> MapSnapshot:
        """Map snapshot `i` (default: the last), probabilities with -1 unknown."""
        cells = self.map_cells(i)
        res, origin = float(self.map_resolution[i]), tuple(self.map_origin[i])
        return MapSnapshot(float(self.map_t[i]), decode_grid(cells), res, origin)

    def map_cells(self, i: int) -> np.ndarray:
        """Map snapshot `i` as stored: uint8 (H, W), 0..100 percent, 255 unknown."""
        i = range(len(self.map_t))[i]  # negative indices, IndexError when out of range
        h, w = self._mshape[i]
        return self._cells[self._mstart[i] : self._mstart[i + 1]].reshape(h, w)

    def scan_points(self, i: int, pose=None) -> np.ndarray:
        """Tick `i`'s finite returns as (M, 2) points in the world, placed with `pose`
        (default: the estimate at that tick)."""
        x, y, th = self.estimate[i] if pose is None else pose
        amin, ainc = self.scan_angles[i]
        r = self.ranges[i]
        ok = np.isfinite(r)
        a = th + amin + ainc * np.flatnonzero(ok)
        return np.column_stack([x + r[ok] * np.cos(a), y + r[ok] * np.sin(a)])


class Recording:
    """A saved run: `meta` (dict) and `phases` (name -> Phase), in recording order."""

    def __init__(self, meta: dict, phases: dict[str, Phase], path: Path):
        self.meta = meta
        self.phases = phases
        self.path = path

    def __getitem__(self, name: str) -> Phase:
        if name not in self.phases:
            raise KeyError(f"{self.path}: no phase {name!r} (has {', '.join(self.phases)})")
        return self.phases[name]

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        p = Path(path)
        if p.is_dir():
            p = p / FILE_NAME
        if not p.exists():
            raise FileNotFoundError(f"{p}: no recording (a run directory holds {FILE_NAME})")
        try:
            with np.load(p, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (zipfile.BadZipFile, ValueError, EOFError) as e:
            raise ValueError(f"{p}: not a recording ({e})") from e
        for key in ("meta", "phases"):
            if key not in data:
                raise ValueError(f"{p}: not a recording (no {key!r} array)")
        meta = json.loads(str(data["meta"]))
        phases = {str(n): Phase(str(n), data, p) for n in data["phases"]}
        return cls(meta, phases, p)


def phase_offsets(rec: Recording) -> dict[str, float]:
    """Seconds to add to each phase's stamps so that the phases follow each other on one
    clock (each phase's simulation starts again at 0): a phase starting before the previous
    one ended is shifted to start one tick period after it."""
    out, end = {}, -math.inf
    for name, ph in rec.phases.items():
        times = [a for a in (ph.t, ph.map_t, ph.particle_t) if len(a)]
        if not times:
            out[name] = 0.0
            continue
        period = float(np.median(np.diff(ph.t))) if len(ph.t) > 1 else 0.1
        start = min(float(a[0]) for a in times)
        off = end + period - start if start <= end else 0.0
        out[name] = off
        end = max(float(a[-1]) for a in times) + off
    return out
