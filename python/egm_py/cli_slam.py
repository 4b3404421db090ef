"""`egm slam` (map a log or bag) and `egm eval` (score a trajectory)."""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import time
from pathlib import Path

from egm_py import Slam, evaluate_relations, slam_presets, write_kitti
from egm_py.atomic import AtomicOutput, check_input
from egm_py.logs import open_log, stamp_report
from egm_py.progress import Progress


def register(sub) -> None:
    p = sub.add_parser("slam", help="build a map from a CARMEN log or a ROS bag")
    p.add_argument(
        "log", help="CARMEN .clf/.log (gzip ok), ROS .bag, ROS 2 bag folder or ROS 2 .mcap"
    )
    p.add_argument("--preset", default="egm", choices=slam_presets())
    p.add_argument("--particles", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=None, help="JSON object laid over the preset")
    p.add_argument("--out", default="out/slam", help="output folder")
    p.add_argument("--relations", default=None, help="score the run against this file")
    p.add_argument("--scan-topic", default="/scan")
    p.add_argument("--odom-topic", default="/odom")
    p.add_argument(
        "--beam-layout",
        nargs=2,
        type=float,
        metavar=("ANGLE_MIN", "ANGLE_INCREMENT"),
        help="replace a bag's scan header angles (radians)",
    )
    p.add_argument(
        "--fov",
        type=_fov_deg,
        default=180.0,
        metavar="DEG",
        help="field of view of a CARMEN log's FLASER scans, which the log does not record"
        " (degrees, default 180)",
    )
    p.add_argument(
        "--raw-odometry",
        action="store_true",
        help="keep a CARMEN log's odometry as written even when its poses integrated the"
        " unsigned speed (reversals written as forward travel; rebuilt by default) or its"
        " scans carry held samples (the odometry line before each scan; interpolated at"
        " the scan's stamp by default)",
    )
    p.add_argument(
        "--time-offset",
        type=_time_offset,
        default="auto",  # argparse passes a string default through `type`: None
        metavar="auto|SECONDS",
        help="the laser's clock against the odometry's: scans whose odometry is interpolated"
        " at their stamps take it at stamp + SECONDS; auto (default) measures it from the"
        " scans' own turns and applies it when clearly nonzero; 0 keeps the stamps",
    )
    p.add_argument("--progress", action="store_true", help="force the progress bar")
    p.set_defaults(func=run_slam)

    e = sub.add_parser("eval", help="score a TUM trajectory with a relations file")
    e.add_argument("trajectory")
    e.add_argument("relations")
    e.add_argument("--json", action="store_true", help="print the full result as JSON")
    e.set_defaults(func=run_eval)


def _time_offset(text: str) -> float | None:
    """`--time-offset`: `auto` (None: measured) or seconds within ±2."""
    if text == "auto":
        return None
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is neither 'auto' nor a number of seconds"
        ) from None
    if not (math.isfinite(v) and abs(v) <= 2.0):
        raise argparse.ArgumentTypeError(f"{text} s: a laser time offset must be within ±2 s")
    return v


