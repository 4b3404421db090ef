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
    was translating (a collision; `cmd_v`, `odom_v` the commanded and measured speeds),
    else a walking person struck the standing robot."""

    time: float
    object: str
    part: str
    driving: bool
    cmd_v: float = 0.0
    odom_v: float = 0.0

    def __str__(self) -> str:
        if self.driving:
            how = f"driving: cmd v={self.cmd_v:.2f}, odom v={self.odom_v:.2f}"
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
    collisions: int = 0  # contacts while the robot was driving (translating)
    struck: int = 0  # contacts of a walking person with the robot standing still
    shortest: float = math.nan  # shortest collision-free path on the true world (m)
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
