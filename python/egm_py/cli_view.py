"""`egm view RUN_DIR`: a rerun recording (run.rrd) of a recorded run, or static PNGs."""

from __future__ import annotations

import sys
from pathlib import Path

from egm_py.recording import Recording


def register(sub) -> None:
    p = sub.add_parser("view", help="a recorded run as a rerun .rrd file (or static PNGs)")
    p.add_argument("run_dir", help="a run directory holding recording.npz")
    p.add_argument(
        "--out",
        default=None,
        help="output: the .rrd file (default RUN_DIR/run.rrd) or, with --static, the PNG"
        " folder (default RUN_DIR/view)",
    )
    p.add_argument("--static", action="store_true", help="matplotlib PNGs instead of rerun")
    p.set_defaults(func=run_view)


def run_view(args) -> int:
    from egm_py import view
    from egm_py.atomic import AtomicOutput, check_input

    run = check_input(args.run_dir, "run directory", kind="any")
    rec = Recording.load(run)
    static = args.static
    if not static and not view.have_rerun():
        print(
            "egm view: rerun-sdk is not installed (pip install 'egm[view]'); writing static"
            " figures instead",
            file=sys.stderr,
        )
        static = True
    run_dir = run if run.is_dir() else run.parent
    if static:
        out = Path(args.out) if args.out else run_dir / "view"
        names = [out.name]
    else:
        out = Path(args.out) if args.out else run_dir / "run.rrd"
        names = [out.name, "view"]
    # The files read (the run folder holds them and receives the view: it is no input).
    inputs = [p for p in (run, *run_dir.glob("*.npz")) if p.is_file()]
    # Written beside the final place, moved there when complete.
    with AtomicOutput(out.parent, inputs, names, "view", owns_folder=False) as tmp:
        if static:
            files = view.write_static(rec, tmp / out.name)
            files += view.write_trajectories(rec, tmp / out.name)
        else:
            files = [view.write_rrd(rec, tmp / out.name)]
            files += view.write_trajectories(rec, tmp / "view")
        files = [out.parent / Path(f).relative_to(tmp) for f in files]
    summary = ", ".join(f"{n} ({len(ph)} ticks)" for n, ph in rec.phases.items())
    print(f"{rec.path}: {summary}")
    for f in files:
        print(f"wrote {f}")
    return 0
