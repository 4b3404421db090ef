"""`egm mission`: map the waypoint tour, then navigate it with AMCL (Figure 4's loop);
writes segments.csv, summary.md, map.png and trajectory.png."""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from egm_py import plots
from egm_py.atomic import AtomicOutput
from egm_py.mission import (
    MODULES,
    RANGE_MAX,
    REFERENCE_CLEARANCE,
    Mission,
    MissionConfig,
    PhaseResult,
)


def register(sub) -> None:
    p = sub.add_parser("mission", help="map the waypoint tour, then navigate it with AMCL")
    d = MissionConfig()
    p.add_argument("--scenario", default=d.scenario, help="simple, moderate, complex or a TOML")
    p.add_argument("--setup", default=d.setup, help="sensor setup: AS, FB_CL, LRFB_C, FB_L")
    p.add_argument("--mapper", default=d.mapper, help="SLAM preset: egm, gm or graph")
    p.add_argument("--particles", type=int, default=d.particles, help="SLAM particles")
    p.add_argument("--amcl-particles", type=int, default=d.amcl_max_particles)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--rate", type=float, default=d.control_rate, help="control rate (Hz)")
    p.add_argument("--goal-tolerance", type=float, default=d.goal_tolerance)
    p.add_argument("--timeout", type=float, default=d.segment_timeout, help="per segment (s)")
    p.add_argument("--waypoints", type=int, default=None, help="only the first N waypoints")
    p.add_argument("--out", default="results/mission")
    p.add_argument(
        "--no-record",
        action="store_true",
        help="do not write recording.npz (poses, scans, particles, maps for egm view/export)",
    )
    p.set_defaults(func=run_mission)


def _fmt(v: float, nd: int = 2) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{nd}f}"


def write_csv(path: Path, phases: list[PhaseResult]) -> None:
    rows = [s.row() for ph in phases for s in ph.segments]
    if not rows:
        return
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def phase_table(ph: PhaseResult) -> list[str]:
    err_name = "SLAM error (m)" if ph.phase == "mapping" else "loc. error (m)"
    lines = [
        f"| segment | distance (m) | shortest (m) | its narrowest (cm) | time (s) | goal reached"
        f" | {err_name} | overlap ratio | collisions | struck by walker | recoveries |",
        "|---|---:|---:|---:|---:|:---:|---:|---:|---:|---:|---:|",
    ]
    for s in ph.segments:
        ovl = "–" if math.isnan(s.overlap_mean) else f"{s.overlap_mean * 100:.1f}%"
        lines.append(
            f"| {s.name} | {s.distance:.2f} | {_fmt(s.shortest)} | {_fmt(s.narrowest * 100, 1)}"
            f" | {s.time:.1f}"
            f" | {'yes' if s.reached else 'no'} | {_fmt(s.loc_error_mean, 3)} | {ovl}"
            f" | {s.collisions} | {s.struck} | {s.recoveries} |"
        )
    t = ph.totals()
    ovl = "–" if math.isnan(t["overlap_mean"]) else f"{t['overlap_mean'] * 100:.1f}%"
    known = [s.narrowest for s in ph.segments if not math.isnan(s.narrowest)]
    narrow = min(known, default=math.nan)
    lines.append(
        f"| **total** | **{t['distance']:.2f}** | **{_fmt(t['shortest'])}**"
        f" | **{_fmt(narrow * 100, 1)}** | **{t['time']:.1f}**"
        f" | **{t['reached']}/{t['goals']}** | **{_fmt(t['loc_error_mean'], 3)}** | **{ovl}**"
        f" | **{t['collisions']}** | **{t['struck']}**"
        f" | **{sum(s.recoveries for s in ph.segments)}** |"
    )
    ratio = t["distance"] / t["shortest"] if t["shortest"] > 0 else math.nan
    lines += [
        "",
        f"Distance / shortest collision-free path: {_fmt(ratio, 3)}"
        f" ({_fmt((ratio - 1) * 100, 1)}% longer)."
        " Shortest = the shortest path that keeps the robot's disc"
        f" {REFERENCE_CLEARANCE * 100:.0f} cm from every true footprint present at the start"
        " (A* on a configuration-space raster, string-pulled); its narrowest = the least"
        " clearance it keeps beyond the disc (below the 3 cm the navigation keeps, that way"
        " is closed to the robot)."
        " Collisions = contacts the robot drove into; struck = a walking person ran"
        " into the robot while it stood, turned in place or moved away from them.",
    ]
    freed = sum(x.static_freed for x in ph.segments)
    if freed:
        lines += [
            "",
            f"The cameras freed {freed} cells of the saved map that they saw empty over the"
            " robot's whole height (`static_clear_from`; e.g. where a person stood still"
            " while the robot mapped).",
        ]
    segs = [x for x in ph.segments if not math.isnan(x.v_mean)]
    if segs:
        lines.append("")
        lines.append(
            f"Velocity stability (commands, mean over segments): v = "
            f"{np.mean([x.v_mean for x in segs]):.3f} ± {np.mean([x.v_std for x in segs]):.3f}"
            f" m/s, σ(ω) = {np.mean([x.w_std for x in segs]):.3f} rad/s."
        )
    return lines


