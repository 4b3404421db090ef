"""Writes a synthetic corridor-ring log with known truth: a CARMEN `.clf` and a
`.relations` file (Kümmerle et al.'s format), to try SLAM on a long loop that the logs in
`../shared/datasets/` do not have.

    python scripts/corridor_ring.py OUT_STEM [--width 400 --height 80 --laps 1.1 --seed 3]

The robot drives the centre line of a 2.4 m corridor round a `width` × `height` m block,
`laps` times, in 5 cm steps at 10 Hz, turning in place at the corners. Both walls have
door recesses (0.8-1.6 m wide, 0.15-0.5 m deep) every `--gap-min`..`--gap-max` m: wide
gaps make long stretches with nothing along the corridor to match. The laser has 180
beams at 1° (centred, as FLASER logs), ±1 cm noise, and reports nothing beyond `--range`
m (those beams read `--range` + 20 m, beyond the usable range). Odometry has a 1 %
scale error and ±3 % noise per step in translation, and a 2 % scale error, a 0.002 rad/m
bias and 0.003 rad/√m noise in heading. Relations: consecutive poses 0.3 m of travel
apart (and turns), plus 400 random pairs. OUT_STEM_truth.npy holds the true poses.

    python scripts/corridor_ring.py OUT_STEM --gap TRAJECTORY.tum

prints instead whether a trajectory closed the loop: the error of its motion from the
first lap's pose to the second lap's at the same place, 5 % of a lap past the start
(where the loop search has had its chance), in the first pose's frame."""

from __future__ import annotations

import argparse
import math

import numpy as np

CORRIDOR = 2.4
STEP = 0.05


