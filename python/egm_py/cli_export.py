"""`egm export RUN_DIR --mcap FILE`: a recorded run as ROS 2 messages in one MCAP file."""

from __future__ import annotations

from pathlib import Path

from egm_py.recording import Recording


def register(sub) -> None:
    p = sub.add_parser("export", help="a recorded run as an MCAP file (ROS 2 messages)")
    p.add_argument("run_dir", help="a run directory holding recording.npz")
    p.add_argument("--mcap", required=True, help="the MCAP file to write")
    p.set_defaults(func=run_export)


def run_export(args) -> int:
    from egm_py.atomic import AtomicOutput, check_input
    from egm_py.export import export_mcap

    run = check_input(args.run_dir, "run directory", kind="any")
    out = Path(args.mcap)
    if out.is_dir():
        raise IsADirectoryError(f"--mcap {out}: is a directory, expected a file name")
    rec = Recording.load(run)
    # The file is written beside its final place and moved there when complete.
    inputs = [run, *_inputs(run)]
    with AtomicOutput(out.parent, inputs, [out.name], "export", owns_folder=False) as tmp:
        counts = export_mcap(rec, tmp / out.name)
    for topic, n in counts.items():
        print(f"{topic}: {n} messages")
    print(f"wrote {out} ({out.stat().st_size / 2**20:.1f} MiB)")
    return 0


def _inputs(run: Path) -> list[Path]:
    """The recording file(s) a run directory holds (never to be overwritten)."""
    return [run] if run.is_file() else [p for p in run.glob("*.npz")]
