"""`egm world SCENARIO --out PNG`: the top view of a scenario."""

from __future__ import annotations


def run_world(args) -> int:
    from egm_py.sim import World, render_top_view, scenario_path

    world = World.from_file(str(scenario_path(args.scenario)), setup="FB_L", seed=0)
    if args.time > 0:
        world.step(0.0, 0.0, args.time)
    out = render_top_view(world, args.out)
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
