"""Recording a run (recording.npz), `egm view` (rerun .rrd and static PNGs), KITTI files."""

from __future__ import annotations

import re

import egm_py
import numpy as np
import pytest
from egm_py import LaserScan
from egm_py.cli import main
from egm_py.recording import Recorder, Recording, decode_grid, encode_grid, phase_offsets
from egm_py.view import map_quad, map_texture
from synthetic_run import MAPPING, NAVIGATION


def test_recording_round_trips_ticks_particles_and_maps(run_dir):
    log, truth = egm_py.synthetic_drive(0)
    rec = Recording.load(run_dir)
    assert list(rec.phases) == ["mapping", "navigation"]
    assert rec.meta["robot_radius"] == 0.3 and rec.meta["scenario"] == "synthetic"
    m, n = rec["mapping"], rec["navigation"]
    assert (len(m), len(n)) == (MAPPING, NAVIGATION)
    assert np.allclose(m.truth, truth[:MAPPING, 1:])
    assert np.allclose(n.odom, log.odom[MAPPING : MAPPING + NAVIGATION])
    # Ranges are kept exactly (float32), +inf and NaN included.
    assert m.ranges.dtype == np.float32
    assert np.array_equal(m.ranges[7], log.scan(7).ranges, equal_nan=True)
    assert np.isclose(n.scan_angles[0, 1], log.scan(MAPPING).angle_increment)
    # The navigation clock starts again at 0; on the common clock it follows mapping.
    assert n.t[0] == 0.0
    off = phase_offsets(rec)
    assert off["mapping"] == 0.0 and np.isclose(off["navigation"], m.t[-1] + 0.1)
    # A map every 5 s per phase (the first at the phase's first tick), a particle
    # snapshot every 10 ticks.
    assert list(m.map_t) == [0.0, 5.0, 10.0, 15.0, 20.0, 25.0]
    assert len(m.particle_t) == MAPPING // 10
    assert m.particles(0).shape == (8, 4)
    assert np.isclose(m.particles(3)[:, 3].sum(), 1.0, atol=1e-5)
    last = m.map()
    assert last.grid.dtype == np.float32 and last.resolution == 0.05
    assert (last.grid == -1).any() and (last.grid > 0.5).any() and (last.grid == 0).any()
    # The map grows while the robot explores.
    assert m.map(0).grid.size <= last.grid.size
    # Scan points placed with the estimate lie on the map's occupied cells, mostly.
    pts = m.scan_points(len(m) - 1)
    col = ((pts[:, 0] - last.origin[0]) / last.resolution).astype(int)
    row = ((pts[:, 1] - last.origin[1]) / last.resolution).astype(int)
    inside = (col >= 0) & (row >= 0) & (col < last.grid.shape[1]) & (row < last.grid.shape[0])
    near = [
        last.grid[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2].max()
        for r, c in zip(row[inside], col[inside], strict=True)
    ]
    assert np.mean(np.asarray(near) > 0.5) > 0.8


def test_grid_encoding_keeps_unknown_and_percent():
    g = np.array([[-1.0, 0.0, 0.254], [1.0, 0.5, np.nan]], dtype=np.float32)
    cells = encode_grid(g)
    assert cells.tolist() == [[255, 0, 25], [100, 50, 255]]
    back = decode_grid(cells)
    assert back[0, 0] == -1 and back[1, 2] == -1 and np.isclose(back[1, 1], 0.5)


def test_recorder_rejects_bad_input_naming_the_field():
    rec = Recorder()
    scan = LaserScan(np.ones(10, np.float32), -1.0, 0.1)
    with pytest.raises(ValueError, match="phase = 'mappin'"):
        rec.tick("mappin", 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), scan)
    with pytest.raises(ValueError, match="estimate"):
        rec.tick("mapping", 0.0, (0, 0, 0), (0, float("nan"), 0), (0, 0, 0), scan)
    rec.tick("mapping", 1.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), scan)
    with pytest.raises(ValueError, match="runs backwards"):
        rec.tick("mapping", 0.5, (0, 0, 0), (0, 0, 0), (0, 0, 0), scan)
    with pytest.raises(ValueError, match="12 beams"):
        rec.tick("mapping", 2.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), LaserScan(np.ones(12), -1, 0.1))
    with pytest.raises(ValueError, match="expected a LaserScan"):
        rec.tick("mapping", 3.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), (-1, 0.1, np.ones(10)))
    with pytest.raises(ValueError, match=r"particles shape \(5, 3\)"):
        rec.particles("mapping", 1.0, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="resolution"):
        rec.map("mapping", 1.0, np.zeros((4, 4)), 0.0, (0, 0, 0))
    with pytest.raises(ValueError, match="meta"):
        rec.meta(bad=object())


def test_recording_load_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="recording.npz"):
        Recording.load(tmp_path)
    bad = tmp_path / "recording.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a recording"):
        Recording.load(tmp_path)


def test_recorder_copies_the_callers_buffers(tmp_path):
    rec = Recorder()
    r = np.full(4, 2.0, np.float32)
    rec.tick("mapping", 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), LaserScan(r, 0.0, 0.1))
    r[:] = 9.0  # the caller reuses its buffer: the scan holds its own copy
    back = Recording.load(rec.save(tmp_path / "x.npz"))
    assert back["mapping"].ranges[0].tolist() == [2.0] * 4


