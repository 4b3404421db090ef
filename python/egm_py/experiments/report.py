"""Runs an experiment as a sweep and writes its report: tables.md, the table CSVs and the
figures; `write_doc` turns the same report into docs/paper.md (the paper's numbers beside
ours), from one or more runs.csv."""

from __future__ import annotations

import csv
from pathlib import Path

from egm_py import atomic
from egm_py.experiments import figures as figs
from egm_py.experiments.design import NAMES, VERSION, Options, cells
from egm_py.experiments.tables import (
    errors,
    table_conditions,
    table_environments,
    table_hexagon,
    table_setups,
)
from egm_py.sweep import parse_value, run_sweep


def run(
    name: str,
    out: str | Path,
    opt: Options,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, list[dict]]:
    """Runs `name` (`paper` = all) into `out`; returns {experiment: rows} and writes the
    report (tables.md, tableN.csv, figures)."""
    out = Path(out)
    names = NAMES if name == "paper" else (name,)
    all_cells = [c for n in names for c in cells(n, opt, out / "runs")]
    rows = run_sweep(
        all_cells,
        "egm_py.experiments:experiment_task",
        out / "runs.csv",
        executor=executor,
        workers=workers,
        address=address,
        progress=progress,
        salt=VERSION,
    )
    by_exp = {n: [r for r in rows if r["experiment"] == n] for n in names}
    report(by_exp, out)
    return by_exp