def _fov_deg(text: str) -> float:
    """`--fov`: a field of view in degrees, in (0, 360]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of degrees") from None
    if not (0.0 < v <= 360.0):
        raise argparse.ArgumentTypeError(
            f"{text} degrees: the field of view must be > 0 and <= 360"
        )
    return v


def map_log(log, slam: Slam, progress: Progress | None = None, chunk: int = 250) -> float:
    """Feeds the whole log to the filter in chunks (GIL released inside); wall seconds."""
    t0 = time.perf_counter()
    n = len(log)
    for start in range(0, n, chunk):
        slam.process_log(log, start, min(start + chunk, n))
        if progress:
            x, y, th = slam.best_pose
            progress.update(min(start + chunk, n), f"pose ({x:.1f}, {y:.1f})")
    slam.finish()  # the graph's last optimisation; nothing for the filter
    return time.perf_counter() - t0


def format_relations(r: dict) -> str:
    t, rot = r["trans"], r["rot_deg"]
    return (
        f"relations: {r['matched']} matched, {r['missed']} missed | "
        f"translation {t['mean']:.4f} ± {t['std']:.4f} m | "
        f"rotation {rot['mean']:.3f} ± {rot['std']:.3f} deg"
    )


#: What `egm slam` writes into --out.
SLAM_OUTPUTS = ("map.yaml", "map.pgm", "map.png", "trajectory.tum", "trajectory.kitti", "run.json")


def run_slam(args) -> int:
    # Everything that can be checked is checked before the work starts.
    check_input(args.log, "log", kind="any")
    if args.relations is not None:
        check_input(args.relations, "--relations")
    if args.seed < 0:
        raise ValueError(f"--seed {args.seed}: must be >= 0")
    if args.particles is not None and args.particles < 1:
        raise ValueError(f"--particles {args.particles}: must be >= 1")
    inputs = [args.log, args.relations]
    try:
        config = json.loads(args.config) if args.config else None
    except json.JSONDecodeError as e:
        raise ValueError(f"--config {args.config!r}: not a JSON object ({e})") from e
    with AtomicOutput(args.out, inputs, SLAM_OUTPUTS, "slam") as tmp:
        slam = Slam(args.preset, config=config, particles=args.particles, seed=args.seed)
        return _map_into(args, slam, tmp, Path(args.out))


def _map_into(args, slam: Slam, tmp: Path, final: Path) -> int:
    out = tmp
    t_read = time.perf_counter()
    layout = tuple(args.beam_layout) if args.beam_layout else None
    log = open_log(
        args.log,
        args.scan_topic,
        args.odom_topic,
        layout,
        fov_deg=args.fov,
        repair_odometry=not args.raw_odometry,
        laser_time_offset=args.time_offset,
    )
    t_read = time.perf_counter() - t_read
    progress = Progress(len(log), "egm slam", enabled=True if args.progress else None)
    wall = map_log(log, slam, progress)
    slam.save_map(str(out / "map.yaml"), str(out / "map.png"))
    slam.save_trajectory(str(out / "trajectory.tum"))
    write_kitti(str(out / "trajectory.kitti"), slam.trajectory())
    stats = json.loads(slam.stats_json())
    summary = json.loads(slam.summary_json())
    inputs = json.loads(slam.input_report_json())
    stamps = stamp_report(log.stamps)
    # Time the log covers: the sum of its forward steps (stamps that run backwards or
    # repeat add nothing), so the real-time factor stays meaningful.
    span = stamps["forward_span_s"]
    tiles, tile_bytes = slam.map_memory()
    run = {
        "log": str(args.log),
        "preset": args.preset,
        "backend": summary["backend"],
        "seed": args.seed,
        "flaser_fov_deg": args.fov,
        "config": slam.config(),
        "scans": len(log),
        "range_max": _range_max_report(log, args),
        "odometry": _odometry_report(log),
        "stamps": stamps,
        "inputs": inputs,
        "timing": {
            "read_s": t_read,
            "slam_s": wall,
            "log_span_s": span,
            "real_time_factor": span / wall if wall > 0 else None,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        },
        "host": platform.node(),
    }
    rtf = run["timing"]["real_time_factor"]
    rt = f"(x{rtf:.0f} real time) " if rtf else ""
    if summary["backend"] == "graph":
        # Nodes, submaps, edges, closures searched / found / rejected, optimisation time.
        run["graph"] = summary
        run["timing"]["submaps"] = tiles
        run["timing"]["submap_mib"] = tile_bytes / 2**20
        run["per_optimisation"] = stats
        print(
            f"{len(log)} scans, {summary['nodes']} nodes, {summary['submaps']} submaps, "
            f"{summary['closures_found']} closures ({summary['closures_trusted']} trusted, "
            f"{summary['closures_rejected']} rejected) "
            f"in {wall:.1f} s " + rt + f"-> {final}/"
        )
        if summary["searches_at_window_cap"]:
            print(
                f"note: {summary['searches_at_window_cap']} closure searches were held at the"
                f" window cap ({summary['widest_window']:.1f} m): the travel since the last"
                " kept closure implied more drift than that, so a loop that drifted further"
                " stays open; widen it with --config"
                """ '{"loop_closure": {"max_linear_window": M}}' (M in m)"""
            )
        if n := summary["odometry_turns_overruled"]:
            print(
                f"note: at {n} scan{'s' if n > 1 else ''} the odometry turned"
                " further than the scan matcher's window between two scans, and the scan fit"
                " better where the robot stood before: those turns were taken as the"
                " odometry's glitch, not the robot's (correlative.turn_doubt_margin)"
            )
    else:
        run["updates"] = summary["updates"]
        run["resamples"] = summary["resamples"]
        run["loop_closures"] = summary["loop_closures"]
        run["timing"]["map_tiles"] = tiles
        run["timing"]["map_tile_mib"] = tile_bytes / 2**20
        run["per_update"] = stats
        print(
            f"{len(log)} scans, {run['updates']} updates, {run['resamples']} resamplings, "
            f"{run['loop_closures']} loops closed by the loop search "
            f"in {wall:.1f} s " + rt + f"-> {final}/"
        )
    _warn_inputs(stamps, inputs)
    if args.relations:
        r = json.loads(evaluate_relations(str(out / "trajectory.tum"), args.relations))
        run["relations"] = r
        print(format_relations(r))
    (out / "run.json").write_text(json.dumps(run, indent=1))
    return 0


def _range_max_report(log, args) -> dict:
    """The range_max the scans carry and where it came from (a log may say how it was chosen)."""
    info = getattr(log, "range_max_info", None)
    if callable(info):
        info = info()
    if isinstance(info, str):
        return json.loads(info)
    if isinstance(info, dict):
        return info
    rmax = float(log.scan(0).range_max) if len(log) else None
    return {"value": rmax, "source": "declared by the log's messages"}


def _odometry_report(log) -> dict | None:
    """A CARMEN log's odometry checked against its velocities, with a warning when the
    log's poses had integrated the unsigned speed and were rebuilt."""
    import sys

    get = getattr(log, "odometry_info", None)
    text = get() if callable(get) else None
    info = json.loads(text) if text else None
    if info and info.get("repaired"):
        print(
            f"egm slam: warning: the log's odometry wrote reversals as forward travel"
            f" ({info['reversing_contradicting']} of {info['reversing_intervals']} intervals"
            " with negative velocity moved forward); reversals were turned back for"
            f" {info['scans_rebuilt']} scans (run.json: odometry)",
            file=sys.stderr,
        )
    held = (info or {}).get("held") or {}
    if held.get("scans_interpolated"):
        print(
            f"egm slam: note: {held['held_scans']} of the log's {held['moving_scans']} moving"
            " scans carry the odometry line before them (a held sample, up to one odometry"
            f" period old); {held['scans_interpolated']} scans took the odometry interpolated"
            " at their stamp instead (--raw-odometry keeps it as written; run.json: odometry)",
            file=sys.stderr,
        )
    offset = (info or {}).get("time_offset") or {}
    if offset.get("scans_shifted") and not offset.get("given"):
        print(
            f"egm slam: note: the laser's scans were taken {abs(offset['applied']):.3f} s"
            f" {'before' if offset['applied'] < 0 else 'after'} their stamps by the"
            f" odometry's clock (measured from {offset['pairs']} pairs of scans,"
            f" ± {offset['std_error']:.3f} s);"
            f" {offset['scans_shifted']} scans took the odometry at that time"
            " (--time-offset 0 keeps the stamps; run.json: odometry.time_offset)",
            file=sys.stderr,
        )
    return info


