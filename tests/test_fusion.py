"""Python face of the fusion layer: projection, filters, merger, and bad input."""

import math

import numpy as np
import pytest
from egm_py.fusion import LaserScan, ScanMerger, filter_scan, project_cloud
from egm_py.geometry import Pose2

INC = math.pi / 360


def wall_cloud(d=2.0, n=2000, z=0.5):
    """Points on a wall x = d in front of a level sensor at the origin."""
    y = np.linspace(-1.0, 1.0, n)
    return np.stack([np.full(n, d), y, np.full(n, z)], axis=1)


def test_project_cloud_wall_distance_and_dtypes():
    for dtype in (np.float32, np.float64):
        out = project_cloud(wall_cloud().astype(dtype), (0.0, 0.0, 0.0))
        r = out.ranges
        assert r.dtype == np.float32 and r.shape == (720,) and len(out) == 720
        a = out.angles()
        assert a[1] - a[0] == pytest.approx(out.angle_increment)
        hit = np.isfinite(r)
        assert hit.sum() > 50
        # The nearest point in each bin is near the bin's bearing on the wall.
        assert np.allclose(r[hit], 2.0 / np.cos(a[hit]), atol=0.02)


def test_project_cloud_height_band_and_mount():
    pts = np.array([[2.0, 0.0, -0.49], [3.0, 0.0, -0.3]], dtype=np.float32)
    # Sensor 0.5 m up: the first point is the floor (z = 0.01), the second at z = 0.2.
    out = project_cloud(pts, {"z": 0.5}, {"min_height": 0.05, "max_height": 1.0})
    finite = out.ranges[np.isfinite(out.ranges)]
    assert finite.tolist() == [pytest.approx(3.0)]
    # Non-contiguous input is accepted (copied).
    big = np.zeros((2, 6), dtype=np.float64)
    big[:, ::2] = pts
    out2 = project_cloud(big[:, ::2], {"z": 0.5}, {"min_height": 0.05, "max_height": 1.0})
    np.testing.assert_array_equal(out.ranges, out2.ranges)


