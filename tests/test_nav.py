"""The navigation face: AMCL, costmap, global planning and DWA from Python, with bad input."""

import math

import numpy as np
import pytest
from egm_py import LaserScan, nav
from egm_py.geometry import Pose2

RES = 0.05


def room(w=8.0, h=6.0, boxes=((3.5, 2.0, 4.5, 3.0),)):
    """A free room with 0.1 m walls and boxes (x0, y0, x1, y1); row 0 at the bottom."""
    nc, nr = round(w / RES), round(h / RES)
    xs = (np.arange(nc) + 0.5) * RES
    ys = (np.arange(nr) + 0.5) * RES
    x, y = np.meshgrid(xs, ys)
    occ = (x < 0.1) | (y < 0.1) | (x > w - 0.1) | (y > h - 0.1)
    for x0, y0, x1, y1 in boxes:
        occ |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return occ.astype(np.float32)


def cast(grid, pose, beams=180, range_max=8.0):
    """A 360° scan from `pose` by marching rays through the grid."""
    x0, y0, th = pose
    angles = th - math.pi + np.arange(beams) * 2 * math.pi / beams
    ranges = np.full(beams, np.inf, dtype=np.float32)
    ts = np.arange(0.0, range_max, RES / 4)
    for i, a in enumerate(angles):
        cols = ((x0 + ts * math.cos(a)) / RES).astype(int)
        rows = ((y0 + ts * math.sin(a)) / RES).astype(int)
        inside = (cols >= 0) & (rows >= 0) & (cols < grid.shape[1]) & (rows < grid.shape[0])
        hits = np.nonzero(
            ~inside
            | (grid[rows.clip(0, grid.shape[0] - 1), cols.clip(0, grid.shape[1] - 1)] >= 0.65)
        )[0]
        if hits.size and inside[hits[0]]:
            ranges[i] = ts[hits[0]]
    return LaserScan(ranges, -math.pi, 2 * math.pi / beams, range_max=range_max)


def test_amcl_tracks_a_short_drive():
    grid = room()
    amcl = nav.Amcl(grid, RES, max_particles=800, seed=1, config={"odom_alpha1": 0.05})
    start = (1.5, 1.5, 0.0)
    amcl.set_initial_pose((1.8, 1.3, 0.15), np.diag([0.1, 0.1, 0.05]))
    assert len(amcl) == 800
    assert amcl.particles().shape == (800, 3)
    assert abs(amcl.weights().sum() - 1.0) < 1e-9
    updates = 0
    for k in range(40):
        truth = (start[0] + 0.05 * k, start[1], 0.0)
        updates += amcl.update((0.05 * k, 0.0, 0.0), cast(grid, truth))
    assert 5 <= updates <= 12, "updates every update_min_d (0.2 m)"
    pose, cov = amcl.estimate()
    assert math.hypot(pose[0] - truth[0], pose[1] - truth[1]) < 0.15
    assert cov.shape == (3, 3)
    assert amcl.overlap_ratio(truth) > 0.8
    assert amcl.overlap_ratio((6.0, 5.0, 0.0)) == 0.0
    assert len(amcl.mean_pose()) == 3
    assert amcl.config()["odom_alpha1"] == 0.05
    assert amcl.overlap_ratio(Pose2(*truth)) == amcl.overlap_ratio(truth)
    # The free function counts the same for any cloud (AMCL's own code).
    assert nav.overlap_ratio(amcl.particles(), truth, 0.5) == amcl.overlap_ratio(truth, 0.5)


def test_global_localization_spreads_particles():
    amcl = nav.Amcl(room(), RES, max_particles=2000, seed=2)
    amcl.global_localization()
    p = amcl.particles()
    assert p[:, 0].min() < 2.0 and p[:, 0].max() > 6.0
    assert p[:, 1].min() < 1.5 and p[:, 1].max() > 4.5


