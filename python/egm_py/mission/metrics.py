"""What a mission measures: per segment (distance, time, goal reached, contacts, errors,
overlap), per phase (the segments, CPU per module, trajectories, commands)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

MODULES = ("fusion", "slam", "amcl", "planning", "dwa", "sim")


@dataclass(frozen=True)
class SegmentContact:
    """A contact of the robot (`egm_py.sim.Contact`) classified: `driving` when the robot
    drove into it (a collision; `cmd_v`, `odom_v` the commanded and measured speeds,
    `approach` its speed toward the part), else a walking person struck the robot, which
    stood or was moving away from them (`approach` <= 0.02 m/s)."""

    time: float
    object: str
    part: str
    driving: bool
    cmd_v: float = 0.0
    odom_v: float = 0.0
    approach: float = 0.0

    def __str__(self) -> str:
        if self.driving:
            how = f"driving: cmd v={self.cmd_v:.2f}, odom v={self.odom_v:.2f}"
        elif abs(self.cmd_v) > 0.02 or abs(self.odom_v) > 0.05:
            how = f"moving away: cmd v={self.cmd_v:.2f}, toward it {self.approach:.2f}"
        else:
            how = "standing"
        return f"{self.time:.1f}:{self.object}:{self.part}({how})"


@dataclass
class Segment:
    """One leg of the tour (start -> goal) with its figures."""

    phase: str
    index: int
    name: str
    goal: tuple[float, float]
    distance: float = 0.0
    time: float = 0.0
    reached: bool = False
    final_error: float = math.nan  # true distance to the goal at the end (m)
    collisions: int = 0  # contacts the robot drove into (translating toward them)
    struck: int = 0  # a walking person ran into the robot standing or moving away
    shortest: float = math.nan  # shortest collision-free path on the true world (m)
    #: The least clearance (m) beyond the robot's disc along that path (`narrowest`).
    narrowest: float = math.nan
    #: Each contact, classified (the CSV writes them as "t:object:part(how); ...").
    contacts: list[SegmentContact] = field(default_factory=list)
    v_mean: float = math.nan  # commanded linear velocity: mean and standard deviation (m/s)
    v_std: float = math.nan
    w_std: float = math.nan  # commanded angular velocity: standard deviation (rad/s)
    loc_error_mean: float = math.nan
    loc_error_max: float = math.nan
    overlap_mean: float = math.nan
    replans: int = 0
    recoveries: int = 0
    static_freed: int = 0  # saved-map cells the cameras saw free (`static_clear_from`)
    end: str = ""  # goal_reached / timeout / exhausted
    _err: list = field(default_factory=list, repr=False)
    _ovl: list = field(default_factory=list, repr=False)
    #: The shortest collision-free path (N, 2) behind `shortest` (None: no path).
    _reference: np.ndarray | None = field(default=None, repr=False)

    def close(self) -> None:
        if self._err:
            self.loc_error_mean = float(np.mean(self._err))
            self.loc_error_max = float(np.max(self._err))
        if self._ovl:
            self.overlap_mean = float(np.mean(self._ovl))

    def row(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if not k.startswith("_")}
        d["goal"] = f"{self.goal[0]:.2f} {self.goal[1]:.2f}"
        d["contacts"] = "; ".join(str(c) for c in self.contacts)
        return d


@dataclass
class PhaseResult:
    phase: str
    segments: list[Segment]
    cpu: dict[str, float]
    truth: np.ndarray  # (n, 4): t, x, y, θ
    estimate: np.ndarray  # (n, 4): t, x, y, θ (SLAM best pose / AMCL pose)
    wall_time: float = 0.0
    #: (n, 5): t, commanded v, ω, measured v, ω (one row per control tick).
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    #: (n, 4): t, var x, var y, cov xy of AMCL's estimate at each of its updates
    #: (navigation only; empty for mapping).
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def totals(self) -> dict:
        s = self.segments
        err = np.concatenate([np.asarray(x._err) for x in s]) if s else np.zeros(0)
        ovl = np.concatenate([np.asarray(x._ovl) for x in s]) if s else np.zeros(0)
        return {
            "distance": sum(x.distance for x in s),
            "time": sum(x.time for x in s),
            "reached": sum(x.reached for x in s),
            "goals": len(s),
            "collisions": sum(x.collisions for x in s),
            "struck": sum(x.struck for x in s),
            "shortest": sum(x.shortest for x in s),
            "loc_error_mean": float(err.mean()) if err.size else math.nan,
            "loc_error_max": float(err.max()) if err.size else math.nan,
            "overlap_mean": float(ovl.mean()) if ovl.size else math.nan,
        }


# ----- the paper's metrics (§4.2), from a phase's per-tick command log -----

#: The velocity-stability criterion (docs/paper.md, "stable / not stable"): a trace is
#: unstable when more than `STABILITY_MAX_FRACTION` of its driving ticks deviate from the
#: trace's centred running median over `STABILITY_WINDOW` s by more than
#: `STABILITY_THRESHOLD` × the speed limit.
STABILITY_WINDOW = 1.0
STABILITY_THRESHOLD = 0.1
STABILITY_MAX_FRACTION = 0.1


def odometry_distance(commands: np.ndarray) -> float:
    """The paper's distance: Σ|v_x|·Δt over the odometry's forward speed (column 3 of a
    phase's `commands`: t, cmd v, cmd ω, odom v, odom ω), Δt between consecutive ticks."""
    c = np.asarray(commands, dtype=float).reshape(-1, 5)
    if len(c) < 2:
        return 0.0
    dt = np.diff(c[:, 0])
    # A stamp gap (the brake tick between legs) is one control period, not the gap.
    period = float(np.median(dt))
    dt = np.minimum(dt, period)
    return float(np.sum(np.abs(c[1:, 3]) * dt))


def battery_rule(distance: float) -> tuple[float, float]:
    """The paper's battery rule (§4.2): the charge falls by Δd·0.01 % and the voltage by
    Δd·0.01 % per distance step Δd (m), so over a run by distance·0.01 each."""
    if not (math.isfinite(distance) and distance >= 0):
        raise ValueError(f"battery_rule: distance = {distance!r}: must be finite and >= 0")
    return 0.01 * distance, 0.01 * distance


def cpu_usage_percent(cpu_seconds: float, duration: float) -> float:
    """CPU usage as a percentage of one core: process time over the run's (simulated)
    duration × 100."""
    if not (math.isfinite(duration) and duration > 0):
        return math.nan
    return 100.0 * cpu_seconds / duration


def running_median(x: np.ndarray, k: int) -> np.ndarray:
    """Centred running median over `k` samples (odd; the ends use the samples there)."""
    x = np.asarray(x, dtype=float)
    h = k // 2
    pad = np.pad(x, h, mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * h + 1)
    return np.median(win, axis=1)


def unstable_fraction(
    t: np.ndarray,
    x: np.ndarray,
    limit: float,
    window: float = STABILITY_WINDOW,
    threshold: float = STABILITY_THRESHOLD,
    moving: np.ndarray | None = None,
) -> float:
    """The fraction of ticks (of those where `moving`, default all) at which the velocity
    trace `x` deviates from its centred running median over `window` s by more than
    `threshold` × `limit`. A median follows the intended changes of speed (a ramp, a stop
    at a goal, a turn on the spot) and leaves out what oscillates about them (DWA
    switching between trajectories, stop-and-go), which is what "not stable" means."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    if len(x) < 3:
        return math.nan
    period = float(np.median(np.diff(t)))
    k = max(3, int(round(window / period)) | 1)
    dev = np.abs(x - running_median(x, k)) > threshold * limit
    m = np.ones(len(x), dtype=bool) if moving is None else np.asarray(moving, dtype=bool)
    return float(dev[m].mean()) if m.any() else math.nan


def velocity_stability(commands: np.ndarray, v_limit: float, w_limit: float) -> dict[str, float]:
    """The paper's "stable / not stable" for the linear and angular velocity, from the
    odometry's speeds in a phase's `commands`: `unstable_v` / `unstable_w` (fractions, see
    `unstable_fraction`; over the ticks the robot is commanded to move) and `stable_v` /
    `stable_w` (1 when the fraction is at most `STABILITY_MAX_FRACTION`)."""
    c = np.asarray(commands, dtype=float).reshape(-1, 5)
    moving = (np.abs(c[:, 1]) > 1e-3) | (np.abs(c[:, 2]) > 1e-3)
    out = {}
    for name, col, limit in (("v", 3, v_limit), ("w", 4, w_limit)):
        f = unstable_fraction(c[:, 0], c[:, col], limit, moving=moving)
        out[f"unstable_{name}"] = f
        out[f"stable_{name}"] = float(f <= STABILITY_MAX_FRACTION) if math.isfinite(f) else math.nan
    return out
