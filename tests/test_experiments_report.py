"""The report generator on a tiny synthetic runs.csv: every table sets the paper's printed
numbers beside ours with the difference, says what agrees, checks the headline claims,
and `egm experiment report --doc` writes the page with its figures in one command."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from egm_py.cli import main
from egm_py.experiments import paper_data
from egm_py.experiments.design import CONDITION_NAMES, ENVIRONMENTS, SETUPS
from egm_py.experiments.report import read_runs, write_doc

SEEDS = (0, 1, 2)


def _nav(segs, rng, extra_d=1.0, extra_t=-5.0):
    r = {}
    for i, (d, t, _g) in enumerate(segs):
        r[f"nav_seg{i}_distance"] = d + extra_d + rng.normal(0, 0.01)
        r[f"nav_seg{i}_time"] = t + extra_t
        r[f"nav_seg{i}_reached"] = 1
    r["nav_distance"] = sum(r[f"nav_seg{i}_distance"] for i in range(len(segs)))
    r["nav_time"] = sum(r[f"nav_seg{i}_time"] for i in range(len(segs)))
    r["nav_reached"] = len(segs)
    r["nav_odom_distance"] = r["nav_distance"]
    r["nav_rule_charge_pct"] = r["nav_rule_voltage_pct"] = 0.01 * r["nav_distance"]
    r["nav_cpu_pct"] = 12.0 + rng.normal(0, 0.1)
    r["nav_unstable_v"], r["nav_stable_v"] = 0.02, 1
    r["nav_unstable_w"], r["nav_stable_w"] = 0.3, 0
    for k in ("nav_collisions", "nav_overhang_collisions"):
        r[k] = 0
    for k in ("nav_loc_error_mean", "map_loc_error_mean"):
        r[k] = 0.05 + rng.normal(0, 0.005)
    r["nav_overlap_mean"], r["map_overhang_recall"], r["nav_energy_wh"] = 1.0, 0.3, 2.0
    r["cpu_slam"], r["cpu_nav_s"], r["nav_shortest"] = 7.0, 11.0, 45.0
    return r


def synthetic_rows() -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    base = {"status": "ok", "particles": 30, "waypoints": None}
    for setup in SETUPS:
        for s in SEEDS:
            rows.append(
                {
                    **base,
                    "experiment": "setups",
                    "scenario": "complex",
                    "setup": setup,
                    "mapper": "egm",
                    "seed": s,
                    **_nav(paper_data.TABLE1[setup], rng),
                }
            )
    for env in ENVIRONMENTS:
        for m in ("egm", "gm", "graph"):
            for s in SEEDS:
                # graph drives 10 % further than egm in every environment.
                segs = paper_data.TABLE3[(env, "egm")]
                r = _nav(segs, rng, extra_d=0.0 if m != "graph" else 0.1 * segs[0][0])
                if m == "graph":
                    for i, (d, _t, _g) in enumerate(segs):
                        r[f"nav_seg{i}_distance"] = 1.1 * d
                    r["nav_distance"] = 1.1 * sum(x[0] for x in segs)
                if m == "egm":
                    r |= {"loc_distance": 1.5, "loc_time": 6.0, "loc_found": 1}
                if m == "graph":
                    r |= {"loc_distance": 2.5, "loc_time": 9.0, "loc_found": 1}
                rows.append(
                    {
                        **base,
                        "experiment": "environments",
                        "scenario": env,
                        "setup": "AS",
                        "mapper": m,
                        "seed": s,
                        **r,
                    }
                )
    for m in ("egm", "gm"):
        for s in SEEDS:
            r = {"map_distance": 14.2, "map_time": 50.0, "map_reached": 6, "map_collisions": 0}
            ov = (0.9 if m == "egm" else 0.6) + rng.normal(0, 0.01)
            for i, d in enumerate(paper_data.HEXAGON_PLANNED):
                r |= {
                    f"map_seg{i}_distance": d + 0.1,
                    f"map_seg{i}_time": 8.0,
                    f"map_seg{i}_reached": 1,
                    f"map_seg{i}_overlap": ov,
                    f"map_seg{i}_loc_error": 0.1,
                }
            r |= {"map_overlap_mean": ov, "map_loc_error_mean": 0.1, "cpu_slam": 80.0}
            rows.append(
                {
                    **base,
                    "experiment": "hexagon",
                    "scenario": "hexagon",
                    "setup": "F_CL",
                    "mapper": m,
                    "particles": 1000,
                    "seed": s,
                    **r,
                }
            )
    for cond in CONDITION_NAMES:
        for m in ("egm", "gm"):
            for s in range(5):
                # Only "kidnap" separates the filters; elsewhere the two are the same runs.
                gap = 0.2 if (cond == "kidnap" and m == "egm") else 0.0
                noise = rng.normal(0, 0.01) if m == "egm" else 0.0
                rows.append(
                    {
                        **base,
                        "experiment": "conditions",
                        "scenario": "hexagon",
                        "setup": "F_CL",
                        "mapper": m,
                        "particles": 100,
                        "condition": cond,
                        "seed": s,
                        "map_overlap_mean": 0.7 + gap + noise + 0.01 * s,
                        "map_loc_error_mean": 0.2 - gap / 2 + noise + 0.01 * s,
                    }
                )
    return rows


def write_runs(path, rows):
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: "" if r.get(k) is None else r.get(k) for k in cols})


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    write_runs(d / "runs.csv", synthetic_rows())
    doc = d / "docs" / "paper.md"
    assert (
        main(
            [
                "experiment",
                "report",
                "--runs",
                str(d / "runs.csv"),
                "--out",
                str(d / "out"),
                "--doc",
                str(doc),
            ]
        )
        == 0
    )
    return d, doc.read_text()


def test_every_table_has_the_papers_numbers_and_the_difference(page):
    _d, text = page
    # Table 1: ours = paper + 1.0 m per segment: the paper's value and +1.0 beside ours.
    s0 = paper_data.TABLE1["AS"][0][0]
    assert f"{s0 + 1:.1f} ± 0.0 (3) / {s0:.1f} (+1.0)" in text
    assert "/ 51.8 (" in text  # the AS total
    # Table 3: the graph column stands beside RTAB-Map's numbers, with the L row.
    assert "graph D (m) / paper RTAB-Map" in text
    assert "/ 12.59 (" in text  # RTAB-Map's L distance in the simple office
    assert "1.50 ± 0.00 (3) / 0.00 (+1.50)" in text  # our L beside EGM's 0
    assert "2.50 ± 0.00 (3) / 12.59 (-10.09)" in text  # the graph's L beside RTAB-Map's
    assert "on egm's map in 3/3 runs" in text and "on graph's map in 3/3 runs" in text
    # Table 5 per segment, planned lengths and the paper's overlap.
    assert "| P0→P1 | 2.0 |" in text and "/ 48 (" in text
    # Table 2 / 4: the battery rule, CPU, and the velocity criterion with the paper's.
    assert "charge decrease % (rule: Σ Δd·0.01)" in text and "/ 5.30 (" in text
    assert "stable (3/3 runs; 2 % off) / 0.15, stable" in text
    assert "not stable (0/3 runs; 30 % off) / 0.5, not stable" in text
    # One sentence per table on what agrees, what does not and why.
    assert (
        text.count("What agrees, what does not, why")
        + text.count("what agrees, what does not, why")
        >= 5
    )
    assert "0.15 m/s" in text


def test_headline_claims_are_checked_against_ours(page):
    _d, text = page
    line = next(x for x in text.splitlines() if x.startswith("| distance, EGM vs RTAB-Map"))
    cells = [c.strip() for c in line.split("|")[1:-1]]
    assert cells[1] == "-8.0 %"  # the abstract
    assert cells[2] == "-6.9 %"  # what the paper's own Table 3 gives
    # Ours: graph drove 10 % further than egm, so egm is 1 - 1/1.1 = 9.1 % shorter.
    assert cells[3] == "-9.1 %"


def test_conditions_conclusion_names_where_the_effect_is_and_where_it_vanishes(page):
    _d, text = page
    concl = next(x for x in text.splitlines() if x.startswith("**Conclusion.**"))
    assert "differ" in concl and "kidnap" in concl.split("vanishes")[0]
    assert "base" in concl.split("vanishes")[1]
    row = next(x for x in text.splitlines() if x.startswith("| kidnap |"))
    assert "yes: overlap egm higher, error egm lower" in row


def test_doc_is_one_command_with_its_figures(page):
    d, text = page
    assert text.startswith("# The paper's experiments, reproduced")
    assert "egm experiment report --runs" in text
    for name in ("fig9_setups_heatmap.png", "fig11_environments.png", "fig_conditions.png"):
        assert f"](img/paper/{name})" in text
        assert (d / "docs" / "img" / "paper" / name).stat().st_size > 5_000
    assert (d / "out" / "tables.md").exists()


def test_read_runs_refuses_what_is_not_a_runs_csv(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_runs([tmp_path / "missing.csv"])
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a runs.csv"):
        read_runs([bad])
    other = tmp_path / "other.csv"
    other.write_text("experiment,seed\nfoo,0\n")
    with pytest.raises(ValueError, match="unknown experiment 'foo'"):
        read_runs([other])
    # A later file's experiment replaces an earlier one's.
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    rows = [r for r in synthetic_rows() if r["experiment"] == "hexagon"]
    write_runs(a, rows)
    write_runs(b, rows[:2])
    assert len(read_runs([a, b])["hexagon"]) == 2
    assert write_doc(read_runs([a]), tmp_path / "o", tmp_path / "p.md").exists()


def test_the_report_says_which_experiments_it_lacks(tmp_path):
    rows = [r for r in synthetic_rows() if r["experiment"] == "hexagon"]
    write_runs(tmp_path / "runs.csv", rows)
    doc = write_doc(read_runs([tmp_path / "runs.csv"]), tmp_path / "o", tmp_path / "p.md")
    text = doc.read_text()
    assert "**Not in these runs:** Tables 1–2" in text and "Table 5 and" not in text
    assert "Table 5: the hexagon" in text


def test_one_runs_csv_of_every_experiment_reports_like_the_sweep_rows(tmp_path):
    """`egm experiment paper` writes one runs.csv whose columns are the union of every
    experiment's: an office row's tenth segment is an empty cell of a hexagon row, which
    must read back as absent (as in the sweep's own rows), not as a value."""
    rows = synthetic_rows()
    office = next(r for r in rows if r["experiment"] == "environments")
    office.update({f"map_seg{i}_overlap": 1.0 for i in range(10)})
    write_runs(tmp_path / "runs.csv", rows)
    by_exp = read_runs([tmp_path / "runs.csv"])
    assert all("map_seg9_overlap" not in r for r in by_exp["hexagon"])
    assert by_exp["environments"][0]["map_seg9_overlap"] == 1.0
    text = write_doc(by_exp, tmp_path / "o", tmp_path / "p.md").read_text()
    assert "Table 5: the hexagon" in text and "**Not in these runs:**" not in text


def test_a_page_rewritten_without_the_runs_folders_keeps_its_drawings(tmp_path):
    """Figure 10 needs the runs' folders; rewriting the page from runs.csv alone keeps the
    drawing it shows and says that it was not redrawn (a missing drawing is not linked)."""
    rows = [r for r in synthetic_rows() if r["experiment"] == "hexagon"]
    write_runs(tmp_path / "runs.csv", rows)
    by_exp = read_runs([tmp_path / "runs.csv"])
    doc = tmp_path / "docs" / "p.md"
    text = write_doc(by_exp, tmp_path / "o", doc).read_text()
    assert "](fig10_hexagon_particles.png)" in text and "Not redrawn" in text
    img = doc.parent / "img" / "paper" / "fig10_hexagon_particles.png"
    img.write_bytes(b"earlier drawing")
    text = write_doc(by_exp, tmp_path / "o2", doc).read_text()
    assert "](img/paper/fig10_hexagon_particles.png)" in text
    assert img.read_bytes() == b"earlier drawing"