def cpu_table(phases: list[PhaseResult]) -> list[str]:
    lines = [
        "| phase | " + " | ".join(MODULES) + " | wall (s) |",
        "|---|" + "---:|" * (len(MODULES) + 1),
    ]
    for ph in phases:
        lines.append(
            f"| {ph.phase} | "
            + " | ".join(f"{ph.cpu[m]:.2f}" for m in MODULES)
            + f" | {ph.wall_time:.1f} |"
        )
    return lines


def write_summary(path: Path, cfg: MissionConfig, phases: list[PhaseResult], cmd: str) -> None:
    out = [
        f"# Mission: {cfg.scenario}, setup {cfg.setup}, mapper {cfg.mapper}",
        "",
        f"Command: `{cmd}`",
        "",
        f"Seed {cfg.seed}, control {cfg.control_rate:g} Hz, goal tolerance"
        f" {cfg.goal_tolerance:g} m, segment timeout {cfg.segment_timeout:g} s, SLAM particles"
        f" {cfg.particles}, AMCL particles {cfg.amcl_min_particles}–{cfg.amcl_max_particles}.",
        "Distance is ∫|v|dt from wheel odometry; error is the position error against ground"
        " truth (AMCL pose between filter updates carried by odometry); overlap is the fraction"
        " of AMCL particles within 0.5 m of the truth, averaged over filter updates.",
        "",
    ]
    for ph in phases:
        if ph.phase == "mapping":
            out += [
                "## Phase 1: mapping tour (guided)",
                "",
                "Driven like a teleoperated mapping run: A* on the true-world raster and DWA"
                " on the live merged scan, steered by the true pose. The map comes from SLAM"
                " alone (merged scan + odometry). Error = SLAM best particle vs truth.",
                "",
            ]
        else:
            out += [
                "## Phase 2: navigation on the saved map (AMCL + costmap + A* + DWA)",
                "",
            ]
        out += phase_table(ph) + [""]
    out += ["## CPU time per module (s, process time)", ""] + cpu_table(phases) + [""]
    path.write_text("\n".join(out))


def run_mission(args) -> int:

    cfg = MissionConfig(
        scenario=args.scenario,
        setup=args.setup,
        mapper=args.mapper,
        particles=args.particles,
        amcl_max_particles=args.amcl_particles,
        amcl_min_particles=min(100, args.amcl_particles),
        seed=args.seed,
        control_rate=args.rate,
        goal_tolerance=args.goal_tolerance,
        segment_timeout=args.timeout,
        waypoints=args.waypoints,
    )
    if args.seed < 0:
        raise ValueError(f"--seed {args.seed}: must be >= 0")
    from egm_py.atomic import check_input
    from egm_py.sim import scenario_path

    cfg.validate()
    scenario = check_input(scenario_path(cfg.scenario), "scenario")
    final = Path(args.out)
    inputs = [scenario]
    with AtomicOutput(final, inputs, MISSION_OUTPUTS, "mission") as out:
        return _run(args, cfg, out, final)


#: What `egm mission` writes into --out.
MISSION_OUTPUTS = (
    "segments.csv",
    "summary.md",
    "map.yaml",
    "map.pgm",
    "map.png",
    "trajectory.png",
    "recording.npz",
)


def _run(args, cfg: MissionConfig, out: Path, final: Path) -> int:
    from egm_py import read_map

    t0 = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)

    rec = None
    if not args.no_record:
        from egm_py.recording import Recorder

        rec = Recorder()
        rec.meta(
            scenario=cfg.scenario,
            setup=cfg.setup,
            mapper=cfg.mapper,
            seed=cfg.seed,
            robot_radius=0.27,
            range_min=0.05,
            range_max=RANGE_MAX,
        )
    mission = Mission(cfg, out, log=log, recorder=rec)
    log(f"phase 1: mapping {cfg.scenario} with {cfg.mapper}, setup {cfg.setup}")
    mapping = mission.run_mapping()
    log("phase 2: navigation with AMCL on the saved map")
    nav = mission.run_navigation()
    phases = [mapping, nav]
    if rec is not None:
        rec.save(out)
    write_csv(out / "segments.csv", phases)
    cmd = "egm mission " + " ".join(sys.argv[2:] if sys.argv[1:2] == ["mission"] else [])
    write_summary(out / "summary.md", cfg, phases, cmd.strip())
    grid, res, origin = read_map(str(out / "map.yaml"))
    world_wps = [s.goal for s in nav.segments]
    home = tuple(nav.truth[0, 1:3])
    plots.mission_map(out / "map.png", grid, res, origin, world_wps, home)
    refs = [s._reference for s in nav.segments if s._reference is not None]
    plots.mission_trajectory(
        out / "trajectory.png",
        grid,
        res,
        origin,
        mapping.truth[:, 1:3],
        nav.truth[:, 1:3],
        nav.estimate[:, 1:3],
        refs,
        world_wps,
        home,
    )
    t = nav.totals()
    print((out / "summary.md").read_text())
    print(
        f"navigation: {t['reached']}/{t['goals']} goals, {t['collisions']} collisions,"
        f" ({t['struck']} struck by walkers), {t['distance']:.2f} m (shortest"
        f" {t['shortest']:.2f} m), mean error {t['loc_error_mean']:.3f} m,"
        f" overlap {t['overlap_mean'] * 100:.1f}%"
    )
    extra = ", recording.npz (egm view / egm export)" if rec is not None else ""
    print(f"wrote {final}/: segments.csv, summary.md, map.yaml/pgm, map.png, trajectory.png{extra}")
    return 0
