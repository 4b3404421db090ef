"""Runs an experiment as a sweep and writes its report: tables.md, the table CSVs and the
figures."""

from __future__ import annotations

from pathlib import Path

from egm_py.experiments import figures as figs
from egm_py.experiments.design import NAMES, VERSION, Options, cells
from egm_py.experiments.tables import errors, table_environments, table_hexagon, table_setups
from egm_py.sweep import run_sweep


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
    report(by_exp, out, opt)
    return by_exp


# ----- report -----


def report(by_exp: dict[str, list[dict]], out: Path, opt: Options) -> Path:
    """Writes tables.md, the table CSVs and the figures for the experiments in `by_exp`."""
    lines = [
        "# egm: the paper's experiments",
        "",
        f"Seeds {opt.first_seed}–{opt.first_seed + opt.seeds - 1} ({opt.seeds} per cell);"
        " each value is the mean ± 95% confidence half-width over seeds (runs in brackets)."
        " One row per run is in runs.csv. Distances are ∫|v|dt from wheel odometry. Drive"
        " energy is the battery model's idle + motion share (egm_py.battery; compute energy,"
        " which depends on the machine, is in runs.csv as cpu_*_energy_wh).",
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
    path = out / "tables.md"
    path.write_text("\n".join(lines) + "\n")
    return path
