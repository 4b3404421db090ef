"""Writes a copy of a CARMEN log with an odometry fault, to try SLAM on the kind of log the
issue's "1.4 rad odometry gap" came from (the logs in `../shared/datasets/` have none).

    python scripts/odometry_glitch.py IN.clf OUT.clf heading --at T --turn RAD
    python scripts/odometry_glitch.py IN.clf OUT.clf gap --at T --length S

`heading`: from the first line stamped at or after T on, every odometry pose (the FLASER
lines' robot and laser poses, ROBOTLASER1's, ODOM's) is turned by RAD about the first such
pose: the odometry's heading jumps once (a gyro glitch, a heading reset) while the robot
drives on as before. `gap`: every FLASER, ROBOTLASER1 and ODOM line stamped in [T, T + S)
is left out: the log lost S seconds while the robot moved on, so the odometry step across
the gap is real. Stamps are the lines' last field (the logger's). Other lines are copied
unchanged. The relations file of IN still scores OUT: the truth is unchanged."""

from __future__ import annotations

import argparse
import math
import sys

#: Where each kind of line keeps its (x, y, θ) poses: offsets after the ranges for FLASER
#: (laser pose, robot pose), absolute for ODOM. ROBOTLASER1 lines have their own layout.
POSE_LINES = ("FLASER", "ODOM", "ROBOTLASER1")


def _pose_fields(fields: list[str]) -> list[int]:
    """Indices of the x fields of the line's poses (each followed by y, θ)."""
    kind = fields[0]
    if kind == "ODOM":
        return [1]
    if kind == "FLASER":
        n = int(fields[1])
        return [2 + n, 5 + n]
    # ROBOTLASER1 type start fov res maxrange acc remission n ranges... n_remissions
    # remissions... laser_x laser_y laser_θ robot_x robot_y robot_θ ...
    n = int(fields[8])
    m = int(fields[9 + n])
    first = 10 + n + m
    return [first, first + 3]


def _turn(pose, pivot, angle):
    (x, y, th), (px, py) = pose, pivot
    s, c = math.sin(angle), math.cos(angle)
    dx, dy = x - px, y - py
    th = math.atan2(math.sin(th + angle), math.cos(th + angle))
    return px + c * dx - s * dy, py + s * dx + c * dy, th


def glitch(lines, mode: str, at: float, amount: float):
    """The lines of the faulty log (see the module's doc). Raises ValueError naming the
    line of a pose line it cannot read."""
    pivot = None
    for number, line in enumerate(lines, 1):
        fields = line.split()
        if not fields or fields[0] not in POSE_LINES:
            yield line
            continue
        try:
            stamp = float(fields[-1])
            idx = _pose_fields(fields)
            poses = [tuple(float(fields[i + k]) for k in range(3)) for i in idx]
        except (ValueError, IndexError) as e:
            raise ValueError(f"line {number}: a {fields[0]} line this script cannot read") from e
        if mode == "gap":
            if not at <= stamp < at + amount:
                yield line
            continue
        if stamp < at:
            yield line
            continue
        if pivot is None:
            pivot = poses[-1][:2]  # the robot's pose (ODOM's only one)
        for i, pose in zip(idx, poses, strict=True):
            fields[i : i + 3] = (f"{v:.6f}" for v in _turn(pose, pivot, amount))
        yield " ".join(fields) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("log", help="the CARMEN log to copy")
    p.add_argument("out", help="the faulty copy to write")
    p.add_argument("mode", choices=("heading", "gap"))
    p.add_argument("--at", type=float, required=True, help="stamp of the fault (s)")
    p.add_argument("--turn", type=float, help="heading: the jump (rad)")
    p.add_argument("--length", type=float, help="gap: the seconds left out")
    a = p.parse_args(argv)
    amount = a.turn if a.mode == "heading" else a.length
    if amount is None or not math.isfinite(amount):
        p.error(f"{a.mode} needs a finite {'--turn' if a.mode == 'heading' else '--length'}")
    if a.mode == "gap" and amount <= 0:
        p.error(f"--length must be positive, got {amount}")
    try:
        with open(a.log) as f, open(a.out, "w") as out:
            out.writelines(glitch(f, a.mode, a.at, amount))
    except (OSError, ValueError) as e:
        print(f"odometry_glitch.py: {a.log}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
