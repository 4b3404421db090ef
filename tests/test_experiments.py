"""The paper's experiments: cells, the battery model, a tiny sweep end to end with its
tables and figures, and that a rerun resumes instead of redoing."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from egm_py import experiments
from egm_py.battery import BatteryModel
from egm_py.experiments import Options
from egm_py.experiments.design import CONDITION_NAMES


def test_cells_pair_methods_on_the_same_seeds(tmp_path):
    opt = Options(seeds=3, first_seed=5)
    setups = experiments.cells("setups", opt, tmp_path)
    assert len(setups) == 4 * 3
    assert {c.params["setup"] for c in setups} == {"AS", "FB_CL", "LRFB_C", "FB_L"}
    env = experiments.cells("environments", opt, tmp_path)
    seeds = {m: sorted(c.seed for c in env if c.params["mapper"] == m) for m in ("egm", "gm")}
    assert seeds["egm"] == seeds["gm"] == [5, 5, 5, 6, 6, 6, 7, 7, 7]
    # Tables 3-4 carry the graph back end where the paper ran RTAB-Map; egm and graph
    # also measure the L row (localizing from an unknown start on their own maps).
    assert {c.params["mapper"] for c in env} == {"egm", "gm", "graph"}
    localizes = {c.params["mapper"] for c in env if c.params.get("localize")}
    assert localizes == {"egm", "graph"}
    # Table 5 as the paper ran it: one camera + one LiDAR, 1000 particles spread at start.
    hexagon = experiments.cells("hexagon", opt, tmp_path)
    assert {c.params["particles"] for c in hexagon} == {1000}
    assert {c.params["setup"] for c in hexagon} == {"F_CL"}
    assert all(c.params["navigate"] is False for c in hexagon)
    spread = {json.dumps(c.params["slam_config"]) for c in hexagon}
    assert spread == {json.dumps({"initial_spread": {"sigma_xy": 0.3, "sigma_theta": 0.1}})}
    # The conditions sweep: every condition, egm and gm on the same seeds, fewer particles.
    cond = experiments.cells("conditions", Options(seeds=5), tmp_path)
    assert len(cond) == len(CONDITION_NAMES) * 2 * 5
    for name in CONDITION_NAMES:
        cs = [c for c in cond if c.params["condition"] == name]
        by = {m: sorted(c.seed for c in cs if c.params["mapper"] == m) for m in ("egm", "gm")}
        assert by["egm"] == by["gm"] == [0, 1, 2, 3, 4]
    p = {c.params["condition"]: c.params for c in cond}
    assert p["base"]["particles"] == 100 and p["particles-30"]["particles"] == 30
    # All start at the start pose but in "spread" (Table 5's random start).
    assert p["spread"]["slam_config"]["initial_spread"]["sigma_xy"] == 0.3
    assert p["base"]["slam_config"] == {}
    assert p["feature-poor"]["slam_config"] == {"usable_range": 2.0}
    assert len(p["kidnap"]["kidnap"]) == 4 and "world_config" in p["odometry-x10"]
    assert len({c.key() for c in cond}) == len(cond)  # every cell its own config hash
    with pytest.raises(ValueError, match="conditions = nope"):
        experiments.cells("conditions", Options(conditions=("nope",)), tmp_path)
    with pytest.raises(ValueError, match="experiment = 'tables'"):
        experiments.cells("tables", opt, tmp_path)


def test_battery_energy_adds_idle_motion_and_compute():
    b = BatteryModel()
    # 10 s at 0.5 m/s straight, then 10 s turning at 1 rad/s, 2 s of CPU.
    t = np.arange(0, 20.01, 0.1)
    v = np.where(t < 10, 0.5, 0.0)
    w = np.where(t < 10, 0.0, 1.0)
    cmds = np.column_stack([t, v, w, v, w])
    wh = b.energy_wh(cmds, 20.0, 2.0)
    joules = 40 * 20 + 29.4 * 0.5 * 10 + 8.0 * 1.0 * 10 + 15 * 2
    assert wh == pytest.approx(joules / 3600, rel=1e-3)
    assert b.percent(wh) == pytest.approx(100 * wh / 720)
    assert b.energy_wh(np.zeros((0, 5)), 0.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="must be >= 0"):
        b.energy_wh(cmds, -1.0, 0.0)


def test_hexagon_sweep_writes_table5_and_resumes(tmp_path):
    opt = Options(seeds=2, waypoints=1, hexagon_particles=30)
    rows = experiments.run("hexagon", tmp_path, opt, executor="serial", progress=False)["hexagon"]
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert {(r["mapper"], r["seed"]) for r in rows} == {
        (m, s) for m in ("egm", "gm") for s in (0, 1)
    }
    for r in rows:
        assert r["map_goals"] == 1
        assert 0.0 <= r["map_overlap_mean"] <= 1.0
        assert r["map_distance"] > 1.0
        assert r["map_energy_wh"] > 0
    text = (tmp_path / "tables.md").read_text()
    assert "Table 5" in text and "30 SLAM particles" in text
    assert "paired on seed" in text  # two pairs: a paired test is reported
    assert (tmp_path / "fig10_hexagon_particles.png").stat().st_size > 10_000
    with (tmp_path / "table5.csv").open() as f:
        table = list(csv.DictReader(f))
    assert {t["mapper"] for t in table} == {"egm", "gm"}
    # A rerun finds every cell in runs.csv: same rows, nothing recomputed.
    again = experiments.run("hexagon", tmp_path, opt, executor="serial", progress=False)
    assert [r["wall_s"] for r in again["hexagon"]] == [r["wall_s"] for r in rows]
    with (tmp_path / "runs.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 4


def test_overhang_recall_is_one_on_the_truth_and_zero_on_an_empty_map():
    from egm_py.sim import World, scenario_path

    world = World.from_file(str(scenario_path("complex")), "AS", 0)
    grid, res, origin = world.occupancy(resolution=0.05)
    assert experiments.overhang_recall("complex", grid, res, origin) == pytest.approx(1.0)
    assert experiments.overhang_recall("complex", np.zeros_like(grid), res, origin) == 0.0
    # Only the legs (what a LiDAR at 0.2 m sees): the tops' edges stay unseen.
    legs = np.zeros_like(grid)
    for p in world.parts():
        if p["solid"] and p["z_min"] <= 0.2 <= p["z_max"]:
            for x, y in p["outline"]:
                legs[int((y - origin[1]) / res), int((x - origin[0]) / res)] = 1.0
    assert experiments.overhang_recall("complex", legs, res, origin) < 0.1


def test_overhang_collisions_count_driving_hits_on_parts_above_the_lidar_plane():
    from types import SimpleNamespace

    from egm_py.mission import SegmentContact as C

    contacts = [
        C(22.9, "aisle_desk", "top", True, 0.50, 0.49),  # the paper's failure
        C(30.1, "aisle_desk", "leg0", True, 0.20, 0.21),  # a leg: the LiDAR sees it
        C(41.0, "aisle_desk", "top", False),  # pushed into it while standing
        C(50.0, "walker1", "torso", True, 0.30, 0.30),  # people move: not static
    ]
    assert str(contacts[0]) == "22.9:aisle_desk:top(driving: cmd v=0.50, odom v=0.49)"
    assert str(contacts[2]) == "41.0:aisle_desk:top(standing)"
    segs = [SimpleNamespace(contacts=contacts), SimpleNamespace(contacts=[])]
    assert experiments.overhang_collisions("complex", segs) == 1
    # Where: the truth pose at each collision's time, flagged when under an overhang.
    truth = np.array([[t, t / 10.0, 5.0, 0.0] for t in np.arange(0.0, 60.0, 0.05)])
    pts = experiments.collision_points("complex", segs, truth)
    assert pts.shape == (3, 3)
    np.testing.assert_allclose(pts[:, 0], [2.29, 3.01, 5.0], atol=0.01)
    assert pts[:, 2].tolist() == [1.0, 0.0, 0.0]