def _warn_inputs(stamps: dict, inputs: dict) -> None:
    """One warning line per input problem the run noticed (details in run.json)."""
    import sys

    if stamps["backwards"] or stamps["repeated"]:
        print(
            f"egm slam: warning: {stamps['backwards']} scan stamps run backwards and"
            f" {stamps['repeated']} repeat (first at scan {stamps['first_backwards_scan']}"
            f" / {stamps['first_repeated_scan']}); scans are processed in file order"
            " (run.json: stamps)",
            file=sys.stderr,
        )
    n = inputs.get("odometry_jumps_total", 0)
    if n:
        first = inputs["odometry_jumps"][0]
        print(
            f"egm slam: warning: {n} scans not mapped for an implausible odometry jump"
            f" (first: scan {first['scan_index']}, {first['jump_m']:.3g} m,"
            f" {first['action']}); bounds: config odometry_bounds (run.json: inputs)",
            file=sys.stderr,
        )
    if inputs.get("beams_outside_map_bound", 0):
        print(
            f"egm slam: warning: {inputs['beams_outside_map_bound']} beams fell outside the"
            " map's memory bound (config memory_limit_mib) and were not mapped",
            file=sys.stderr,
        )


def run_eval(args) -> int:
    check_input(args.trajectory, "trajectory")
    check_input(args.relations, "relations")
    r = json.loads(evaluate_relations(args.trajectory, args.relations))
    print(json.dumps(r, indent=1) if args.json else format_relations(r))
    return 0
