"""`egm world SCENARIO --out PNG`: the top view of a scenario."""

from __future__ import annotations


def run_world(args) -> int:
    from pathlib import Path

    from egm_py.atomic import AtomicOutput, check_input
    from egm_py.sim import World, render_top_view, scenario_path

    scenario = check_input(scenario_path(args.scenario), "scenario")
    if not (args.time >= 0 and args.time < float("inf")):
        raise ValueError(f"--time {args.time}: must be finite and >= 0")
    out = Path(args.out)
    if out.is_dir():
        raise IsADirectoryError(f"--out {out}: is a directory, expected a PNG file name")
    world = World.from_file(str(scenario), setup="FB_L", seed=0)
    if args.time > 0:
        world.step(0.0, 0.0, args.time)
    with AtomicOutput(out.parent, [scenario], [out.name], "world", owns_folder=False) as tmp:
        render_top_view(world, tmp / out.name)
    print(out)
    return 0


def register(sub) -> None:
    p = sub.add_parser("world", help="draw a scenario from above (parts coloured by height)")
    p.add_argument("scenario", help="scenario name (simple, moderate, complex) or TOML path")
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument(
        "--time", type=float, default=0.0, help="simulate this long first (walkers, arrivals)"
    )
    p.set_defaults(func=run_world)