def read_runs(paths: list[str | Path]) -> dict[str, list[dict]]:
    """{experiment: rows} from runs.csv files (a later file's experiment replaces an
    earlier file's: pass the newest last)."""
    by_exp: dict[str, list[dict]] = {}
    for path in paths:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such runs.csv")
        with path.open(encoding="utf-8", newline="") as f:
            # An empty cell is a field that run did not have (one runs.csv holds the union
            # of every experiment's columns: the hexagon's 6 segments beside the offices'
            # 10), so it is left out, as in the rows the sweep returned.
            rows = [{k: parse_value(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
        found: dict[str, list[dict]] = {}
        for r in rows:
            if "experiment" not in r or "seed" not in r:
                raise ValueError(f"{path}: not a runs.csv (no experiment/seed column)")
            found.setdefault(str(r["experiment"]), []).append(r)
        for name, rs in found.items():
            if name not in NAMES:
                raise ValueError(f"{path}: unknown experiment {name!r}")
            for r in rs:
                r["_source"] = str(path)
            by_exp[name] = rs
    return {n: by_exp[n] for n in NAMES if n in by_exp}


def _seeds_line(by_exp: dict[str, list[dict]]) -> str:
    parts = []
    for name, rows in by_exp.items():
        seeds = sorted({int(r["seed"]) for r in rows})
        if not seeds:
            continue
        span = f"{seeds[0]}–{seeds[-1]}" if len(seeds) > 1 else f"{seeds[0]}"
        parts.append(f"{name}: seeds {span} ({len(seeds)} per cell, {len(rows)} runs)")
    return "; ".join(parts)


# ----- report -----


def report_lines(by_exp: dict[str, list[dict]], out: Path) -> list[str]:
    """The report's Markdown lines (figures referenced by file name, written into `out`)."""
    lines = [
        f"Runs: {_seeds_line(by_exp)}. Each value is the mean ± 95% confidence half-width"
        ' over seeds (runs in brackets); "ours / paper (Δ)" cells set the paper\'s printed'
        " value and ours − paper beside it. One row per run is in runs.csv. Our distances"
        " are ∫|v|dt from wheel odometry; drive energy is the battery model's idle + motion"
        " share (egm_py.battery).",
        "",
    ]
    what = {
        "setups": "Tables 1–2 and Figure 9",
        "environments": "Tables 3–4 (with the graph column and the L row) and Figure 11",
        "hexagon": "Table 5 and Figure 10",
        "conditions": "the conditions sweep",
    }
    missing = [n for n in NAMES if n not in by_exp]
    if missing:
        lines += [
            "**Not in these runs:** "
            + "; ".join(
                f"{what[n]} (`egm experiment {n} --seeds 10 --out R`, then the report)"
                for n in missing
            )
            + ".",
            "",
        ]
    failed = [e for rows in by_exp.values() for e in errors(rows)]
    if failed:
        lines += ["**Failed cells** (rerun the command to retry them):", "", *failed, ""]
    if "setups" in by_exp:
        lines += table_setups(by_exp["setups"], out)
        lines += figs.figure_setups(by_exp["setups"], out)
    if "environments" in by_exp:
        lines += table_environments(by_exp["environments"], out)
        lines += figs.figure_environments(by_exp["environments"], out)
    if "hexagon" in by_exp:
        lines += table_hexagon(by_exp["hexagon"], out)
        lines += figs.figure_hexagon(by_exp["hexagon"], out)
    if "conditions" in by_exp:
        lines += table_conditions(by_exp["conditions"], out)
        lines += figs.figure_conditions(by_exp["conditions"], out)
    return lines


def report(by_exp: dict[str, list[dict]], out: Path, opt: Options | None = None) -> Path:
    """Writes tables.md, the table CSVs and the figures for the experiments in `by_exp`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# egm: the paper's experiments", "", *report_lines(by_exp, out)]
    path = out / "tables.md"
    atomic.write_file(path, "\n".join(lines) + "\n")
    return path


DOC_INTRO = """# The paper's experiments, reproduced, beside the paper's numbers

*Mobile Robot Navigation with Enhanced 2D Mapping and Multi-Sensor Fusion* (Sensors
25(8):2408, 2025) evaluates its fusion + EGM stack on a simulated Tiago in three offices,
with four sensor setups (Tables 1–4), and on a real Tiago driving a hexagon with 1000
particles (Table 5). This page sets our runs of the same experiments beside the numbers the
paper prints (egm_py.experiments.paper_data). It is generated, tables and figures, by

```bash
egm experiment paper --seeds 10 --out results/paper          # runs (resumable)
egm experiment report --runs results/paper/runs.csv --doc docs/paper.md
```

(`report` takes several runs.csv, e.g. the hexagon and the conditions sweep from one
folder and Tables 1–4 from another; an experiment in a later file replaces the same
experiment in an earlier one.) The runs.csv files behind this page are kept in
`docs/data/paper/`, so that `egm experiment report --runs docs/data/paper/*.csv --out
results/paper-report --doc docs/paper.md` rewrites it from them alone; the figures that
draw trajectories or particle clouds also need the runs' folders (`_artifacts`):
without them, those figures are drawn empty or left out.

Our setting is not the paper's: this project's simulator (`crates/egm-sim`, scenarios in
`scenarios/`), not its Gazebo worlds or lab; our robot drives at up to 0.5 m/s and 1.0
rad/s, the paper's at 0.15 m/s and 0.5 rad/s; where RTAB-Map stood we run our graph back
end (`--mapper graph`, crates/egm-core/src/graph), which maps from the same fused LiDAR
scan. The numbers compare in kind, not one to one; every table says what agrees, what
does not, and why.

## The paper's metrics as it defines them (§4.2), and ours

- **Distance**: Σ|v_x|·Δt over the odometry's forward speed (`nav_odom_distance`; our
  default `nav_distance` sums the odometry's position steps, the same up to its noise).
- **Battery**: its rule as stated, charge and voltage fall by Δd·0.01 % per step
  (`nav_rule_charge_pct`, `nav_rule_voltage_pct`); its printed values are ~10× that, so we
  show the rule and say so. Our battery model's drive energy (Wh) stays beside it.
- **CPU usage %**: our stack's process time (fusion, SLAM or AMCL, planning, DWA; not the
  simulator) over the simulated duration, in % of one core (`nav_cpu_pct`).
- **Stable / not stable velocity** (the paper gives no formula): from the odometry's
  linear and angular speed at the control rate (10 Hz), the centred running median over
  1 s; a tick is *off* when the speed is more than 10 % of the speed limit from that
  median; a run's trace is **stable** when at most 10 % of the ticks the robot is
  commanded to move are off (`egm_py.mission.metrics.velocity_stability`; `nav_unstable_v`,
  `nav_stable_v`, and `_w`). A median follows the intended changes (ramps, stops at
  goals, turns on the spot) and leaves out oscillation about them (DWA switching
  between trajectories, stop-and-go), which is what "not stable" looks like in a trace;
  a threshold relative to the limit makes it independent of the robot's speed.
  Synthetic traces test it (tests/test_paper_metrics.py): a trapezoidal profile with a
  stop is stable, the same with a ±0.1 m/s dither at 2.5 Hz is not.
- **Overlap ratio** (eqs. 11–12): the fraction of particles within 0.5 m of the true
  position, SLAM particles in mapping (Table 5), AMCL's in navigation.
- **L** (Table 3): from an unknown start (AMCL's `global_localization` on the map egm or
  the graph back end built, up to 5000 particles), driving the tour, the time and true
  distance until the estimate is within 0.5 m and 0.3 rad of the truth on 3 consecutive
  updates (egm_py.experiments.localize).
"""


def write_doc(by_exp: dict[str, list[dict]], out: str | Path, doc: str | Path) -> Path:
    """Writes the report into `out` and docs/paper.md (`doc`) from it: the intro, the
    tables with the paper's numbers beside ours, the figures copied to img/paper/ beside
    the page (a figure not drawn this time keeps the drawing already there)."""
    out, doc = Path(out), Path(doc)
    out.mkdir(parents=True, exist_ok=True)
    lines = report_lines(by_exp, out)
    img = doc.parent / "img" / "paper"
    img.mkdir(parents=True, exist_ok=True)
    text = []
    for line in lines:
        if line.startswith("![") and "](" in line and line.endswith(".png)"):
            name = line[line.index("](") + 2 : -1]
            if (out / name).exists():
                atomic.write_file(img / name, (out / name).read_bytes())
            if (img / name).exists():
                line = line.replace(f"]({name})", f"](img/paper/{name})")
        text.append(line)
    sources = sorted({r.get("_source", "") for rows in by_exp.values() for r in rows} - {""})
    head = [DOC_INTRO, "## The runs", ""]
    if sources:
        head += ["From " + ", ".join(f"`{s}`" for s in sources) + ".", ""]
    atomic.write_file(doc, "\n".join([*head, *text]).rstrip() + "\n")
    return doc
