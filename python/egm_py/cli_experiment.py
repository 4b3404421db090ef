"""`egm experiment NAME`: the paper's experiments as resumable sweeps (Tables 1–5, Figures
9–11, the conditions sweep); `egm experiment report` rewrites the report (and
docs/paper.md with --doc) from runs.csv files without running anything; see
egm_py.experiments."""

from __future__ import annotations

import math
import time
from pathlib import Path

from egm_py.experiments import NAMES, Options
from egm_py.experiments.design import CONDITION_NAMES, ENV_MAPPERS
from egm_py.sweep import add_executor_arguments


def register(sub) -> None:
    d = Options()
    p = sub.add_parser(
        "experiment",
        help="run the paper's experiments (Tables 1-5, Figures 9-11) over seeds",
        description=__doc__,
    )
    p.add_argument(
        "name",
        choices=("paper", *NAMES, "report"),
        help="paper = setups, environments, hexagon and conditions; report = only rewrite"
        " the report from --runs",
    )
    p.add_argument("--seeds", type=int, default=d.seeds, help="seeds per cell")
    p.add_argument("--first-seed", type=int, default=d.first_seed)
    p.add_argument("--waypoints", type=int, default=None, help="only the first N waypoints")
    p.add_argument(
        "--hexagon-particles",
        type=int,
        default=d.hexagon_particles,
        help="SLAM particles (Table 5)",
    )
    p.add_argument(
        "--hexagon-spread",
        type=float,
        nargs=2,
        metavar=("SIGMA_XY", "SIGMA_THETA"),
        default=None,
        help=f"initial spread of the hexagon's particles (m, rad; default {d.hexagon_spread})",
    )
    p.add_argument(
        "--sweep-particles",
        type=int,
        default=d.sweep_particles,
        help="SLAM particles of the conditions sweep",
    )
    p.add_argument(
        "--conditions",
        nargs="+",
        choices=CONDITION_NAMES,
        default=None,
        help="conditions to sweep (default: all)",
    )
    p.add_argument(
        "--mappers",
        nargs="+",
        choices=ENV_MAPPERS,
        default=None,
        help=f"mappers of Tables 3-4 (default: {' '.join(d.env_mappers)})",
    )
    p.add_argument(
        "--no-localize",
        action="store_true",
        help="skip Table 3's L row (AMCL from an unknown start)",
    )
    p.add_argument("--setups-scenario", default=d.setups_scenario, help="environment of Tables 1-2")
    p.add_argument("--out", default="results/experiments")
    p.add_argument(
        "--runs",
        nargs="+",
        default=None,
        help="report: the runs.csv files to report on (default: OUT/runs.csv)",
    )
    p.add_argument("--doc", default=None, help="also write this page (docs/paper.md)")
    add_executor_arguments(p)
    p.set_defaults(func=run_experiment)


def run_experiment(args) -> int:
    from egm_py import experiments
    from egm_py.experiments.report import read_runs, write_doc

    out = Path(args.out)
    if args.name == "report":
        by_exp = read_runs(args.runs or [out / "runs.csv"])
        path = experiments.report(by_exp, out)
        if args.doc:
            write_doc(by_exp, out, args.doc)
        print(f"wrote {path}" + (f" and {args.doc}" if args.doc else ""))
        return 0
    if args.seeds < 1:
        raise ValueError(f"--seeds {args.seeds}: must be >= 1")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed {args.first_seed}: must be >= 0")
    if args.waypoints is not None and args.waypoints < 1:
        raise ValueError(f"--waypoints {args.waypoints}: must be >= 1")
    if args.hexagon_particles < 1:
        raise ValueError(f"--hexagon-particles {args.hexagon_particles}: must be >= 1")
    if args.sweep_particles < 1:
        raise ValueError(f"--sweep-particles {args.sweep_particles}: must be >= 1")
    d = Options()
    spread = tuple(args.hexagon_spread) if args.hexagon_spread else d.hexagon_spread
    if not all(math.isfinite(v) and v >= 0 for v in spread):
        raise ValueError(f"--hexagon-spread {args.hexagon_spread}: must be finite and >= 0")
    opt = Options(
        seeds=args.seeds,
        first_seed=args.first_seed,
        waypoints=args.waypoints,
        hexagon_particles=args.hexagon_particles,
        hexagon_spread=spread,
        sweep_particles=args.sweep_particles,
        conditions=tuple(args.conditions) if args.conditions else None,
        env_mappers=tuple(args.mappers) if args.mappers else d.env_mappers,
        localize=not args.no_localize,
        setups_scenario=args.setups_scenario,
    )
    t0 = time.perf_counter()
    by_exp = experiments.run(
        args.name,
        out,
        opt,
        executor=args.executor,
        workers=args.workers,
        address=args.address,
        progress=True,
    )
    if args.doc:
        write_doc(by_exp, out, args.doc)
    n = sum(len(v) for v in by_exp.values())
    failed = sum(r.get("status") != "ok" for v in by_exp.values() for r in v)
    print((out / "tables.md").read_text())
    print(
        f"{n} runs ({failed} failed) in {time.perf_counter() - t0:.0f} s; wrote {out}/:"
        " runs.csv, tables.md, table*.csv, fig*.png"
    )
    return 1 if failed else 0
