"""`egm demo`: the main job on built-in data — map the synthetic world with `egm` and `gm`
over several seeds, score both against the known truth, and write maps and a plot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from egm_py import Slam, plots, synthetic_drive
from egm_py.atomic import AtomicOutput
from egm_py.cli_slam import map_log
from egm_py.progress import Progress


def register(sub) -> None:
    p = sub.add_parser("demo", help="map the built-in synthetic world (no data needed)")
    p.add_argument("--out", default="results/demo")
    p.add_argument("--seeds", type=int, default=3, help="seeds 1..N for each preset")
    p.add_argument("--particles", type=int, default=30)
    p.set_defaults(func=run_demo)


def align(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Positions of `est` after the best rigid 2D alignment onto `truth` ((n, 4), same stamps)."""
    a, b = est[:, 1:3], truth[:, 1:3]
    ca, cb = a.mean(0), b.mean(0)
    h = (a - ca).T @ (b - cb)
    u, _, vt = np.linalg.svd(h)
    r = (u @ vt).T
    if np.linalg.det(r) < 0:
        vt[-1] *= -1
        r = (u @ vt).T
    return (a - ca) @ r.T + cb


def ate(est: np.ndarray, truth: np.ndarray) -> float:
    """RMSE of positions after rigid alignment (the ATE of the TUM benchmark)."""
    return float(np.sqrt(((align(est, truth) - truth[:, 1:3]) ** 2).sum(1).mean()))


def run_demo(args) -> int:
    if args.seeds < 1:
        raise ValueError(f"--seeds {args.seeds}: must be >= 1")
    if args.particles < 1:
        raise ValueError(f"--particles {args.particles}: must be >= 1")
    final = Path(args.out)
    with AtomicOutput(final, (), (), "demo") as out:
        return _demo(args, out, final)


def _demo(args, out: Path, final: Path) -> int:
    log, truth = synthetic_drive(0)
    odom = np.column_stack([truth[:, 0], log.odom])
    rows = []
    trajs = {}
    for preset in ("egm", "gm"):
        for seed in range(1, args.seeds + 1):
            slam = Slam(preset, particles=args.particles, seed=seed)
            map_log(log, slam, Progress(len(log), f"{preset} seed {seed}"))
            traj = slam.trajectory()
            rows.append({"preset": preset, "seed": seed, "ate_m": ate(traj, truth)})
            if seed == 1:
                slam.save_map(str(out / f"map_{preset}.yaml"), str(out / f"map_{preset}.png"))
                trajs[preset] = traj
    summary = {}
    for preset in ("egm", "gm"):
        v = np.array([r["ate_m"] for r in rows if r["preset"] == preset])
        summary[preset] = {
            "median": float(np.median(v)),
            "min": float(v.min()),
            "max": float(v.max()),
        }
    summary["odometry"] = {"ate_m": ate(odom, truth)}
    (out / "demo.json").write_text(json.dumps({"runs": rows, "summary": summary}, indent=1))
    aligned = {preset: align(trajs[preset], truth) for preset in ("egm", "gm")}
    plots.demo_trajectories(out / "trajectories.png", truth[:, 1:3], odom[:, 1:3], aligned)
    print(f"ATE over {args.seeds} seeds (median [min, max]), {args.particles} particles:")
    for preset in ("egm", "gm"):
        s = summary[preset]
        print(f"  {preset:4s} {s['median']:.3f} m [{s['min']:.3f}, {s['max']:.3f}]")
    print(f"  odometry alone {summary['odometry']['ate_m']:.3f} m")
    print(f"wrote {final}/: map_egm.png, map_gm.png, trajectories.png, demo.json")
    return 0
