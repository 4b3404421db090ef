"""The mission loop end to end on a short real run: map the first waypoints of the simple
office, then navigate them with AMCL on the saved map; and bad configs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from egm_py import read_map
from egm_py.cli import main
from egm_py.geometry import GridMap
from egm_py.mission import (
    REFERENCE_CLEARANCE,
    Mission,
    MissionConfig,
    Segment,
    grid_clearance,
    narrowest,
    path_length,
    shortest_paths,
)
from egm_py.mission.reference import densify
from egm_py.nav import Costmap
from egm_py.sim import Contact, World, scenario_path


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission")
    cfg = MissionConfig(
        scenario="simple",
        setup="AS",
        mapper="egm",
        particles=8,
        amcl_min_particles=100,
        amcl_max_particles=300,
        seed=1,
        waypoints=3,
        segment_timeout=60.0,
    )
    mission = Mission(cfg, out)
    mapping, nav = mission.run()
    return out, mapping, nav


def test_short_mission_reaches_its_goals_without_collisions(short_run):
    out, mapping, nav = short_run
    assert len(mapping.segments) == len(nav.segments) == 3
    # P1 -> P2 passes the lone desk in the aisle whose top only the cameras see.
    for seg in mapping.segments + nav.segments:
        assert seg.reached, seg
        assert seg.final_error <= 0.3
        assert seg.collisions == 0 and seg.struck == 0, seg.contacts
    t = nav.totals()
    # home (1, 1) -> P0 (2, 5) -> P1 (5.5, 5) -> P2 (8.5, 5): at least the straight lines.
    straight = math.hypot(1.0, 4.0) + 3.5 + 3.0
    assert straight - 0.5 < t["shortest"] <= t["distance"] + 0.5
    assert t["distance"] < 1.15 * t["shortest"]
    assert t["loc_error_mean"] < 0.15
    assert t["overlap_mean"] > 0.5
    for module in ("fusion", "amcl", "planning", "dwa"):
        assert nav.cpu[module] > 0.0
    assert mapping.cpu["slam"] > 0.0
    # The saved SLAM map reads back and marks walls around the room.
    grid, res, _origin = read_map(str(out / "map.yaml"))
    assert res == pytest.approx(0.05) and (grid == 1.0).sum() > 200


def test_navigation_trajectory_follows_the_truth(short_run):
    _, _, nav = short_run
    err = np.hypot(nav.truth[:, 1] - nav.estimate[:, 1], nav.truth[:, 2] - nav.estimate[:, 2])
    assert err.max() < 0.4


def test_navigation_keeps_amcls_covariance_at_each_update(short_run):
    _, mapping, nav = short_run
    cov = nav.covariance
    assert mapping.covariance.shape == (0, 4)
    assert cov.shape[1] == 4 and len(cov) > 20  # AMCL updates on motion, not every tick
    t = cov[:, 0]
    assert np.all(np.diff(t) > 0) and nav.truth[0, 0] <= t[0] and t[-1] <= nav.truth[-1, 0]
    assert np.all(cov[:, 1:3] > 0.0)
    # A valid 2x2 covariance: |cov xy| <= sigma_x * sigma_y.
    assert np.all(np.abs(cov[:, 3]) <= np.sqrt(cov[:, 1] * cov[:, 2]) + 1e-12)


@pytest.mark.parametrize(
    "field, value",
    [
        ("setup", "XYZ"),
        ("mapper", "cartographer"),
        ("particles", 0),
        ("control_rate", 0.0),
        ("control_rate", math.nan),
        ("goal_tolerance", -0.1),
        ("segment_timeout", math.inf),
        ("waypoints", 0),
        ("amcl_max_particles", 10),
        ("height_band", (1.0, 0.5)),
        ("scenario", "no_such_scenario"),
        ("map_visit_limit", 1),
        ("map_visit_limit", 300),
        ("static_clear_from", -1.0),
        ("static_clear_margin", math.nan),
        ("camera_clear_from", -0.1),
        ("camera_clear_from", math.inf),
        ("near_field_memory", 0.0),
        ("near_field_memory", math.nan),
    ],
)
def test_bad_config_values_raise_value_error(field, value):
    cfg = MissionConfig(scenario="simple")
    setattr(cfg, field, value)
    with pytest.raises(ValueError, match=field):
        Mission(cfg)


def test_cli_writes_tables_and_plots(tmp_path):
    out = tmp_path / "m"
    args = ["mission", "--scenario", "simple", "--setup", "FB_L", "--waypoints", "1"]
    assert main([*args, "--particles", "5", "--amcl-particles", "200", "--out", str(out)]) == 0
    for name in ("segments.csv", "summary.md", "map.yaml", "map.pgm", "map.png", "trajectory.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = (out / "summary.md").read_text()
    assert "| home→P0 |" in summary and "**1/1**" in summary
    assert "its narrowest (cm)" in summary
    lines = (out / "segments.csv").read_text().splitlines()
    assert lines[0].startswith("phase,index,name,goal,distance") and len(lines) == 3


def test_cli_reports_bad_mapper(tmp_path, capsys):
    rc = main(["mission", "--scenario", "simple", "--mapper", "xx", "--out", str(tmp_path)])
    assert rc == 2
    assert "mapper" in capsys.readouterr().err


def test_the_reference_path_keeps_its_clearance_from_the_true_geometry():
    w = World.from_file(str(scenario_path("complex")), setup="none", seed=0)
    r = w.robot_size[0]
    goals = list(w.waypoints)
    paths = shortest_paths(w, goals)
    start = w.home[:2]
    for goal, path in zip(goals, paths, strict=True):
        assert path is not None
        assert np.allclose(path[0], start, atol=0.02) and np.allclose(path[-1], goal, atol=0.02)
        assert path_length(path) >= math.dist(start, goal) - 1e-9
        # Every point of every straight piece, checked against the exact footprints.
        pieces = zip(path[:-1], path[1:], strict=True)
        steps = [np.linspace(a, b, 2 + int(math.dist(a, b) / 5e-3)) for a, b in pieces]
        pts = np.concatenate(steps)
        assert w.clearance(pts).min() >= r + REFERENCE_CLEARANCE
        start = goal
    # P4 -> P5 squeezes between the diamond and the round table with a few cm to spare; a
    # robot that keeps 10 cm goes round the middle desk instead.
    assert path_length(paths[5]) < 10.0
    assert path_length(shortest_paths(w, goals[4:6], clearance=0.10)[1]) > 11.0
    # Each keeps its 1 cm; P4 -> P5 keeps less than the 3 cm the navigation keeps.
    assert all(narrowest(w, p) >= REFERENCE_CLEARANCE - 1e-6 for p in paths)
    assert narrowest(w, paths[5]) < 0.03
    assert math.isnan(narrowest(w, None))
    # On the true world rasterized on 2 cm cells the disc along it stays off every cell.
    assert grid_clearance(w.occupancy(resolution=0.02), densify(paths[5])).min() >= r


def test_grid_clearance_measures_to_the_occupied_cells_squares():
    grid = np.zeros((4, 5), dtype=np.float32)
    grid[1, 2] = 1.0  # the square x in [2.5, 3.5) m, y in [1.5, 2.5) m (1 m cells)
    m = GridMap(grid, 1.0, (0.5, 0.5, 0.0))
    pts = np.array([[3.0, 2.0], [5.5, 2.0], [3.0, 0.5], [4.5, 3.5], [2.0, 2.0]])
    d = grid_clearance(m, pts)
    assert np.allclose(d, [0.0, 2.0, 1.0, math.sqrt(2.0), 0.5])
    assert np.isinf(grid_clearance(GridMap(np.zeros((2, 2)), 1.0, (0, 0, 0)), pts)).all()
    with pytest.raises(ValueError, match="yaw 0.5"):
        grid_clearance(GridMap(grid, 1.0, (0.5, 0.5, 0.5)), pts)
    line = densify(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.35]]), step=0.1)
    assert np.allclose(line[[0, -1]], [[0, 0], [1, 0.35]])
    assert np.hypot(*np.diff(line, axis=0).T).max() <= 0.1 + 1e-9


@pytest.mark.parametrize("setup", ["AS", "FB_L"])
def test_cameras_free_a_ghost_in_the_saved_map_and_nothing_real(setup):
    from egm_py.mission import fusion_views

    cfg = MissionConfig(scenario="complex", setup=setup, low_band=None)
    w = World.from_file(str(scenario_path("complex")), setup=setup, seed=1)
    r, h = w.robot_size
    # The saved map: the true footprints in the robot's band, and a ghost of a person who
    # stood still at P1 while the map was built (0.2 m square).
    grid, res, origin = w.occupancy(resolution=0.05, band=(0.05, h))
    grid = np.array(grid)
    real = grid > 0
    ghost = np.zeros_like(real)
    col, row = int((5.3 - origin[0]) / res), int((5.0 - origin[1]) / res)
    ghost[row - 2 : row + 2, col - 2 : col + 2] = True
    assert not (ghost & real).any()
    cm = Costmap(grid + ghost, res, origin, Mission._costmap_config(r))
    # Views of P1 from 3.5-4.3 m, and views along walls and past desks.
    poses = [
        (1.8, 5.0, 0.0),
        (1.6, 4.2, 0.25),
        (5.3, 8.6, -1.5),
        (8.4, 5.0, math.pi),
        (1.0, 1.0, 0.0),
    ]
    freed = 0
    for pose in poses:
        w.teleport(pose)
        fusion = fusion_views((0.05, h + 0.05), cfg)
        for _ in range(3):
            w.step(0.0, 0.0, 0.1)
            fusion.add_odometry(w.time, w.odom_pose)
            fusion.feed(w.read_sensors())
        fusion.merge(w.time)
        if setup == "FB_L":
            assert fusion.full_view() is None  # no camera: nothing may free the map
            continue
        full = fusion.full_view()
        freed += cm.clear_static(full, w.true_pose, cfg.static_clear_from, cfg.static_clear_margin)
    costs = cm.costs()
    assert (costs[real] == 254).all(), "a true footprint was freed"
    if setup == "AS":
        assert freed == ghost.sum()
        assert (costs[ghost] < 254).all()
    else:
        assert (costs[ghost] == 254).all()


def test_a_walker_running_into_a_robot_moving_away_is_no_collision():
    """A contact is the robot's collision when it drove into the part; a person who walks
    into it while it stands, or while it moves away from them, struck it. Statics always
    count while the robot drives."""
    m = Mission(MissionConfig(scenario="simple"))
    m.cmd_log = [(0.0, 0.3, 0.0, 0.3, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0)]
    seg = Segment("navigation", 0, "home→P0", (1.0, 1.0))
    m._classify_contacts(
        seg,
        [
            Contact(0.5, "walker1", "person", "torso", 0.25),  # it drove into them
            Contact(0.6, "walker1", "person", "torso", -0.1),  # they caught up with it
            Contact(0.7, "desk", "desk", "top", -0.1),  # a static: the robot's doing
            Contact(1.5, "walker1", "person", "torso", 0.0),  # it stood
        ],
    )
    assert (seg.collisions, seg.struck) == (2, 2)
    assert [c.driving for c in seg.contacts] == [True, False, True, False]
    assert "moving away" in str(seg.contacts[1]) and "standing" in str(seg.contacts[3])
