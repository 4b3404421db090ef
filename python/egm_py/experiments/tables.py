"""Tables 1–5 from the rows of an experiment (Markdown lines plus a CSV per table)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from egm_py import atomic, stats
from egm_py.experiments import paper_data
from egm_py.experiments.design import ENV_MAPPERS, ENVIRONMENTS, SETUPS
from egm_py.experiments.task import LIDAR_PLANE
from egm_py.mission import REFERENCE_CLEARANCE


def _seg_names(n: int, prefix: str = "P") -> list[str]:
    return [("home" if i == 0 else f"{prefix}{i - 1}") + f"→{prefix}{i}" for i in range(n)]


def n_segments(rows: list[dict], phase: str) -> int:
    n = 0
    while any(f"{phase}_seg{n}_distance" in r for r in rows):
        n += 1
    return n


def _cell(rows: list[dict], metric: str, digits: int = 2) -> tuple[str, dict]:
    s = stats.summarize(rows, [], [metric])[0] if rows else None
    if s is None:
        return "–", {}
    return stats.mean_ci(s["mean"], s["ci"], s["n"], digits), s


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with atomic.replacing(path) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def ok_rows(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "ok"]


def errors(rows: list[dict]) -> list[str]:
    return [
        f"- {r['experiment']} {r.get('scenario')}/{r.get('setup')}/{r.get('mapper')} seed"
        f" {r['seed']}: {r.get('error')}"
        for r in rows
        if r.get("status") != "ok"
    ]


def _mean(rows: list[dict], metric: str) -> float:
    s = stats.summarize(rows, [], [metric])[0] if rows else None
    return s["mean"] if s and s["n"] else math.nan


def _vs(rows: list[dict], metric: str, paper: float | None, digits: int = 2) -> str:
    """A side-by-side cell: "ours ± ci (n) / paper (Δ ours − paper)"."""
    ours, s = _cell(rows, metric, digits)
    if paper is None or not (isinstance(paper, (int, float)) and math.isfinite(paper)):
        return f"{ours} / –"
    m = s.get("mean", math.nan) if s else math.nan
    diff = f"{m - paper:+.{digits}f}" if math.isfinite(m) else "–"
    return f"{ours} / {paper:.{digits}f} ({diff})"


def _goals(rows: list[dict], metric: str, paper: bool | None) -> str:
    vals = [r.get(metric) for r in rows if isinstance(r.get(metric), (int, float))]
    ours = f"{sum(vals):g}/{len(vals)}" if vals else "–"
    return f"{ours} / {'–' if paper is None else ('✓' if paper else '✗')}"


def _rel(a: float, b: float) -> str:
    return f"{(a - b) / b * 100:+.0f} %" if math.isfinite(a) and math.isfinite(b) and b else "–"


def _with_seg(rows: list[dict], phase: str, i: int, what: str) -> list[dict]:
    return [{**r, "_v": r.get(f"{phase}_seg{i}_{what}")} for r in rows]


#: Why our numbers cannot match the paper's one to one (said under every table).
DIFFERENCES = (
    "Our worlds are this project's simulated offices (scenarios/), not the paper's Gazebo"
    " worlds: the waypoints, the segments' lengths and the furniture differ, so a segment"
    " of ours is compared with the segment of the same index, not the same path. Our"
    " robot drives at up to 0.5 m/s and 1.0 rad/s (DWA) where the paper's was limited to"
    " 0.15 m/s and 0.5 rad/s, so our times are shorter by construction; our LiDARs sit at"
    " 0.2 m, cameras at 1.0 m tilted 20° down (egm_sim::setups)."
)


def table_setups(rows: list[dict], out: Path) -> list[str]:
    """Tables 1 and 2: per segment distance, time and goal for each sensor setup, ours
    beside the paper's, then its work-efficiency table (battery rule, CPU, velocity)."""
    rows = ok_rows(rows)
    nseg = n_segments(rows, "nav")
    names = _seg_names(nseg)
    by = {setup: [r for r in rows if r["setup"] == setup] for setup in SETUPS}
    lines: list[str] = []
    csv_rows: list[dict] = []
    for what, col, unit in (("distance", 0, "m"), ("time", 1, "s")):
        lines += [
            f"### Table 1 ({what}): {what} ({unit}) per segment, four sensor setups, egm;"
            " ours / the paper's (ours − paper)",
            "",
            "| segment | " + " | ".join(SETUPS) + " |",
            "|---|" + "---:|" * len(SETUPS),
        ]
        for i, seg in enumerate([*names, "total"]):
            cells_ = []
            for setup in SETUPS:
                paper = paper_data.TABLE1[setup]
                if seg == "total":
                    rs = [{**r, "_v": r.get(f"nav_{what}")} for r in by[setup]]
                    ref = paper_data.TABLE1_TOTALS[setup][col]
                else:
                    rs = _with_seg(by[setup], "nav", i, what)
                    ref = paper[i][col] if i < len(paper) else None
                cells_.append(_vs(rs, "_v", ref, 1))
                _, s = _cell(rs, "_v", 1)
                if s:
                    csv_rows.append(
                        {
                            "table": 1,
                            "segment": seg,
                            "setup": setup,
                            "metric": what,
                            "paper": ref,
                            **s,
                        }
                    )
            label = f"**{seg}**" if seg == "total" else f"S{i} {seg}"
            lines.append(f"| {label} | " + " | ".join(cells_) + " |")
        lines.append("")
    lines += [
        "### Table 1 (goals): goal reached per segment, runs that reached it / the paper's",
        "",
        "| segment | " + " | ".join(SETUPS) + " |",
        "|---|" + "---:|" * len(SETUPS),
    ]
    for i, seg in enumerate(names):
        cells_ = []
        for setup in SETUPS:
            paper = paper_data.TABLE1[setup]
            cells_.append(_goals(by[setup], f"nav_seg{i}_reached", paper[i][2] if i < 10 else None))
        lines.append(f"| S{i} {seg} | " + " | ".join(cells_) + " |")
    lines.append(
        "| **goals %** | "
        + " | ".join(
            f"{_mean(by[s], 'nav_reached') / max(nseg, 1) * 100:.0f} %"
            f" / {paper_data.TABLE1_TOTALS[s][2]} %"
            for s in SETUPS
        )
        + " |"
    )
    lines += ["", _sentence_table1(by, nseg), ""]
    # goals, collisions and errors beside the per-segment figures
    lines += [
        "| setup | goals reached | collisions | of them under overhangs | loc. error (m)"
        " | overlap | drive energy (Wh) | overhangs in the map |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for setup in SETUPS:
        rs = by[setup]
        lines.append(
            f"| {setup} | {_cell(rs, 'nav_reached', 1)[0]} / {nseg}"
            f" | {_cell(rs, 'nav_collisions', 1)[0]}"
            f" | {_cell(rs, 'nav_overhang_collisions', 1)[0]}"
            f" | {_cell(rs, 'nav_loc_error_mean', 3)[0]}"
            f" | {_cell(rs, 'nav_overlap_mean', 3)[0]} | {_cell(rs, 'nav_energy_wh', 2)[0]}"
            f" | {_cell(rs, 'map_overhang_recall', 2)[0]} |"
        )
    lines += [
        "",
        "Under overhangs: collisions with parts wholly above the LiDAR plane (a desk top"
        " over the gap between its legs).",
        "Overhangs in the map: along the edges of the static parts the robot hits that lie"
        f" wholly above the LiDAR plane ({LIDAR_PLANE} m: desk tops, chair seats, torsos), the"
        " fraction the saved map marks occupied (within 0.1 m; edges near legs left out) —"
        " the paper's reason why LiDAR-only navigation plans under table tops.",
        "",
    ]
    lines += efficiency_table(
        "Table 2: work efficiency per setup (navigation phase), ours / the paper's",
        [(s, by[s], paper_data.TABLE2[s]) for s in SETUPS],
    )
    _write_csv(out / "table1_2.csv", csv_rows)
    return lines


def _sentence_table1(by: dict[str, list[dict]], nseg: int) -> str:
    parts = []
    for s in SETUPS:
        d = _mean(by[s], "nav_distance")
        g = _mean(by[s], "nav_reached")
        pd_, _pt, pg = paper_data.TABLE1_TOTALS[s]
        parts.append(f"{s} {d:.1f} m vs {pd_} m ({_rel(d, pd_)}), goals {g:.1f}/{nseg} vs {pg} %")
    return (
        "**What agrees, what does not, why.** Totals, ours vs the paper's: "
        + "; ".join(parts)
        + ". Agrees: LiDAR-only (FB_L) is the setup that fails in the complex office, in"
        " both (the paper loses 6 of 10 goals, under table tops; our footer below shows"
        " where ours stall), and the setups with cameras reach (nearly) every goal. Does"
        " not: per-segment distances differ by metres because our complex office's"
        " waypoints are not the paper's, and our times are shorter because our robot is"
        " faster. The paper's printed FB_CL total (54.3 m) is 0.7 m short of its own"
        " segments' sum (55.0 m). " + DIFFERENCES
    )


def efficiency_table(title: str, columns: list[tuple[str, list[dict], dict | None]]) -> list[str]:
    """Tables 2 and 4: the battery rule's charge and voltage decrease, CPU usage and the
    velocity criterion (egm_py.mission.metrics), ours / the paper's per column."""
    from egm_py.mission import metrics as mm

    def stab(rs, key):
        f = _mean(rs, f"nav_unstable_{key}")
        vals = [r.get(f"nav_stable_{key}") for r in rs]
        n = sum(1 for v in vals if isinstance(v, (int, float)) and math.isfinite(v))
        k = sum(1 for r in rs if r.get(f"nav_stable_{key}") == 1)
        if not n:
            return "–"
        return f"{'stable' if k * 2 > n else 'not stable'} ({k}/{n} runs; {f * 100:.0f} % off)"

    def paper_stab(p, key):
        if not p:
            return "–"
        lim, ok = p[key]
        return f"{lim}, {'stable' if ok else 'not stable'}"

    head = " | ".join(c[0] for c in columns)
    lines = [f"### {title}", "", f"| | {head} |", "|---|" + "---:|" * len(columns)]
    spec = [
        ("distance Σ|v_x|Δt (m)", "nav_odom_distance", None, 2),
        ("charge decrease % (rule: Σ Δd·0.01)", "nav_rule_charge_pct", "charge_pct", 2),
        ("voltage decrease % (rule: Σ Δd·0.01)", "nav_rule_voltage_pct", "voltage_pct", 2),
        ("CPU usage % (one core)", "nav_cpu_pct", "cpu_pct", 2),
    ]
    for label, key, pkey, d in spec:
        cells_ = []
        for _name, rs, p in columns:
            ref = p.get(pkey) if (p and pkey) else None
            cells_.append(_vs(rs, key, ref, d) if pkey else _cell(rs, key, d)[0])
        lines.append(f"| {label} | " + " | ".join(cells_) + " |")
    agree = total = 0
    for label, key in (("linear velocity", "v"), ("angular velocity", "w")):
        cells_ = []
        for _n, rs, p in columns:
            ours = stab(rs, key)
            cells_.append(f"{ours} / {paper_stab(p, key)}")
            if p and ours != "–":
                total += 1
                agree += ours.startswith("stable") == p[key][1]
        lines.append(f"| {label} | " + " | ".join(cells_) + " |")
    cpu = [_mean(rs, "nav_cpu_pct") for _n, rs, _p in columns]
    cpu = [c for c in cpu if math.isfinite(c)]
    lines += [
        "",
        f"**What agrees, what does not, why.** The velocity verdicts agree with the paper's"
        f" in {agree} of {total} cells (ours from the criterion below, the paper's by eye)."
        " Our CPU usage"
        + (f" ({min(cpu):.1f}–{max(cpu):.1f} % of one core)" if cpu else "")
        + " is of our Rust + Python stack on this machine at a 10 Hz control rate, the"
        " paper's of ROS nodes on its computer: the units agree, the machines do not. The"
        " battery figures follow the rule as stated, so they are our distance × 0.01 and"
        " differ from the printed ones by the paper's unstated factor.",
        "",
        "Battery rule: the paper's §4.2 rule as stated (Δ% = Δd·0.01, ΔV = Δd·0.01), applied"
        " to our Σ|v_x|Δt; its printed values are about 10× that (charge ≈ 0.10 % per m,"
        " voltage ≈ 0.05 % per m in its Tables 2 and 4), so it applied another constant it"
        " does not give. CPU usage: our stack's process time (fusion, SLAM/AMCL, planning,"
        " DWA; not the simulator) over the simulated duration, in % of one core; the"
        " paper's 0.01–0.92 % is of a machine we do not know. Velocity: **stable** when at"
        f" most {mm.STABILITY_MAX_FRACTION * 100:.0f} % of the ticks the robot is commanded"
        " to move have an odometry speed more than"
        f" {mm.STABILITY_THRESHOLD * 100:.0f} % of the speed limit (0.5 m/s, 1.0 rad/s here)"
        f" from its centred {mm.STABILITY_WINDOW:g} s running median (docs/paper.md; the"
        ' paper gives no criterion); "% off" is that share, the majority over runs'
        " decides.",
        "",
    ]
    return lines


def _env_mappers(rows: list[dict]) -> list[str]:
    return [m for m in ENV_MAPPERS if any(r["mapper"] == m for r in rows)]


def table_environments(rows: list[dict], out: Path) -> list[str]:
    """Tables 3 and 4: three environments × {egm, gm, graph} beside the paper's EGM and
    RTAB-Map (our graph back end stands where RTAB-Map stood), per segment, with the L
    row (localizing from an unknown start), the headline claims and paired tests."""
    rows = ok_rows(rows)
    mappers = _env_mappers(rows)
    lines: list[str] = []
    csv_rows = []
    metrics = {
        "nav_distance": 2,
        "nav_time": 1,
        "nav_reached": 1,
        "nav_collisions": 1,
        "nav_loc_error_mean": 3,
        "nav_overlap_mean": 3,
        "map_loc_error_mean": 3,
        "cpu_slam": 2,
        "cpu_nav_s": 2,
        "nav_energy_wh": 2,
        "nav_cpu_pct": 2,
    }
    peer = {"egm": "egm", "gm": "egm", "graph": "rtabmap"}
    for env in ENVIRONMENTS:
        e = {m: [r for r in rows if r["scenario"] == env and r["mapper"] == m] for m in mappers}
        if not any(e.values()):
            continue
        n = n_segments([r for rs in e.values() for r in rs], "nav")
        names = _seg_names(n)
        head = []
        for what in ("D (m)", "T (s)"):
            for m in mappers:
                who = "RTAB-Map" if peer[m] == "rtabmap" else "EGM"
                head.append(f"{m} {what} / paper {who}")
        lines += [
            f"### Table 3 ({env}): per segment, navigation phase (AS); ours / the paper's"
            " (ours − paper)",
            "",
            "| segment | " + " | ".join(head) + " | goals " + " / ".join(mappers) + " / paper"
            " EGM, RTAB |",
            "|---|" + "---:|" * (len(head) + 1),
        ]
        # L: time and distance to localize from an unknown start.
        lrow = []
        for what, k in (("loc_distance", 0), ("loc_time", 1)):
            for m in mappers:
                ref = paper_data.TABLE3_L[(env, peer[m])][k]
                # The paper's value stands even where this mapper ran no L (gm, graph).
                ran = any(what in r for r in e[m])
                lrow.append(_vs(e[m] if ran else [], what, ref, 2))
        lines.append("| L (unknown start) | " + " | ".join(lrow) + " | |")
        for i, seg in enumerate([*names, "total"]):
            cells_ = []
            for what, col in (("distance", 0), ("time", 1)):
                for m in mappers:
                    paper = paper_data.TABLE3[(env, peer[m])]
                    if seg == "total":
                        rs = [{**r, "_v": r.get(f"nav_{what}")} for r in e[m]]
                        ref = paper_data.segment_totals(paper)[col]
                    else:
                        rs = _with_seg(e[m], "nav", i, what)
                        ref = paper[i][col] if i < len(paper) else None
                    cells_.append(_vs(rs, "_v", ref, 2))
            if seg == "total":
                g = " / ".join(
                    f"{_mean(e[m], 'nav_reached') / max(n, 1) * 100:.0f} %" for m in mappers
                )
                pe = paper_data.TABLE3_TOTALS[(env, "egm")][2]
                pr = paper_data.TABLE3_TOTALS[(env, "rtabmap")][2]
                g += f" / {pe} %, {pr} %"
                label = "**total (segments)**"
            else:
                g = " / ".join(
                    _goals(e[m], f"nav_seg{i}_reached", None).split(" / ")[0] for m in mappers
                )
                pe = paper_data.TABLE3[(env, "egm")][i][2] if i < 10 else None
                pr = paper_data.TABLE3[(env, "rtabmap")][i][2] if i < 10 else None
                mark = {True: "✓", False: "✗", None: "–"}
                g += f" / {mark[pe]}, {mark[pr]}"
                label = f"S{i} {seg}"
            lines.append(f"| {label} | " + " | ".join(cells_) + f" | {g} |")
        for m in mappers:
            for st in stats.summarize(e[m], [], list(metrics)):
                csv_rows.append({"environment": env, "mapper": m, **st})
        lines += ["", _sentence_table3(env, e, n), ""]
    lines += [
        "Shortest path: per leg, the shortest path along which the robot's disc keeps"
        f" {REFERENCE_CLEARANCE * 100:.0f} cm from every true footprint present at the start"
        " (egm_py.mission.shortest_paths).",
        "",
        "| environment | shortest path (m) | "
        + " | ".join(f"{m} distance (m)" for m in mappers)
        + " |",
        "|---|---:|" + "---:|" * len(mappers),
    ]
    for env in ENVIRONMENTS:
        e = [r for r in rows if r["scenario"] == env]
        if e:
            lines.append(
                f"| {env} | {_cell(e, 'nav_shortest')[0]} | "
                + " | ".join(
                    _cell([r for r in e if r["mapper"] == m], "nav_distance")[0] for m in mappers
                )
                + " |"
            )
    lines += [
        "",
        "### Table 4: time (s), collisions, SLAM and localization error, CPU and energy",
        "",
        "| environment | mapper | time (s) | collisions | SLAM error (m) | loc. error (m)"
        " | overlap | SLAM CPU (s) | nav. CPU (s) | drive energy (Wh) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for env in ENVIRONMENTS:
        for m in mappers:
            rs = [r for r in rows if r["scenario"] == env and r["mapper"] == m]
            if not rs:
                continue
            vals = [_cell(rs, k, metrics[k])[0] for k in TABLE4_COLUMNS]
            lines.append(f"| {env} | {m} | " + " | ".join(vals) + " |")
    lines.append("")
    cols = []
    for env in ENVIRONMENTS:
        for m in mappers:
            rs = [r for r in rows if r["scenario"] == env and r["mapper"] == m]
            if rs:
                cols.append((f"{env} {m}", rs, paper_data.TABLE4.get((env, peer[m]))))
    lines += efficiency_table(
        "Table 4 (efficiency): per environment, ours / the paper's EGM (beside egm, gm)"
        " or RTAB-Map (beside graph)",
        cols,
    )
    lines += headline_claims(rows)
    for a, b in (("egm", "gm"), ("egm", "graph")):
        if a not in mappers or b not in mappers:
            continue
        tests = _paired(rows, ["scenario", "seed"], list(metrics), a, b)
        if tests:
            lines += [
                f"{a} vs {b} over all environments, paired on environment and seed:",
                "",
                tests,
                "",
            ]
    for env in ENVIRONMENTS:
        key = [
            "nav_distance",
            "nav_time",
            "nav_reached",
            "map_loc_error_mean",
            "nav_loc_error_mean",
        ]
        tests = _paired([r for r in rows if r["scenario"] == env], ["seed"], key)
        if tests:
            lines += [f"egm vs gm in the {env} environment, paired on seed:", "", tests, ""]
    _write_csv(out / "table3_4.csv", csv_rows)
    return lines


def _sentence_table3(env: str, e: dict[str, list[dict]], n: int) -> str:
    parts = []
    for m in e:
        d, t = _mean(e[m], "nav_distance"), _mean(e[m], "nav_time")
        ref = paper_data.TABLE3_TOTALS[(env, "rtabmap" if m == "graph" else "egm")]
        who = "RTAB-Map" if m == "graph" else "EGM"
        parts.append(
            f"{m} {d:.1f} m / {t:.0f} s vs the paper's {who} {ref[0]} m / {ref[1]} s"
            f" ({_rel(d, ref[0])} distance, {_rel(t, ref[1])} time)"
        )
    lparts = []
    for m, rows in e.items():
        loc = [r for r in rows if "loc_found" in r]
        if not loc:
            continue
        found = sum(1 for r in loc if r.get("loc_found") == 1)
        lparts.append(
            f"on {m}'s map in {found}/{len(loc)} runs, after"
            f" {_mean(loc, 'loc_distance'):.2f} m and {_mean(loc, 'loc_time'):.1f} s on average"
        )
    lsent = (
        " L: from an unknown start, AMCL localized "
        + "; ".join(lparts)
        + "; the paper's EGM starts from a known pose (0 m), RTAB-Map needed"
        f" {paper_data.TABLE3_L[(env, 'rtabmap')][0]} m."
        if lparts
        else " L: not measured in this run."
    )
    return (
        f"**{env}: what agrees, what does not, why.** Totals: "
        + "; ".join(parts)
        + f". The paper's RTAB-Map totals include its L row.{lsent} Our graph back end is not"
        " RTAB-Map: it maps with the same fused LiDAR scan (no visual features), and its"
        " map is used by the same AMCL and navigator; so where egm and graph tie, the map"
        " was good enough for both, and the paper's RTAB-Map failures (lost goals while"
        " relocalizing) have no counterpart here. " + DIFFERENCES
    )


def headline_claims(rows: list[dict]) -> list[str]:
    """The abstract's claims beside what the paper's own tables give and ours."""
    P = paper_data
    pe = [P.TABLE3_TOTALS[(e, "egm")] for e in ENVIRONMENTS]
    pr = [P.TABLE3_TOTALS[(e, "rtabmap")] for e in ENVIRONMENTS]

    def rel(a, b):
        return (a - b) / b if b else math.nan

    paper_tab = [
        rel(sum(x[0] for x in pe), sum(x[0] for x in pr)),
        rel(sum(x[1] for x in pe), sum(x[1] for x in pr)),
        rel(sum(x[2] for x in pe), sum(x[2] for x in pr)),
    ]
    ours: list[float] = [math.nan] * 3
    envs = [
        e
        for e in ENVIRONMENTS
        if any(r["scenario"] == e and r["mapper"] == "egm" for r in rows)
        and any(r["scenario"] == e and r["mapper"] == "graph" for r in rows)
    ]
    if envs:
        tot = {}
        for m in ("egm", "graph"):
            rs = [r for r in rows if r["mapper"] == m and r["scenario"] in envs]
            tot[m] = [
                sum(_mean([r for r in rs if r["scenario"] == e], k) for e in envs)
                for k in ("nav_distance", "nav_time", "nav_reached")
            ]
        ours = [rel(a, b) for a, b in zip(tot["egm"], tot["graph"], strict=True)]

    def pct(x):
        return f"{x * 100:+.1f} %" if math.isfinite(x) else "–"

    lines = [
        "### The abstract's headline claims",
        "",
        "| claim | the abstract | the paper's Tables 3–5 give | ours |",
        "|---|---:|---:|---:|",
    ]
    labels = ("distance, EGM vs RTAB-Map", "time, EGM vs RTAB-Map", "goals, EGM vs RTAB-Map")
    keys = ("distance_vs_rtabmap", "time_vs_rtabmap", "goals_vs_rtabmap")
    for lab, k, pt, o in zip(labels, keys, paper_tab, ours, strict=True):
        lines.append(
            f"| {lab} (ours: egm vs graph, Σ over environments) | {pct(P.HEADLINES[k])}"
            f" | {pct(pt)} | {pct(o)} |"
        )
    te = P.TABLE5_TOTALS["egm"]
    tg = P.TABLE5_TOTALS["gm"]
    eg = {}
    for k in ("nav_distance", "nav_time"):
        a = _mean([r for r in rows if r["mapper"] == "egm"], k)
        b = _mean([r for r in rows if r["mapper"] == "gm"], k)
        eg[k] = rel(a, b)
    lines += [
        f"| distance, EGM vs GM on the robot (ours: navigation on egm's vs gm's map) |"
        f" {pct(P.HEADLINES['distance_egm_vs_gm_robot'])} | {pct(rel(te[0], tg[0]))} |"
        f" {pct(eg['nav_distance'])} |",
        f"| time, EGM vs GM on the robot (ours: as above) |"
        f" {pct(P.HEADLINES['time_egm_vs_gm_robot'])} | {pct(rel(te[1], tg[1]))} |"
        f" {pct(eg['nav_time'])} |",
        "",
        "The paper's own Tables 3 and 5 do not give its abstract's figures exactly (distance"
        " −6.9 % and time −17.6 % against RTAB-Map, goals +20 %; on the robot −7 % and −9 %)."
        " Ours compare the egm filter with our graph back end, which is not RTAB-Map, and"
        " (for EGM vs GM) navigation with AMCL on each one's map in the three offices: our"
        " hexagon's mapping phase steers by the true pose, so its distance and time are the"
        " same for both filters by construction.",
        "",
    ]
    return lines


#: Table 4's value columns, in the order of its header.
TABLE4_COLUMNS = (
    "nav_time",
    "nav_collisions",
    "map_loc_error_mean",
    "nav_loc_error_mean",
    "nav_overlap_mean",
    "cpu_slam",
    "cpu_nav_s",
    "nav_energy_wh",
)


def _paired(
    rows: list[dict], pair_on: list[str], metrics: list[str], a: str = "egm", b: str = "gm"
) -> str:
    tests = []
    for m in metrics:
        t = stats.paired_test(rows, "mapper", a, b, pair_on, m)
        if t["n"] >= 2:
            tests.append(t)
    return stats.paired_markdown(tests) if tests else ""


def table_hexagon(rows: list[dict], out: Path) -> list[str]:
    """Table 5: the hexagon (the paper's six segments, one camera + one LiDAR, 1000 SLAM
    particles spread at the start), egm vs gm per segment beside the paper's, paired."""
    rows = ok_rows(rows)
    metrics = [
        ("map_distance", "distance (m)", 2),
        ("map_time", "time (s)", 1),
        ("map_reached", "goals reached", 1),
        ("map_overlap_mean", "overlap ratio (SLAM particles within 0.5 m)", 3),
        ("map_loc_error_mean", "average error (m)", 3),
        ("map_collisions", "collisions", 1),
        ("cpu_slam", "SLAM CPU (s)", 1),
    ]
    particles = rows[0]["particles"] if rows else "?"
    setup = rows[0].get("setup", "?") if rows else "?"
    e = [r for r in rows if r["mapper"] == "egm"]
    g = [r for r in rows if r["mapper"] == "gm"]
    P = paper_data
    lines = [
        f"### Table 5: the hexagon, {particles} SLAM particles spread at the start, setup"
        f" {setup} (one RGB-D camera, one LiDAR), egm vs gm; ours / the paper's (ours − paper)",
        "",
        "| segment | planned (m) | D egm | D gm | T egm | T gm | overlap % egm | overlap % gm"
        " | avg error egm (m) | avg error gm (m) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    nseg = n_segments(rows, "map")
    for i in range(nseg):
        name = P.HEXAGON_SEGMENTS[i] if i < 6 else f"seg {i}"
        pe = P.TABLE5["egm"][i] if i < 6 else (None,) * 4
        pg = P.TABLE5["gm"][i] if i < 6 else (None,) * 4

        def pc(rs, i=i):
            return [{**r, "_v": 100 * r.get(f"map_seg{i}_overlap", math.nan)} for r in rs]

        cells_ = [
            _vs(_with_seg(e, "map", i, "distance"), "_v", pe[0]),
            _vs(_with_seg(g, "map", i, "distance"), "_v", pg[0]),
            _vs(_with_seg(e, "map", i, "time"), "_v", pe[1], 1),
            _vs(_with_seg(g, "map", i, "time"), "_v", pg[1], 1),
            _vs(pc(e), "_v", pe[2], 0),
            _vs(pc(g), "_v", pg[2], 0),
            _vs(_with_seg(e, "map", i, "loc_error"), "_v", pe[3]),
            _vs(_with_seg(g, "map", i, "loc_error"), "_v", pg[3]),
        ]
        planned = f"{P.HEXAGON_PLANNED[i]:.1f}" if i < 6 else "–"
        lines.append(f"| {name} | {planned} | " + " | ".join(cells_) + " |")
    te, tg = P.TABLE5_TOTALS["egm"], P.TABLE5_TOTALS["gm"]

    def pct(rs):
        return [{**r, "_v": 100 * r.get("map_overlap_mean", math.nan)} for r in rs]

    def cum(rs):
        return [
            {**r, "_v": sum(r.get(f"map_seg{i}_loc_error", math.nan) for i in range(nseg))}
            for r in rs
        ]

    lines.append(
        f"| **total / mean** | {sum(P.HEXAGON_PLANNED):.1f} | {_vs(e, 'map_distance', te[0])}"
        f" | {_vs(g, 'map_distance', tg[0])} | {_vs(e, 'map_time', te[1], 1)}"
        f" | {_vs(g, 'map_time', tg[1], 1)} | {_vs(pct(e), '_v', te[2], 0)}"
        f" | {_vs(pct(g), '_v', tg[2], 0)} | {_vs(cum(e), '_v', te[3])} (Σ)"
        f" | {_vs(cum(g), '_v', tg[3])} (Σ) |"
    )
    lines += [
        "",
        "| metric | egm | gm |",
        "|---|---:|---:|",
    ]
    csv_rows = []
    for key, label, d in metrics:
        lines.append(f"| {label} | {_cell(e, key, d)[0]} | {_cell(g, key, d)[0]} |")
        for m, rs in (("egm", e), ("gm", g)):
            for st in stats.summarize(rs, [], [key]):
                csv_rows.append({"mapper": m, **st})
    lines.append("")
    tests = _paired(rows, ["seed"], [k for k, _, _ in metrics])
    if tests:
        lines += ["egm vs gm, paired on seed:", "", tests, ""]
    lines += [_sentence_table5(e, g), ""]
    _write_csv(out / "table5.csv", csv_rows)
    return lines


def _sentence_table5(e: list[dict], g: list[dict]) -> str:
    oe, og = _mean(e, "map_overlap_mean") * 100, _mean(g, "map_overlap_mean") * 100
    ee, eg = _mean(e, "map_loc_error_mean"), _mean(g, "map_loc_error_mean")
    t = stats.paired_test(e + g, "mapper", "egm", "gm", ["seed"], "map_overlap_mean")
    te = stats.paired_test(e + g, "mapper", "egm", "gm", ["seed"], "map_loc_error_mean")

    def ci(t, f=1.0, d=1):
        if t["n"] < 2 or not math.isfinite(t["ci"]):
            return f"{t['mean_diff'] * f:+.{d}f} (no CI)"
        lo, hi = t["ci_low"] * f, t["ci_high"] * f
        return f"{t['mean_diff'] * f:+.{d}f} [{lo:+.{d}f}, {hi:+.{d}f}]"

    rows = e + g
    n = rows[0].get("particles", "?") if rows else "?"
    sxy, sth = _spread(rows[0]) if rows else (math.nan, math.nan)

    return (
        f"**What agrees, what does not, why.** Overlap: egm {oe:.0f} %, gm {og:.0f} % (the"
        f" paper: 68 % vs 33.7 %); egm − gm = {ci(t, 100)} points (95 % CI, {t['n']} pairs)."
        f" Average error: egm {ee:.3f} m, gm {eg:.3f} m (the paper: 0.14 vs 0.26 m per"
        f" segment); egm − gm = {ci(te, 1.0, 3)} m. Distance and time are the same for both filters"
        " here by construction: our mapping phase steers by the true pose, while the"
        " paper's robot drove by its estimate (its 3 % / 9 % are driving differences). Our"
        " hexagon is the paper's six planned lengths in a simulated furnished room, not its"
        f" lab; our robot drives faster (0.5 m/s limit vs 0.15 m/s); our {n} particles start"
        f" spread N(0, {sxy:g} m) in x, y and N(0, {sth:g} rad) in heading (the paper says"
        ' "initialised randomly" and gives no spread). In SLAM a common offset of the start'
        " is not observable (every particle builds its own map from its own start), so the"
        " overlap measures how fast resampling gathers the particles, not whether they find"
        " the truth."
    )


def _spread(r: dict) -> tuple[float, float]:
    """(σ_xy, σ_θ) of a row's initial particle spread (its slam_config, JSON in runs.csv)."""
    import json

    c = r.get("slam_config")
    if isinstance(c, str):
        try:
            c = json.loads(c)
        except ValueError:
            c = None
    sp = (c or {}).get("initial_spread", {}) if isinstance(c, dict) else {}
    return float(sp.get("sigma_xy", 0.0)), float(sp.get("sigma_theta", 0.0))


def table_conditions(rows: list[dict], out: Path) -> list[str]:
    """The conditions sweep: per condition, egm vs gm paired on seed (overlap ratio, mean
    error, final error), effects with 95% CIs."""
    from egm_py.experiments.design import CONDITIONS

    rows = ok_rows(rows)
    if not rows:
        return []
    particles = sorted({r.get("particles") for r in rows if r.get("condition") != "particles-30"})
    lines = [
        "### Conditions sweep: where do adaptive resampling and low-weight jitter matter?",
        "",
        f"The hexagon of Table 5 (setup F_CL, {', '.join(str(p) for p in particles)} SLAM"
        " particles, all at the start pose unless said), one thing changed per condition; egm"
        " (presets/egm.json: systematic resampling only when N_eff < N/2, weights' sharpness"
        " fixed at 30 particles, jitter on the lowest-weight 10 % after updates that do not"
        " resample) vs gm (presets/gm.json: multinomial resampling at every update, weights"
        " flattened by the particle count, no jitter), paired on seed. egm − gm with its"
        " 95 % CI (paired t).",
        "",
        "| condition | what changes | pairs | overlap egm / gm | overlap egm − gm (95% CI)"
        " | error egm / gm (m) | error egm − gm (95% CI) | p (t) overlap / error | matters? |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    csv_rows = []
    verdicts = []
    for name, what, _over in CONDITIONS:
        rs = [r for r in rows if r.get("condition") == name]
        if not rs:
            continue
        to = stats.paired_test(rs, "mapper", "egm", "gm", ["seed"], "map_overlap_mean")
        te = stats.paired_test(rs, "mapper", "egm", "gm", ["seed"], "map_loc_error_mean")

        def ci(t):
            if t["n"] < 2 or not math.isfinite(t["ci"]):
                return f"{t['mean_diff']:+.3f}"
            return f"{t['mean_diff']:+.3f} [{t['ci_low']:+.3f}, {t['ci_high']:+.3f}]"

        sig = [
            t["n"] >= 2 and math.isfinite(t["ci"]) and (t["ci_low"] > 0 or t["ci_high"] < 0)
            for t in (to, te)
        ]
        said = []
        if sig[0]:
            said.append(f"overlap {'egm' if to['mean_diff'] > 0 else 'gm'} higher")
        if sig[1]:
            said.append(f"error {'egm' if te['mean_diff'] < 0 else 'gm'} lower")
        verdict = ("yes: " + ", ".join(said)) if said else "no (both CIs span 0)"
        verdicts.append((name, verdict))
        lines.append(
            f"| {name} | {what} | {te['n']} | {to['mean_a']:.3f} / {to['mean_b']:.3f}"
            f" | {ci(to)} | {te['mean_a']:.3f} / {te['mean_b']:.3f} | {ci(te)}"
            f" | {stats._p(to['p_t'])} / {stats._p(te['p_t'])} | {verdict} |"
        )
        for t in (to, te):
            csv_rows.append({"condition": name, **t})
    yes = [n for n, v in verdicts if v.startswith("yes")]
    no = [n for n, v in verdicts if not v.startswith("yes")]
    lines += [
        "",
        "Overlap is not accuracy: gm resamples at every update, which gathers its"
        " particles on a few lineages (overlap near 1 whether or not they are right); egm"
        " resamples only when the weights degenerate and jitters the worst, so it keeps"
        " more of its cloud apart. The mean error of the best particle says which filter"
        " is nearer the truth.",
        "",
        "**Conclusion.** "
        + (
            f"The filters differ (95 % CI of overlap or error excludes 0) under: {', '.join(yes)}."
            if yes
            else "In no condition does the 95 % CI of the egm − gm difference exclude 0."
        )
        + (f" The effect vanishes (CI spans 0) under: {', '.join(no)}." if no else ""),
        "",
    ]
    _write_csv(out / "conditions.csv", csv_rows)
    return lines