@pytest.mark.parametrize(
    "points",
    [np.zeros((10, 2)), np.zeros(30), np.zeros((2, 3, 3)), [[1.0, 2.0]]],
)
def test_mismatched_point_shapes_are_value_errors(points):
    with pytest.raises(ValueError, match="points"):
        project_cloud(points, (0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    "mount, field",
    [
        ((math.nan, 0.0, 0.0), "mount.x"),
        ((0.0, 0.0, 0.0, 0.0, math.inf, 0.0), "mount.pitch"),
        ({"yaw": math.nan}, "mount.yaw"),
    ],
)
def test_non_finite_mount_is_a_value_error(mount, field):
    with pytest.raises(ValueError, match=field):
        project_cloud(wall_cloud(), mount)
    m = ScanMerger()
    with pytest.raises(ValueError, match=field):
        m.add_laser_sensor("l", mount)


def test_bad_mount_shape():
    with pytest.raises(ValueError, match="mount"):
        project_cloud(wall_cloud(), (1.0, 2.0))
    with pytest.raises(ValueError, match="mount"):
        project_cloud(wall_cloud(), {"height": 1.0})


@pytest.mark.parametrize(
    "config, field",
    [
        ({"angle_min": 1.0, "angle_max": 1.0}, "angle_max"),
        ({"angle_min": 1.0, "angle_max": -1.0}, "angle_max"),
        ({"angle_increment": 0.0}, "angle_increment"),
        ({"angle_increment": -0.01}, "angle_increment"),
        ({"min_height": 1.0, "max_height": 0.5}, "max_height"),
        ({"angel_min": 0.0}, "angel_min"),
        ({"range_max": math.inf}, "finite"),
    ],
)
def test_bad_projection_config(config, field):
    with pytest.raises(ValueError, match=field):
        project_cloud(wall_cloud(), (0.0, 0.0, 0.0), config)


def test_bad_merger_config_and_scan_header():
    with pytest.raises(ValueError, match="angle_increment"):
        ScanMerger({"angle_increment": 0.0})
    m = ScanMerger()
    m.add_laser_sensor("l", (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="sensor id"):
        m.add_scan("nope", LaserScan(np.ones(10, np.float32), -1.0, 0.1))
    with pytest.raises(ValueError, match="ranges"):
        LaserScan(np.ones((10, 2), np.float32), -1.0, 0.1)
    with pytest.raises(ValueError, match="add_scan"):
        m.add_cloud("l", wall_cloud(), 0.0)
    with pytest.raises(ValueError, match="already registered"):
        m.add_laser_sensor("l", (0.0, 0.0, 0.0))
    # A zero increment in a scan's header is garbage data for the merger, not an
    # exception; every other consumer raises.
    bad = LaserScan(np.ones(10, np.float32), -1.0, 0.0)
    verdict = m.add_scan("l", bad)
    assert verdict.startswith("garbage") and "angle_increment" in verdict
    with pytest.raises(ValueError, match="angle_increment"):
        bad.validate()


def test_basic_merge_two_lidars_and_a_camera():
    m = ScanMerger({"angle_increment": INC})
    m.add_laser_sensor("front", (0.2, 0.0, 0.0), filters=[{"type": "range_clip"}])
    m.add_laser_sensor("rear", (-0.2, 0.0, math.pi))
    m.add_cloud_sensor("cam", (0.0, 0.0, 1.0, 0.0, 0.0, 0.0), {"max_height": 1.8})
    n = 541
    ranges = np.full(n, 3.0, dtype=np.float32)
    amin, ainc = -0.75 * math.pi, 1.5 * math.pi / (n - 1)
    assert m.add_scan("front", LaserScan(ranges, amin, ainc, 0.05, 25.0, 1.0)) == "accepted"
    assert m.add_scan("rear", LaserScan(ranges, amin, ainc, 0.05, 25.0, 1.0)) == "accepted"
    # A wall 1.5 m ahead, seen by the camera 1 m up (points 0.5 m below it).
    assert m.add_cloud("cam", wall_cloud(1.5, z=-0.5), 0.98) == "accepted"
    merged = m.merge(1.0)
    assert isinstance(merged, LaserScan) and merged.stamp == 1.0
    angle_min, inc, out = merged.angle_min, merged.angle_increment, merged.ranges
    assert out.dtype == np.float32 and out.shape == (720,) == (m.beams,)
    assert angle_min == pytest.approx(-math.pi) and inc == pytest.approx(INC)
    assert m.last_stamp == 1.0
    assert np.isfinite(out).all()
    ahead = out[360]
    assert ahead == pytest.approx(1.5, abs=1e-3)  # the camera's wall beats the LiDAR's 3.2 m
    st = {s["id"]: s for s in m.status()}
    assert all(s["state"] == "ok" and s["used"] for s in st.values())
    assert m.sensor_ids() == ["front", "rear", "cam"]


def test_dead_sensor_is_reported_and_recovers():
    m = ScanMerger()
    m.add_laser_sensor("a", (0.0, 0.0, 0.0), timeout=0.3)
    m.add_laser_sensor("b", (0.0, 0.0, math.pi), timeout=0.3)
    r = np.full(400, 2.0, dtype=np.float32)
    for k in range(20):
        t = k * 0.1
        m.add_scan("a", LaserScan(r, -1.5, 0.0075, 0.05, 20.0, t))
        if not 0.5 <= t < 1.5:
            m.add_scan("b", LaserScan(r, -1.5, 0.0075, 0.05, 20.0, t))
        out = m.merge(t).ranges
        assert np.isfinite(out).sum() >= 340  # a alone (3 rad of 2π) still publishes
        st = {s["id"]: s for s in m.status()}
        if 0.9 <= t < 1.5:
            assert st["b"]["state"] == "stale" and st["b"]["age"] > 0.3
            assert not st["b"]["used"]
        if t >= 1.5:
            assert st["b"]["state"] == "ok"
    nan = np.full(400, np.nan, dtype=np.float32)
    assert (
        m.add_scan("b", LaserScan(nan, -1.5, 0.0075, 0.05, 20.0, 2.0))
        == "garbage: all readings NaN"
    )
    m.merge(2.0)
    st = {s["id"]: s for s in m.status()}
    assert st["b"]["state"] == "garbage" and st["b"]["reason_kind"] == "all_nan"


def test_motion_compensation_with_odometry():
    m = ScanMerger()
    m.add_laser_sensor("a", (0.0, 0.0, 0.0))
    m.add_laser_sensor("b", (0.0, 0.0, 0.0))
    ranges = np.full(720, np.inf, dtype=np.float32)
    ranges[360] = 3.0
    m.add_scan("a", LaserScan(ranges, -math.pi, INC, 0.05, 20.0, 0.0))
    m.add_scan("b", LaserScan(np.full(720, np.inf, np.float32), -math.pi, INC, 0.05, 20.0, 0.5))
    for t in (0.0, 0.25, 0.5):
        m.add_odometry(t, Pose2(2.0 * t, 0.0, 0.0))  # 2 m/s forward
    out = m.merge(0.5).ranges
    assert out[360] == pytest.approx(2.0, abs=1e-4)
    with pytest.raises(ValueError, match="odometry"):
        m.add_odometry(0.1, (0.0, 0.0, 0.0))


def test_filter_scan_and_bad_filters():
    r = np.array([2.0, 2.0, 0.5, 2.0, 2.0, 4.0, 4.0], dtype=np.float32)
    scan = LaserScan(r, -0.1, 0.01, 0.05, 20.0, stamp=3.0)
    out = filter_scan(scan, [{"type": "median", "half_window": 1}])
    assert out.ranges.tolist() == [2.0, 2.0, 2.0, 2.0, 2.0, 4.0, 4.0]
    assert (out.angle_min, out.stamp) == (scan.angle_min, 3.0)
    assert scan.ranges.tolist() == r.tolist()  # the input is left alone
    with pytest.raises(ValueError, match="filters"):
        filter_scan(scan, [{"type": "blur"}])
    with pytest.raises(ValueError, match="half_window"):
        filter_scan(scan, [{"type": "spatial_average", "half_window": 0}])
    with pytest.raises(ValueError, match="angle_increment"):
        filter_scan(LaserScan(r, -0.1, 0.0), [])
