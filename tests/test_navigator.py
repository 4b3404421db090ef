"""The Rust Navigator and FusionViews from Python: bad input raises, a tick drives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from egm_py import LaserScan
from egm_py.fusion import FusionViews
from egm_py.mission import Mission, MissionConfig, fusion_views
from egm_py.nav import Navigator
from egm_py.sim import World, scenario_path


def _lidar_reading(stamp: float, ranges) -> dict:
    scan = LaserScan(
        np.asarray(ranges, dtype=np.float32),
        -math.pi,
        2 * math.pi / len(ranges),
        range_min=0.05,
        range_max=10.0,
        stamp=stamp,
    )
    return {
        "type": "lidar",
        "sensor": "front",
        "stamp": stamp,
        "scan": scan,
        "mount": {"x": 0.0, "y": 0.0, "yaw": 0.0},
        "odom_pose": (0.0, 0.0, 0.0),
    }


def test_bad_configs_and_readings_raise():
    with pytest.raises(ValueError, match="camera_band"):
        FusionViews({"camera_band": [1.0, 0.5]})
    with pytest.raises(ValueError, match="unknown field"):
        FusionViews({"camera_rnage": 4.5})
    views = FusionViews()
    with pytest.raises(ValueError, match="stamp"):
        bad = _lidar_reading(0.0, [1.0] * 360)
        del bad["stamp"]
        views.feed([bad])
    with pytest.raises(ValueError, match="type"):
        views.feed([{**_lidar_reading(0.0, [1.0] * 360), "type": "sonar"}])
    grid = np.zeros((40, 40), dtype=np.float32)
    with pytest.raises(ValueError, match="unknown field `max_vel`"):
        Navigator(grid, 0.05, (0.0, 0.0, 0.0), {"dwa": {"max_vel": 1.0}})
    with pytest.raises(ValueError, match="replan_period"):
        Navigator(grid, 0.05, (0.0, 0.0, 0.0), {"replan_period": -1.0})
    nav = Navigator(grid, 0.05)
    with pytest.raises(ValueError, match="goal"):
        nav.set_goal(math.nan, 1.0)


def test_a_lidar_tick_drives_toward_the_goal():
    # A 4 x 4 m free room seen by one LiDAR that sees nothing within its 10 m.
    grid = np.zeros((80, 80), dtype=np.float32)
    nav = Navigator(grid, 0.05, (0.0, 0.0, 0.0), {"dwa": {"yaw_goal_tolerance": math.pi}})
    views = FusionViews()
    assert nav.step((1.0, 1.0, 0.0), (0.0, 0.0), views, 0.0)[2] == "idle"
    nav.set_goal(3.0, 1.0)
    views.feed([_lidar_reading(0.0, [math.inf] * 360)])
    full = views.merge(0.0)
    assert full.ranges.dtype == np.float32 and len(full.ranges) == 720 and views.has_lidar
    assert views.cameras() is None and views.low() is None and views.full_view() is None
    v, w, status = nav.step((1.0, 1.0, 0.0), (0.0, 0.0), views, 0.0)
    assert status == "moving" and v > 0.0
    assert nav.stats() == {"replans": 1, "recoveries": 0, "static_freed": 0}
    path = nav.path()
    assert path.shape[1] == 3 and np.allclose(path[-1, :2], (3.0, 1.0))
    assert set(nav.cpu()) == {"costmap", "planning", "control"}
    assert nav.costs().shape == (80, 80)


def test_the_mission_navigator_takes_the_bases_limits():
    w = World.from_file(str(scenario_path("simple")), setup="AS", seed=0)
    m = Mission(MissionConfig(scenario="simple"))
    grid, res, origin = w.occupancy(resolution=0.05)
    nav = m.make_navigator(w, grid, res, origin, clear_static=True)
    import json

    cfg = json.loads(nav.config_json())
    limits = w.robot_limits
    assert cfg["dwa"]["acc_lim_x"] == limits["max_acc_v"]
    assert cfg["dwa"]["acc_lim_theta"] == limits["max_acc_w"]
    assert cfg["static_clear_from"] == MissionConfig().static_clear_from
    # DWA keeps the costmap's inscribed radius from the raw scan (read on its own fine
    # grid): a wider margin would leave a path's end, planned on the costmap, out of reach.
    assert cfg["dwa"]["robot_radius"] == cfg["costmap"]["robot_radius"]
    assert cfg["dwa"]["scan_mask_resolution"] <= 0.01
    # The cameras' near field keeps what they saw for a few seconds.
    assert cfg["camera_clear_from"] > 1.0 and cfg["camera_memory"] > 0
    # The views of a real tick: all four with cameras.
    views = fusion_views((0.05, w.robot_size[1] + 0.05), m.cfg)
    w.step(0.0, 0.0, 0.1)
    views.add_odometry(w.time, w.odom_pose)
    views.feed(w.read_sensors())
    views.merge(w.time)
    assert views.has_lidar and views.has_camera
    cams, low, full_view = views.cameras(), views.low(), views.full_view()
    assert cams is not None and low is not None and full_view is not None
    # The full view is the camera scan, NaN outside the fans.
    inside = ~np.isnan(full_view.ranges)
    assert 0 < inside.sum() < len(inside)
    np.testing.assert_array_equal(full_view.ranges[inside], cams.ranges[inside])


def test_sense_is_the_tick_of_add_odometry_feed_and_merge():
    """`FusionViews.sense(world)` (the mission's one call per tick) gives every view the
    dict path gives (`add_odometry`, `feed(world.read_sensors())`, `merge`), on twin
    worlds driven alike; `World.step` returns the state the getters report."""
    path = str(scenario_path("complex"))
    a, b = World.from_file(path, "AS", 3), World.from_file(path, "AS", 3)
    band = (0.05, a.robot_size[1] + 0.05)
    cfg = MissionConfig(scenario="complex")
    va, vb = fusion_views(band, cfg), fusion_views(band, cfg)
    for k in range(12):
        sa, sb = a.step(0.3, 0.2 * math.sin(k), 0.1), b.step(0.3, 0.2 * math.sin(k), 0.1)
        assert sa == sb == (a.time, a.true_pose, a.odom_pose)
        assert sa.odom_pose == a.odom_pose and sa.time == pytest.approx(0.1 * (k + 1))
        full_a = va.sense(a)
        vb.add_odometry(b.time, b.odom_pose)
        vb.feed(b.read_sensors())
        full_b = vb.merge(b.time)
        np.testing.assert_array_equal(full_a.ranges, full_b.ranges)
        assert full_a.stamp == full_b.stamp
        for view in ("cameras", "low", "full_view"):
            ra, rb = getattr(va, view)(), getattr(vb, view)()
            assert ra is not None and rb is not None
            np.testing.assert_array_equal(ra.ranges, rb.ranges)
    assert np.isfinite(full_a.ranges).sum() > 100  # the views saw the office
    # AS: two LiDARs and four cameras.
    assert va.sensor_ids() == vb.sensor_ids() and len(va.sensor_ids()) == 6


def test_the_near_field_memory_follows_the_odometry():
    """`step(..., odom=)` keeps the cameras' near returns in the odometry frame: the points
    DWA checks move with the robot's odometry, not with a jump of its map estimate; without
    odometry nothing is kept; a bad odometry pose raises."""
    path = str(scenario_path("complex"))
    w = World.from_file(path, "AS", 0)
    m = Mission(MissionConfig(scenario="complex"))
    grid, res, origin = w.occupancy(resolution=0.05)
    # The mission keeps it only in phase 2 (steering by AMCL) with cameras alone: not in
    # phase 1 (the truth), not with a LiDAR (AS here).
    assert m.navigator_config(w, clear_static=True)["near_field"]["memory"] is None
    cam = Mission(MissionConfig(scenario="complex", setup="LRFB_C"))
    assert cam.navigator_config(w, clear_static=False)["near_field"]["memory"] is None
    cfg = cam.navigator_config(w, clear_static=True)
    assert cfg["near_field"]["memory"] == cam.cfg.near_field_memory == 60.0
    # ... and there the recoveries back up first (into the cameras' view), then clear.
    assert cfg["recovery"]["behaviors"] == ["back_up", "clear_costmap", "rotate"]
    for other in (m.navigator_config(w, True), cam.navigator_config(w, False)):
        assert "behaviors" not in other["recovery"]
    nav = Navigator(grid, res, origin, cfg)
    nav.set_goal(*w.waypoints[0])
    views = fusion_views((0.05, w.robot_size[1] + 0.05), m.cfg)
    for _ in range(3):
        state = w.step(0.0, 0.0, 0.1)
        views.sense(w)
        nav.step(state.true_pose, (0.0, 0.0), views, state.time, odom=state.odom_pose)
    pose, odom, now = state.true_pose, state.odom_pose, state.time
    pts = nav.near_field_points(pose, odom, math.inf)
    assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) > 0
    assert np.all(np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1]) <= 1.5 + 0.05)
    # The cells seen this tick are in the scan already.
    assert len(nav.near_field_points(pose, odom, now)) < len(pts)
    # A map estimate 0.3 m off moves the points by as much: they keep to the robot.
    moved = nav.near_field_points((pose[0] + 0.3, pose[1], pose[2]), odom, math.inf)
    np.testing.assert_allclose(moved, pts + [0.3, 0.0], atol=1e-9)
    with pytest.raises(ValueError, match="odom"):
        nav.step(pose, (0.0, 0.0), views, now + 0.1, odom=(math.nan, 0.0, 0.0))
    nav.step(pose, (0.0, 0.0), views, now + 0.2)
    assert len(nav.near_field_points(pose, odom, math.inf)) == 0