def test_map_texture_and_quad_place_row_zero_at_the_origin():
    cells = np.array([[0, 100], [255, 50]], dtype=np.uint8)
    img = map_texture(cells)
    assert img.shape == (2, 2, 3)
    assert img[0, 0].tolist() == [255, 255, 255]  # free
    assert img[0, 1].tolist() == [0, 0, 0]  # occupied
    assert img[1, 0].tolist() != img[1, 1].tolist()  # unknown is not 50% grey
    corners, uv = map_quad((20, 40), 0.05, (1.0, -2.0, np.pi / 2))
    # Corner 0 (texture v = 0: image row 0 = map row 0) is the origin; corner 2 is the far
    # corner, rotated by the origin's yaw: 2 m along x of the map = +y of the world.
    assert np.allclose(corners[0], [1.0, -2.0, 0]) and uv[0].tolist() == [0, 0]
    assert np.allclose(corners[1], [1.0, 0.0, 0])
    assert np.allclose(corners[2], [0.0, 0.0, 0]) and uv[2].tolist() == [1, 1]


def _rrd_rows(path) -> dict[str, int]:
    """Rows per entity path, read back with rerun's own reader."""
    from rerun.chunk import RrdReader

    rows: dict[str, int] = {}
    for line in RrdReader(path).store().summary().splitlines():
        m = re.match(r"(\S+)\s+rows=(\d+)", line)
        if m:
            rows[m.group(1)] = rows.get(m.group(1), 0) + int(m.group(2))
    return rows


def test_view_writes_a_rerun_recording_that_loads_back(run_dir, tmp_path):
    pytest.importorskip("rerun", reason="egm view's .rrd needs the optional rerun-sdk")
    out = tmp_path / "run.rrd"
    assert main(["view", str(run_dir), "--out", str(out)]) == 0
    rows = _rrd_rows(out)
    rec = Recording.load(run_dir)
    for name, ph in rec.phases.items():
        root = f"/world/{name}"
        assert rows[f"{root}/scan"] == len(ph)
        assert rows[f"{root}/robot"] == len(ph)
        assert rows[f"{root}/map"] == len(ph.map_t)
        assert rows[f"{root}/particles"] == len(ph.particle_t)
        # Trajectories once a second of sim time, and at the last tick.
        assert 0.9 * len(ph) / 10 <= rows[f"{root}/truth"] <= len(ph) / 10 + 2
        assert rows[f"{root}/estimate"] == rows[f"{root}/truth"]
        assert rows[f"/error/position/{name}"] == rows[f"/error/heading/{name}"] == len(ph)
    from rerun.chunk import RrdReader

    schema = RrdReader(out).store().schema()
    assert "/world/mapping/map" in schema.entity_paths()
    # KITTI and TUM trajectories beside it.
    kitti = egm_py.read_kitti(str(tmp_path / "view" / "navigation_truth.kitti"))
    assert np.allclose(kitti, rec["navigation"].truth, atol=1e-6)


def test_view_static_writes_figures(run_dir, tmp_path):
    out = tmp_path / "figs"
    assert main(["view", str(run_dir), "--static", "--out", str(out)]) == 0
    for f in ("mapping_map.png", "navigation_map.png", "error.png", "particles.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    assert (out / "mapping_estimate.tum").read_text().count("\n") == MAPPING


def test_view_falls_back_to_figures_without_rerun(run_dir, tmp_path, monkeypatch, capsys):
    import egm_py.view

    monkeypatch.setattr(egm_py.view, "have_rerun", lambda: False)
    copy = tmp_path / "run"
    copy.mkdir()
    (copy / "recording.npz").write_bytes((run_dir / "recording.npz").read_bytes())
    assert main(["view", str(copy)]) == 0
    assert "rerun-sdk is not installed" in capsys.readouterr().err
    assert (copy / "view" / "error.png").exists() and not (copy / "run.rrd").exists()


def test_view_without_a_recording_is_a_clear_error(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert "recording.npz" in capsys.readouterr().err


def test_kitti_round_trip_and_errors(tmp_path):
    poses = np.array([[0.0, 1.0, 2.0, 0.5], [0.1, -1.0, 3.5, -3.0], [0.2, 0.0, 0.0, 3.1]])
    path = tmp_path / "t.kitti"
    egm_py.write_kitti(str(path), poses)  # (N, 4): the stamp column is dropped
    back = egm_py.read_kitti(str(path))
    assert back.shape == (3, 3) and np.allclose(back, poses[:, 1:], atol=1e-8)
    egm_py.write_kitti(str(path), poses[:, 1:])
    assert np.allclose(egm_py.read_kitti(str(path)), poses[:, 1:], atol=1e-8)
    rows = [line.split() for line in path.read_text().splitlines()]
    assert all(len(r) == 12 for r in rows)
    with pytest.raises(ValueError, match="columns"):
        egm_py.write_kitti(str(path), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="poses row 1"):
        egm_py.write_kitti(str(path), np.array([[0.0, 0, 0], [np.nan, 0, 0]]))
    bad = tmp_path / "bad.kitti"
    bad.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 0 -1 0 0 1 0 0\n")
    with pytest.raises(egm_py.EgmFormatError, match=r"bad.kitti:2: .*not a planar pose"):
        egm_py.read_kitti(str(bad))
    with pytest.raises(OSError, match="missing.kitti"):
        egm_py.read_kitti(str(tmp_path / "missing.kitti"))
