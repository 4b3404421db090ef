"""`egm experiment NAME`: the paper's experiments as resumable sweeps (Tables 1–5, Figures
9–11); see egm_py.experiments."""

from __future__ import annotations

import time
from pathlib import Path

from egm_py.experiments import NAMES, Options
from egm_py.sweep import add_executor_arguments


def register(sub) -> None:
    d = Options()
    p = sub.add_parser(
        "experiment",
        help="run the paper's experiments (Tables 1-5, Figures 9-11) over seeds",
        description=__doc__,
    )
    p.add_argument("name", choices=("paper", *NAMES), help="paper = all three")
    p.add_argument("--seeds", type=int, default=d.seeds, help="seeds per cell")
    p.add_argument("--first-seed", type=int, default=d.first_seed)
    p.add_argument("--waypoints", type=int, default=None, help="only the first N waypoints")
    p.add_argument(
        "--hexagon-particles",
        type=int,
        default=d.hexagon_particles,
        help="SLAM particles (Table 5)",
    )
    p.add_argument("--setups-scenario", default=d.setups_scenario, help="environment of Tables 1-2")
    p.add_argument("--out", default="results/experiments")
    add_executor_arguments(p)
    p.set_defaults(func=run_experiment)


def run_experiment(args) -> int:
    from egm_py import experiments

    if args.seeds < 1:
        raise ValueError(f"--seeds {args.seeds}: must be >= 1")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed {args.first_seed}: must be >= 0")
    if args.waypoints is not None and args.waypoints < 1:
        raise ValueError(f"--waypoints {args.waypoints}: must be >= 1")
    if args.hexagon_particles < 1:
        raise ValueError(f"--hexagon-particles {args.hexagon_particles}: must be >= 1")
    opt = Options(
        seeds=args.seeds,
        first_seed=args.first_seed,
        waypoints=args.waypoints,
        hexagon_particles=args.hexagon_particles,
        setups_scenario=args.setups_scenario,
    )
    t0 = time.perf_counter()
    out = Path(args.out)
    by_exp = experiments.run(
        args.name,
        out,
        opt,
        executor=args.executor,
        workers=args.workers,
        address=args.address,
        progress=True,
    )
    n = sum(len(v) for v in by_exp.values())
    failed = sum(r.get("status") != "ok" for v in by_exp.values() for r in v)
    print((out / "tables.md").read_text())
    print(
        f"{n} runs ({failed} failed) in {time.perf_counter() - t0:.0f} s; wrote {out}/:"
        " runs.csv, tables.md, table*.csv, fig*.png"
    )
    return 1 if failed else 0
