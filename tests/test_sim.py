"""The simulated world from Python: loading, stepping, readings as numpy, ground truth,
contacts, determinism, errors, and the `egm world` top view."""

from __future__ import annotations

import numpy as np
import pytest
from egm_py import EgmFormatError, LaserScan
from egm_py.cli import main
from egm_py.geometry import GridMap
from egm_py.sim import SENSOR_SETUPS, Contact, World, scenario_path

SIMPLE = str(scenario_path("simple"))


def test_setups_are_the_papers():
    assert set(SENSOR_SETUPS) == {"AS", "FB_CL", "LRFB_C", "FB_L", "F_CL"}


def test_step_and_read_sensors_as_numpy():
    w = World.from_file(SIMPLE, setup="AS", seed=0)
    assert w.time == 0.0
    w.step(0.3, 0.0, 1.0)
    assert w.time == pytest.approx(1.0)
    readings = w.read_sensors()
    lidars = [r for r in readings if r["type"] == "lidar"]
    cams = [r for r in readings if r["type"] == "camera"]
    # 2 LiDARs at 15 Hz and 4 cameras at 10 Hz over one second: due at 0, 1/15, ..., 1
    # (the first fires at the end of the first physics step).
    assert len(lidars) == 2 * 16
    assert len(cams) == 4 * 11
    front = [r["stamp"] for r in lidars if r["sensor"] == "lidar_front"]
    assert np.median(np.diff(front)) == pytest.approx(1 / 15, abs=0.011)
    cam_front = [r["stamp"] for r in cams if r["sensor"] == "camera_front"]
    assert np.median(np.diff(cam_front)) == pytest.approx(0.1, abs=0.011)
    scan = lidars[0]["scan"]
    assert isinstance(scan, LaserScan) and scan.stamp == lidars[0]["stamp"]
    assert scan.ranges.dtype == np.float32 and scan.ranges.shape == (811,) and len(scan) == 811
    assert scan.angle_increment > 0 and scan.range_max == pytest.approx(25.0)
    assert np.isfinite(scan.ranges).sum() > 400
    assert {"x", "y", "z", "roll", "pitch", "yaw"} <= set(lidars[0]["mount"])
    pts = cams[0]["points"]
    assert pts.dtype == np.float32 and pts.ndim == 2 and pts.shape[1] == 3
    assert pts.shape[0] > 5000
    # Camera frame with x forward: every point is in front of the camera.
    assert (pts[:, 0] > 0).all()
    stamps = [r["stamp"] for r in readings]
    assert stamps == sorted(stamps) and 0 < stamps[0] and stamps[-1] <= 1.0 + 1e-9
    assert w.read_sensors() == []
    x, y, th = w.true_pose
    assert x > w.home[0] + 0.1  # it drove forward
    assert len(w.odom_pose) == 3


def test_same_seed_same_run():
    def run(seed):
        w = World.from_file(SIMPLE, setup="FB_L", seed=seed)
        for k in range(30):
            w.step(0.5, 0.2 * np.sin(k / 5), 0.1)
        return w.odom_pose, w.read_sensors()[-1]["scan"].ranges

    (o1, r1), (o2, r2), (o3, _) = run(3), run(3), run(4)
    assert o1 == o2
    assert np.array_equal(r1, r2, equal_nan=True)
    assert o1 != o3


def test_contact_with_a_wall_is_reported():
    w = World.from_file(SIMPLE, setup="none", seed=0)
    w.teleport((1.0, 1.0, np.pi))  # facing the west wall, 0.73 m away
    for _ in range(30):
        w.step(0.5, 0.0, 0.1)
    assert w.contacts, "drove into the wall"
    c = w.contacts[0]
    assert isinstance(c, Contact) and c.kind == "wall" and c.time > 0
    t, obj, kind, part, approach = c  # a record that unpacks like a tuple
    assert (t, obj, kind, part, approach) == (c.time, c.object, c.kind, c.part, c.approach)
    # Straight at the wall at 0.5 m/s (still accelerating at 0.8 m/s²).
    assert 0.3 < approach <= 0.5 + 1e-9
    assert w.true_pose[0] == pytest.approx(0.27, abs=0.03)


