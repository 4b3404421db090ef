"""Tables 1–5 from the rows of an experiment (Markdown lines plus a CSV per table)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from egm_py import stats
from egm_py.experiments.design import ENVIRONMENTS, MAPPERS, SETUPS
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
    with path.open("w", newline="") as f:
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


def _accumulated(r: dict, what: str, i: int) -> float:
    """Segment 0..i of `what` (distance, time) summed: the paper's accumulated figures."""
    return sum(r.get(f"nav_seg{k}_{what}", math.nan) for k in range(i + 1))


def table_setups(rows: list[dict], out: Path) -> list[str]:
    """Tables 1 and 2: accumulated distance / time per segment for each sensor setup."""
    rows = ok_rows(rows)
    nseg = n_segments(rows, "nav")
    names = _seg_names(nseg)
    lines: list[str] = []
    csv_rows: list[dict] = []
    for num, (what, unit) in ((1, ("distance", "m")), (2, ("time", "s"))):
        lines += [
            f"### Table {num}: accumulated {what} ({unit}) per segment, four sensor setups, egm",
            "",
            "| segment | " + " | ".join(SETUPS) + " |",
            "|---|" + "---:|" * len(SETUPS),
        ]
        for i, seg in enumerate([*names, "total"]):
            cells_ = []
            for setup in SETUPS:
                rs = [r for r in rows if r["setup"] == setup]
                if seg == "total":
                    metric_rows = [{**r, "_v": r.get(f"nav_{what}")} for r in rs]
                else:
                    metric_rows = [{**r, "_v": _accumulated(r, what, i)} for r in rs]
                text, s = _cell(metric_rows, "_v", 1)
                cells_.append(text)
                if s:
                    csv_rows.append(
                        {"table": num, "segment": seg, "setup": setup, "metric": what, **s}
                    )
            label = f"**{seg}**" if seg == "total" else seg
            lines.append(f"| {label} | " + " | ".join(cells_) + " |")
        lines.append("")
    # goals, collisions and errors beside the accumulated figures
    lines += [
        "| setup | goals reached | collisions | of them under overhangs | loc. error (m)"
        " | overlap | drive energy (Wh) | overhangs in the map |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for setup in SETUPS:
        rs = [r for r in rows if r["setup"] == setup]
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
    _write_csv(out / "table1_2.csv", csv_rows)
    return lines


def table_environments(rows: list[dict], out: Path) -> list[str]:
    """Tables 3 and 4: three environments × {egm, gm}; RTAB-Map cannot run here."""
    rows = ok_rows(rows)
    lines = [
        "### Table 3: distance (m) and goals reached per environment (navigation phase, AS)",
        "",
        "| environment | egm distance | gm distance | RTAB-Map | egm goals | gm goals"
        " | shortest path (m) |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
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
    }
    for env in ENVIRONMENTS:
        e = {m: [r for r in rows if r["scenario"] == env and r["mapper"] == m] for m in MAPPERS}
        if not e["egm"] and not e["gm"]:
            continue
        n = n_segments(e["egm"] or e["gm"], "nav")
        lines.append(
            f"| {env} | {_cell(e['egm'], 'nav_distance')[0]} | {_cell(e['gm'], 'nav_distance')[0]}"
            f" | not run (no RTAB-Map here) | {_cell(e['egm'], 'nav_reached', 1)[0]} / {n}"
            f" | {_cell(e['gm'], 'nav_reached', 1)[0]} / {n}"
            f" | {_cell(e['egm'] or e['gm'], 'nav_shortest')[0]} |"
        )
        for m in MAPPERS:
            for s in stats.summarize(e[m], [], list(metrics)):
                csv_rows.append({"environment": env, "mapper": m, **s})
    lines += [
        "",
        "Shortest path: per leg, the shortest path along which the robot's disc keeps"
        f" {REFERENCE_CLEARANCE * 100:.0f} cm from every true footprint present at the start"
        " (egm_py.mission.shortest_paths); the robot also drives round people and the objects"
        " that appear later.",
        "",
        "### Table 4: time (s), collisions, SLAM and localization error, CPU and energy",
        "",
        "| environment | mapper | time (s) | collisions | SLAM error (m) | loc. error (m)"
        " | overlap | SLAM CPU (s) | nav. CPU (s) | drive energy (Wh) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for env in ENVIRONMENTS:
        for m in MAPPERS:
            rs = [r for r in rows if r["scenario"] == env and r["mapper"] == m]
            if not rs:
                continue
            vals = [_cell(rs, k, metrics[k])[0] for k in TABLE4_COLUMNS]
            lines.append(f"| {env} | {m} | " + " | ".join(vals) + " |")
    lines.append("")
    tests = _paired(rows, ["scenario", "seed"], list(metrics))
    if tests:
        lines += ["egm vs gm over all environments, paired on environment and seed:", "", tests, ""]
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


def _paired(rows: list[dict], pair_on: list[str], metrics: list[str]) -> str:
    tests = []
    for m in metrics:
        t = stats.paired_test(rows, "mapper", "egm", "gm", pair_on, m)
        if t["n"] >= 2:
            tests.append(t)
    return stats.paired_markdown(tests) if tests else ""


def table_hexagon(rows: list[dict], out: Path) -> list[str]:
    """Table 5: the hexagon with 1000 SLAM particles, egm vs gm (mapping phase)."""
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
    lines = [
        f"### Table 5: hexagon of six segments, {particles} SLAM particles, egm vs gm",
        "",
        "| metric | egm | gm |",
        "|---|---:|---:|",
    ]
    csv_rows = []
    for key, label, d in metrics:
        e = [r for r in rows if r["mapper"] == "egm"]
        g = [r for r in rows if r["mapper"] == "gm"]
        lines.append(f"| {label} | {_cell(e, key, d)[0]} | {_cell(g, key, d)[0]} |")
        for m, rs in (("egm", e), ("gm", g)):
            for s in stats.summarize(rs, [], [key]):
                csv_rows.append({"mapper": m, **s})
    lines.append("")
    tests = _paired(rows, ["seed"], [k for k, _, _ in metrics])
    if tests:
        lines += ["egm vs gm, paired on seed:", "", tests, ""]
    _write_csv(out / "table5.csv", csv_rows)
    return lines
