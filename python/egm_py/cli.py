"""The `egm` command line. Each subcommand lives in its own module and registers itself here."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import traceback


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="egm", description=__doc__)
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the Python traceback of an error (also accepted after the subcommand)",
    )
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


def describe(e: BaseException) -> str:
    """One line for any failure: the message, prefixed by the exception's kind when the
    message alone does not say what went wrong (a KeyError's bare key, an empty message)."""
    msg = " ".join(str(e).split())
    kind = type(e).__name__
    if isinstance(e, OSError) and e.filename is not None and str(e.filename) not in msg:
        msg = f"{e.filename}: {msg}"
    if type(e).__module__ == "pyo3_runtime" or kind == "PanicException":
        return f"internal error (a Rust panic): {msg or '?'}"
    if isinstance(e, MemoryError):
        return f"out of memory ({msg or 'allocation failed'})"
    if not msg:
        return kind
    if isinstance(e, (OSError, ValueError)) and not isinstance(e, UnicodeError):
        return msg
    return f"{kind}: {msg}"


def _terminate_as_interrupt() -> None:
    """SIGTERM unwinds like Ctrl-C, so a run's temporary output folder is removed and the
    previous run's files stay as they were."""

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # pragma: no cover - not the main thread
        pass


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # `--debug` may stand anywhere (before or after the subcommand).
    debug = "--debug" in argv or os.environ.get("EGM_DEBUG", "") not in ("", "0")
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    saved = os.environ.get("EGM_DEBUG")
    if debug:
        os.environ["EGM_DEBUG"] = "1"  # the Rust panic hook then prints its report too
    _terminate_as_interrupt()
    try:
        return _run(args, debug)
    finally:
        if saved is None:
            os.environ.pop("EGM_DEBUG", None)
        else:
            os.environ["EGM_DEBUG"] = saved


def _run(args, debug: bool) -> int:
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"egm {args.command}: interrupted", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except BaseException as e:  # noqa: BLE001 - one error path for every failure
        if debug:
            traceback.print_exc()
        print(f"egm {args.command}: error: {describe(e)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