def _wall(p0, p1, outward, rng, gap):
    """A straight wall from p0 to p1 with recesses pushed `outward`, as segments."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = np.linalg.norm(p1 - p0)
    u = (p1 - p0) / length
    n = np.asarray(outward, float)
    pts, s = [p0], 0.0
    while True:
        s += rng.uniform(*gap)
        if s + 1.0 > length - 1.0:
            break
        w, d = rng.uniform(0.8, 1.6), rng.uniform(0.15, 0.5)
        a, b = p0 + u * s, p0 + u * (s + w)
        pts += [a, a + n * d, b + n * d, b]
        s += w
    pts.append(p1)
    return [(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


def world(width, height, rng, gap):
    outer = [(0, 0), (width, 0), (width, height), (0, height)]
    c = CORRIDOR
    inner = [(c, c), (width - c, c), (width - c, height - c), (c, height - c)]
    segs = []
    for k in range(4):
        for ring, sign in ((outer, -1.0), (inner, 1.0)):
            a, b = np.array(ring[k], float), np.array(ring[(k + 1) % 4], float)
            d = (b - a) / np.linalg.norm(b - a)
            inward = np.array([-d[1], d[0]])  # towards the block's centre (counter-clockwise)
            segs += _wall(a, b, sign * inward, rng, gap)
    return np.array([[a[0], a[1], b[0], b[1]] for a, b in segs])


def drive(width, height, laps):
    c = CORRIDOR / 2
    corners = [(width - c, c), (width - c, height - c), (c, height - c), (c, c)]
    total = laps * (2 * (width - CORRIDOR) + 2 * (height - CORRIDOR))
    pos, th, travelled, k = np.array([width / 2, c]), 0.0, 0.0, 0
    truth = [(pos[0], pos[1], th)]
    while travelled < total:
        d = np.array(corners[k % 4]) - pos
        heading = math.atan2(d[1], d[0])
        while abs(math.remainder(heading - th, math.tau)) > 0.05:
            th += max(-0.1, min(0.1, math.remainder(heading - th, math.tau)))
            truth.append((pos[0], pos[1], th))
        th = heading
        n = int(np.linalg.norm(d) / STEP)
        for i in range(1, n + 1):
            p = pos + d * i / n
            truth.append((p[0], p[1], th))
            travelled += np.linalg.norm(d) / n
            if travelled >= total:
                break
        pos, k = p, k + 1
    return np.array(truth)


def relative(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return c * dx + s * dy, -s * dx + c * dy, math.remainder(b[2] - a[2], math.tau)


def odometry(truth, rng):
    odo = [truth[0].copy()]
    for a, b in zip(truth[:-1], truth[1:], strict=True):
        lx, ly, dth = relative(a, b)
        lx *= 1.01 + 0.03 * rng.uniform(-1, 1)
        dth = dth * 1.02 + 0.003 * abs(lx) * rng.normal() + 0.002 * lx
        o = odo[-1]
        c, s = math.cos(o[2]), math.sin(o[2])
        odo.append(np.array([o[0] + c * lx - s * ly, o[1] + s * lx + c * ly, o[2] + dth]))
    return np.array(odo)


def scan(segs, pose, angles, max_range, rng):
    a = pose[2] + angles
    dx, dy = np.cos(a)[:, None], np.sin(a)[:, None]
    x1, y1, x2, y2 = (v[None] for v in segs.T)
    ex, ey = x2 - x1, y2 - y1
    den = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((x1 - pose[0]) * ey - (y1 - pose[1]) * ex) / den
        u = ((x1 - pose[0]) * dy - (y1 - pose[1]) * dx) / den
    hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    r = np.where(hit, t, np.inf).min(axis=1)
    out = r + rng.normal(0, 0.01, len(angles))
    out[r > max_range] = max_range + 20.0
    return out


def loop_gap(stem, trajectory):
    truth = np.load(f"{stem}_truth.npy")
    tum = np.loadtxt(trajectory, ndmin=2)
    if len(tum) != len(truth):
        raise ValueError(f"{trajectory}: {len(tum)} poses, the log has {len(truth)} scans")
    est = np.column_stack([tum[:, 1], tum[:, 2], 2 * np.arctan2(tum[:, 6], tum[:, 7])])
    travel = np.r_[0, np.cumsum(np.hypot(*np.diff(truth[:, :2], axis=0).T))]
    start = np.hypot(*(truth[:, :2] - truth[0, :2]).T)
    # the first return to the start, then 5 % of a lap on
    back = int(np.argmax((travel > 10.0) & (start < STEP)))
    if back == 0:
        raise ValueError(f"{stem}: the drive never returns to its start")
    j = int(np.searchsorted(travel, 1.05 * travel[back]))
    i = int(np.searchsorted(travel, travel[j] - travel[back]))
    e = np.subtract(relative(est[i], est[j]), relative(truth[i], truth[j]))
    return e[0], e[1], math.remainder(e[2], math.tau)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", help="output stem: writes OUT.clf, OUT.relations, OUT_truth.npy")
    p.add_argument("--width", type=float, default=400.0)
    p.add_argument("--height", type=float, default=80.0)
    p.add_argument("--laps", type=float, default=1.1)
    p.add_argument("--range", type=float, default=30.0, help="laser range (m)")
    p.add_argument("--gap-min", type=float, default=3.0)
    p.add_argument("--gap-max", type=float, default=14.0)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--gap", metavar="TRAJECTORY", help="score a TUM trajectory of OUT's log")
    a = p.parse_args(argv)
    try:
        return _run(a)
    except (OSError, ValueError) as e:
        p.error(str(e))


def _run(a) -> int:
    if a.gap:
        x, y, th = loop_gap(a.out, a.gap)
        print(
            f"loop gap {math.hypot(x, y):.3f} m (along {x:+.3f}, across {y:+.3f}),"
            f" {math.degrees(th):+.2f} deg"
        )
        return 0
    for name in ("width", "height"):
        if getattr(a, name) < 4 * CORRIDOR:
            raise ValueError(f"--{name} {getattr(a, name)}: must be at least {4 * CORRIDOR} m")
    if not (a.laps > 0 and a.range > 0 and 0 < a.gap_min <= a.gap_max):
        raise ValueError("--laps and --range must be > 0, and 0 < --gap-min <= --gap-max")
    rng = np.random.default_rng(a.seed)
    segs = world(a.width, a.height, rng, (a.gap_min, a.gap_max))
    truth = drive(a.width, a.height, a.laps)
    odo = odometry(truth, rng)
    angles = np.radians(-89.5 + np.arange(180))
    with open(f"{a.out}.clf", "w") as f:
        for i, (t, o) in enumerate(zip(truth, odo, strict=True)):
            ts = 100.0 + 0.1 * i
            pose = f"{o[0]:.6f} {o[1]:.6f} {o[2]:.6f}"
            f.write(f"ODOM {pose} 0.5 0 0 {ts:.6f} synth {ts:.6f}\n")
            ranges = " ".join(f"{v:.3f}" for v in scan(segs, t, angles, a.range, rng))
            f.write(f"FLASER 180 {ranges} {pose} {pose} {ts:.6f} synth {ts:.6f}\n")
    pairs, last, acc = [], 0, 0.0
    for i in range(1, len(truth)):
        acc += np.hypot(*(truth[i, :2] - truth[i - 1, :2])) + 0.3 * abs(
            truth[i, 2] - truth[i - 1, 2]
        )
        if acc > 0.3:
            pairs.append((last, i))
            last, acc = i, 0.0
    for _ in range(400):
        i, j = sorted(rng.choice(len(truth), 2, replace=False))
        pairs.append((i, j))
    with open(f"{a.out}.relations", "w") as f:
        for i, j in pairs:
            x, y, th = relative(truth[i], truth[j])
            f.write(f"{100 + 0.1 * i:.6f} {100 + 0.1 * j:.6f} {x:.6f} {y:.6f} 0 0 0 {th:.6f}\n")
    np.save(f"{a.out}_truth.npy", truth)
    lap = 2 * (a.width - CORRIDOR) + 2 * (a.height - CORRIDOR)
    drift = np.hypot(*(odo[-1, :2] - truth[-1, :2]))
    print(
        f"{len(truth)} scans, {len(segs)} wall segments, lap {lap:.0f} m,"
        f" odometry ends {drift:.1f} m off"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
