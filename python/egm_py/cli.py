"""The `egm` command line. Each subcommand lives in its own module and registers itself here."""

from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="egm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    from egm_py import cli_demo, cli_slam

    cli_demo.register(sub)
    cli_slam.register(sub)
    from egm_py import cli_sim

    cli_sim.register(sub)
    from egm_py import cli_mission

    cli_mission.register(sub)
    from egm_py import cli_experiment

    cli_experiment.register(sub)
    from egm_py import cli_export, cli_view

    cli_view.register(sub)
    cli_export.register(sub)
    from egm_py import cli_ros2

    cli_ros2.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (OSError, ValueError) as e:
        print(f"egm {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