def test_plan_and_dwa_step():
    cm = nav.Costmap(room(), RES)
    assert cm.shape == (120, 160)
    view = cm.map()
    assert view.resolution == RES and view.origin == (0.0, 0.0, 0.0)
    costs = cm.costs()
    assert np.array_equal(view.grid, costs)
    assert costs.dtype == np.uint8 and costs.max() == 254
    a = nav.plan(cm, (1.0, 1.0, 0.0), (6.5, 4.5, 1.57))
    d = nav.plan(cm, (1.0, 1.0, 0.0), (6.5, 4.5, 1.57), algorithm="dijkstra")
    assert a.shape[1] == 3 and tuple(a[-1]) == (6.5, 4.5, 1.57)
    for x, y, _ in a:
        assert cm.cost_at(x, y) < 253
    assert not nav.path_blocked(cm, a)
    assert (
        abs(
            np.linalg.norm(np.diff(a[:, :2], axis=0), axis=1).sum()
            - np.linalg.norm(np.diff(d[:, :2], axis=0), axis=1).sum()
        )
        < 0.2
    )
    cm.mark_points(a[len(a) // 2 : len(a) // 2 + 1, :2].copy())
    assert nav.path_blocked(cm, a)
    cm.clear_obstacles()
    dwa = nav.Dwa()
    v, w, status = dwa.step(cm, (1.0, 1.0, 0.0), (0.0, 0.0), a)
    assert status == "moving" and 0.0 <= v <= 0.13 and abs(w) <= 0.17
    cm.update_scan(cast(room(), (1.0, 1.0, 0.0)), Pose2(1.0, 1.0, 0.0))
    v, w, status = dwa.step(cm, (6.5, 4.5, 1.57), (0.0, 0.0), a, np.zeros((0, 2)))
    assert status == "goal_reached" and v == 0.0 and w == 0.0


def test_bad_inputs_raise_value_error():
    grid = room()
    with pytest.raises(ValueError, match="max_particles"):
        nav.Amcl(grid, RES, max_particles=-5)
    with pytest.raises(ValueError, match="min_particles"):
        nav.Amcl(grid, RES, min_particles=0)
    with pytest.raises(ValueError, match="max_particles"):
        nav.Amcl(grid, RES, config={"min_particles": 500, "max_particles": 100})
    with pytest.raises(ValueError, match="no_such_field"):
        nav.Amcl(grid, RES, config={"no_such_field": 1})
    with pytest.raises(ValueError, match="resolution"):
        nav.Amcl(grid, -0.05)
    amcl = nav.Amcl(grid, RES, max_particles=100)
    with pytest.raises(ValueError, match="pose"):
        amcl.set_initial_pose((math.nan, 1.0, 0.0))
    with pytest.raises(ValueError, match="cov"):
        amcl.set_initial_pose((1.0, 1.0, 0.0), np.eye(2))
    scan = cast(grid, (1.0, 1.0, 0.0), beams=36)
    with pytest.raises(ValueError, match="odom"):
        amcl.update((math.nan, 0.0, 0.0), scan)
    with pytest.raises(ValueError, match="mount"):
        amcl.update((0.0, 0.0, 0.0), scan, mount=(0.0, math.inf, 0.0))
    with pytest.raises(TypeError, match="Pose2"):
        amcl.update((0.0, 0.0), scan)
    with pytest.raises(ValueError, match="config"):
        nav.Amcl(grid, RES, config='{"odom_alpha1": 0.05}')  # a JSON string is no dict
    with pytest.raises(ValueError, match="true_pose"):
        amcl.overlap_ratio((math.inf, 0.0, 0.0))
    cm = nav.Costmap(grid, RES)
    with pytest.raises(ValueError, match="goal.*outside"):
        nav.plan(cm, (1.0, 1.0, 0.0), (50.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="start.*lethal"):
        nav.plan(cm, (4.0, 2.5, 0.0), (1.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="start"):
        nav.plan(cm, (math.nan, 1.0, 0.0), (1.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="algorithm"):
        nav.plan(cm, (1.0, 1.0, 0.0), (2.0, 1.0, 0.0), algorithm="bfs")
    with pytest.raises(ValueError, match="inflation_radius"):
        nav.Costmap(grid, RES, config={"inflation_radius": 0.1})
    dwa = nav.Dwa()
    path = np.array([[2.0, 1.0, 0.0]])
    with pytest.raises(ValueError, match="pose"):
        dwa.step(cm, (math.nan, 1.0, 0.0), (0.0, 0.0), path)
    with pytest.raises(ValueError, match="path"):
        dwa.step(cm, (1.0, 1.0, 0.0), (0.0, 0.0), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="vx_samples"):
        nav.Dwa(config={"vx_samples": -1})


def test_same_seed_same_particles():
    grid = room()
    scan = cast(grid, (2.0, 2.0, 0.0))

    def run(seed):
        a = nav.Amcl(grid, RES, max_particles=300, seed=seed)
        a.set_initial_pose((2.0, 2.0, 0.0))
        a.update((0.0, 0.0, 0.0), scan)
        a.update(Pose2(0.3, 0.0, 0.0), scan)
        return a.particles()

    assert np.array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_recovery_runs_its_behaviours_in_order():
    cm = nav.Costmap(room(), RES)
    rec = nav.Recovery(config={"no_trajectory_patience": 0.5})
    pose = (1.0, 1.0, 0.0)
    kinds = []
    t = 0.0
    while len(kinds) < 40:
        kind, v, w, behavior = rec.update(t, pose, "no_valid_trajectory", cm)
        kinds.append((kind, behavior))
        if kind == "command" and behavior == "rotate":
            pose = (pose[0], pose[1], pose[2] + w * 0.5)
        if kind == "command" and behavior == "back_up":
            assert v < 0.0
            pose = (pose[0] + v * 0.5, pose[1], pose[2])
        if kind == "exhausted":
            break
        t += 0.5
    assert kinds[-1] == ("exhausted", None)
    assert rec.history == ["clear_costmap", "rotate", "back_up"]
    with pytest.raises(ValueError, match="status"):
        rec.update(t, pose, "lost", cm)


def test_dwa_exposes_its_trajectory():
    cm = nav.Costmap(room(), RES)
    path = nav.plan(cm, (1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
    dwa = nav.Dwa(config={"sim_time": 1.0})
    v, w, status = dwa.step(cm, (1.0, 1.0, 0.0), (0.3, 0.0), path)
    traj = dwa.last_trajectory()
    assert status == "moving" and traj.shape[1] == 3 and len(traj) > 3
    assert traj[-1, 0] > 1.2, "the chosen trajectory heads along the path"


def test_plan_to_an_occupied_goal_stops_at_its_edge():
    """A goal inside an obstacle (a person standing on the waypoint) fails by default; with
    `goal_tolerance` the path ends at a free cell near the obstacle, facing the goal."""
    cm = nav.Costmap(room(), RES)
    start, goal = (1.0, 2.5, 0.0), (4.0, 2.5, 0.0)  # the goal is in the box 3.5..4.5
    with pytest.raises(ValueError, match="goal.*inscribed|goal.*lethal"):
        nav.plan(cm, start, goal)
    path = nav.plan(cm, start, goal, goal_tolerance=1.5)
    end = path[-1]
    assert 3.0 < end[0] < 3.5, end  # west of the box, beyond its inscribed ring
    assert math.dist(end[:2], goal[:2]) <= 1.5
    assert abs(end[2] - math.atan2(goal[1] - end[1], goal[0] - end[0])) < 1e-9
    assert not nav.path_blocked(cm, path)
    with pytest.raises(ValueError, match="goal_tolerance"):
        nav.plan(cm, start, goal, goal_tolerance=-1.0)


def test_amcl_update_takes_the_lasers_mount():
    """`mount` sets the laser's pose in base_link for this and later updates: a scan taken
    0.3 m ahead of base_link, read as such, puts the robot 0.3 m behind the scan's origin."""
    grid = room()
    truth = (2.0, 2.5, 0.0)
    laser_at = (truth[0] + 0.3, truth[1], 0.0)
    scan = cast(grid, laser_at)
    est = {}
    for mount in (None, (0.3, 0.0, 0.0)):
        amcl = nav.Amcl(grid, RES, max_particles=500, seed=4, config={"update_min_d": 0.0})
        amcl.set_initial_pose(truth, np.diag([0.05, 0.05, 0.01]))
        for k in range(6):
            amcl.update((0.01 * k, 0.0, 0.0), scan, mount=mount if k == 0 else None)
        est[mount] = amcl.estimate()[0]
    assert amcl.config()["laser_pose"]["x"] == 0.3  # kept for the later updates
    assert abs(est[(0.3, 0.0, 0.0)][0] - truth[0]) < 0.1
    assert abs(est[None][0] - laser_at[0]) < 0.1  # without the mount: the laser's place


def test_pose2_interpolates_along_the_shorter_turn():
    a, b = Pose2(0.0, 2.0, 3.0), (4.0, -2.0, -3.0)  # 0.28 rad apart across ±π
    assert a.interpolate(b, 0.0).to_tuple() == a.to_tuple()
    x, y, th = a.interpolate(b, 0.5)
    assert (x, y) == pytest.approx((2.0, 0.0)) and abs(th) == pytest.approx(math.pi)
    x, y, th = a.interpolate(b, 0.25)
    assert (x, y, th) == pytest.approx((1.0, 1.0, 3.0 + 0.25 * (2 * math.pi - 6.0)))
    with pytest.raises(TypeError, match="Pose2"):
        a.interpolate((1.0, 2.0), 0.5)
