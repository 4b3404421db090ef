"""Breaks a relations score down: by the relations' time span, along and across the
motion, beside the log's own odometry, and by what the reference itself says.

    python scripts/relations_breakdown.py OUT/trajectory.tum LOG.clf LOG.relations

For each relation (t1, t2, reference motion in t1's frame) the trajectory's motion and the
odometry's motion between the scans nearest t1 and t2 are compared with the reference
(the translational error of Kümmerle et al. 2009, as `egm eval`). Printed:

- the mean error per span (< 1 s, 1-2 s, 2-5 s, 5-30 s, >= 30 s) and each span's share of
  the overall mean, trajectory beside odometry;
- the error along and across the reference motion (relations that move > 0.1 m);
- how many reference motions equal the odometry's (within 2 mm: the reference followed
  the odometry there) and the error on those and on the rest;
- the reference's own lateral slip on short relations: a wheeled base moving over an arc
  of heading change dθ ends at y = x·tan(dθ/2) in its start frame, so |y − x·tan(dθ/2)|
  is motion no differential drive makes (wheel slip, or the reference's noise); and how
  far the trajectory and the odometry are from each other there."""

from __future__ import annotations

import argparse
import math

import numpy as np
from egm_py.logs import open_log

SPANS = [(0, 1), (1, 2), (2, 5), (5, 30), (30, math.inf)]


def _yaw(qz: np.ndarray, qw: np.ndarray) -> np.ndarray:
    return 2.0 * np.arctan2(qz, qw)


def _motion(stamps: np.ndarray, poses: np.ndarray, t1: float, t2: float) -> np.ndarray:
    """(x, y, θ) of the pose nearest t2 in the frame of the pose nearest t1."""
    a = poses[int(np.argmin(np.abs(stamps - t1)))]
    b = poses[int(np.argmin(np.abs(stamps - t2)))]
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    dth = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
    return np.array([c * dx + s * dy, -s * dx + c * dy, dth])


def _slip(m: np.ndarray) -> np.ndarray:
    return np.abs(m[:, 1] - m[:, 0] * np.tan(m[:, 2] / 2))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("trajectory", help="TUM trajectory (egm slam's trajectory.tum)")
    p.add_argument("log", help="the log it was made from (its odometry is compared)")
    p.add_argument("relations", help="the log's relations file")
    a = p.parse_args(argv)

    tum = np.loadtxt(a.trajectory, ndmin=2)
    est_t = tum[:, 0]
    est = np.column_stack([tum[:, 1], tum[:, 2], _yaw(tum[:, 6], tum[:, 7])])
    log = open_log(a.log)
    odo_t, odo = np.asarray(log.stamps), np.asarray(log.odom)
    rel = np.loadtxt(a.relations, ndmin=2)
    if rel.shape[1] < 8:
        raise ValueError(f"{a.relations}: expected 8 columns (t1 t2 x y z roll pitch yaw)")
    span = rel[:, 1] - rel[:, 0]
    ref = rel[:, [2, 3, 7]]
    e = np.array([_motion(est_t, est, t1, t2) for t1, t2 in rel[:, :2]])
    o = np.array([_motion(odo_t, odo, t1, t2) for t1, t2 in rel[:, :2]])
    err_e = np.hypot(*(e[:, :2] - ref[:, :2]).T)
    err_o = np.hypot(*(o[:, :2] - ref[:, :2]).T)
    n = len(rel)
    print(f"{n} relations: trajectory {err_e.mean():.4f} m, odometry {err_o.mean():.4f} m")
    print("span (s)    n   trajectory  odometry  share of the mean  mean |motion| (m)")
    for lo, hi in SPANS:
        m = (span >= lo) & (span < hi)
        if m.any():
            print(
                f"[{lo}, {hi})".ljust(10)
                + f"{m.sum():5d}   {err_e[m].mean():.4f}     {err_o[m].mean():.4f}"
                + f"    {err_e[m].sum() / n:.4f}            {np.hypot(*ref[m, :2].T).mean():.2f}"
            )
    length = np.hypot(*ref[:, :2].T)
    moving = length > 0.1
    d = ref[moving, :2] / length[moving, None]
    de = e[moving, :2] - ref[moving, :2]
    do = o[moving, :2] - ref[moving, :2]
    along, across = (de * d).sum(1), de[:, 1] * d[:, 0] - de[:, 0] * d[:, 1]
    along_o = (do * d).sum(1)
    print(
        f"moving ({moving.sum()}): |error| along {np.abs(along).mean():.4f}, across"
        f" {np.abs(across).mean():.4f}; odometry along {np.abs(along_o).mean():.4f}"
    )
    same = np.hypot(*(o[:, :2] - ref[:, :2]).T) < 0.002
    print(
        f"reference = odometry (< 2 mm): {same.sum()} of {n}; trajectory error on them"
        f" {err_e[same].mean() if same.any() else math.nan:.4f}, on the rest"
        f" {err_e[~same].mean() if (~same).any() else math.nan:.4f}"
    )
    short = span < 1
    if short.any():
        slip = _slip(ref[short])
        big = short & (_slip(ref) > 0.03)
        print(
            f"short (< 1 s, {short.sum()}): lateral slip |y - x tan(dθ/2)| of the reference"
            f" {slip.mean():.4f}, trajectory {_slip(e[short]).mean():.4f}, odometry"
            f" {_slip(o[short]).mean():.4f}; reference slips > 3 cm: {big.sum()}, trajectory"
            f" error on them {err_e[big].mean() if big.any() else math.nan:.4f}"
            f" ({err_e[big].sum() / n:.4f} of the mean)"
        )
        gap = np.hypot(*(e[short, :2] - o[short, :2]).T).mean()
        print(f"short: trajectory vs odometry {gap:.4f} m (each vs the reference: above)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