def test_occupancy_of_the_true_world():
    w = World.from_file(SIMPLE, setup="none", seed=0)
    m = w.occupancy(resolution=0.1)
    assert isinstance(m, GridMap)
    data, res, origin = m
    assert data.dtype == np.float32 and res == pytest.approx(0.1)
    col = int((w.home[0] - origin[0]) / res)
    row = int((w.home[1] - origin[1]) / res)
    assert data[row, col] == 0.0
    assert 0.02 < data.mean() < 0.5
    inflated = w.occupancy(resolution=0.1, inflation=0.3).grid
    assert inflated.shape == data.shape
    inflated, _, _ = w.occupancy(resolution=0.1, inflation=0.3)
    assert inflated.sum() > data.sum()
    with pytest.raises(ValueError, match="inflation"):
        w.occupancy(inflation=-1.0)


def test_clearance_is_the_distance_to_what_occupancy_rasterizes():
    w = World.from_file(SIMPLE, setup="none", seed=0)
    data, res, origin = w.occupancy(resolution=0.05)
    rows, cols = np.mgrid[0 : data.shape[0] : 7, 0 : data.shape[1] : 7]
    pts = np.column_stack(
        [origin[0] + (cols.ravel() + 0.5) * res, origin[1] + (rows.ravel() + 0.5) * res]
    )
    d = w.clearance(pts)
    occupied = data[rows.ravel(), cols.ravel()] == 1.0
    # occupancy marks the cells whose centre lies within half a cell of a footprint.
    assert occupied.any() and (~occupied).any()
    assert (d[occupied] <= res / 2 + 1e-9).all() and (d[~occupied] > res / 2).all()
    assert w.clearance(np.array([w.home[:2]]))[0] > 0.5
    with pytest.raises(ValueError, match="point"):
        w.clearance(np.array([[np.nan, 1.0]]))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        w.clearance(np.zeros((3, 3)))


def test_occupancy_in_a_height_band_sees_what_a_lidar_plane_cuts():
    w = World.from_file(str(scenario_path("complex")), setup="none", seed=0)
    body, res, origin = w.occupancy(resolution=0.05)
    lidar, _, _ = w.occupancy(resolution=0.05, band=(0.2, 0.2))
    # The aisle desk's middle: its top blocks the robot's body, the LiDAR plane passes below.
    row, col = int((5.0 - origin[1]) / res), int((6.6 - origin[0]) / res)
    assert body[row, col] == 1.0 and lidar[row, col] == 0.0
    assert lidar.sum() < body.sum()
    with pytest.raises(ValueError, match="band"):
        w.occupancy(band=(0.5, 0.2))


def test_bad_files_raise_value_errors_naming_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nsize = [5.0, 5.0]\nhome = [1.0, 1.0, 0.0]\nwaypoints = [[3.0, 3.0]]\n'
        '[[objects]]\ntype = "tabel"\npose = [2.0, 2.0, 0.0]\n'
    )
    with pytest.raises(EgmFormatError, match=r"bad\.toml: objects\[0\]\.type: unknown object"):
        World.from_file(str(bad))
    assert issubclass(EgmFormatError, ValueError)
    with pytest.raises(ValueError, match="setup"):
        World.from_file(SIMPLE, setup="XYZ")
    with pytest.raises(OSError):
        World.from_file(str(tmp_path / "missing.toml"))
    w = World.from_file(SIMPLE, setup="none")
    with pytest.raises(ValueError, match="dt"):
        w.step(0.1, 0.0, -1.0)


@pytest.mark.parametrize("name", ["simple", "moderate", "complex"])
def test_egm_world_writes_a_png(tmp_path, name):
    out = tmp_path / f"{name}.png"
    assert main(["world", name, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 20_000


def test_egm_world_reports_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\n')
    assert main(["world", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    assert "missing field" in capsys.readouterr().err
