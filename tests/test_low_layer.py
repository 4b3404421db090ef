"""The low layer of a mission's map (lamp bases under the mapping band, from the mapping
run's low band) and the map files it is saved in."""

from __future__ import annotations

import math

import numpy as np
import pytest
from egm_py import LaserScan, read_map, write_map
from egm_py.geometry import GridMap
from egm_py.mission import Mission, MissionConfig
from egm_py.mission.low_layer import LowLayer
from egm_py.nav import Navigator

LAMP = (4.0, 2.6)
ROOM = f"""name = "lamp_room"
description = "8 x 4 m, one floor lamp 0.6 m beside the way"
size = [8.0, 4.0]
home = [1.0, 2.0, 0.0]
waypoints = [[7.0, 2.0], [1.0, 2.0]]

[[objects]]
type = "floor_lamp"
name = "lamp"
pose = [{LAMP[0]}, {LAMP[1]}, 0.0]
"""


def beam(ranges, stamp: float, angle: float = 0.0) -> LaserScan:
    return LaserScan(np.asarray(ranges, np.float32), angle, 0.001, range_max=2.0, stamp=stamp)


def cell_centres(m: GridMap) -> np.ndarray:
    h, w = m.grid.shape
    xs = m.origin[0] + (np.arange(w) + 0.5) * m.resolution
    ys = m.origin[1] + (np.arange(h) + 0.5) * m.resolution
    x, y = np.meshgrid(xs, ys)
    return np.column_stack([x.ravel(), y.ravel()])


def test_a_cell_is_occupied_where_enough_ticks_saw_a_return():
    like = GridMap(np.zeros((20, 40), np.float32), 0.05, (-1.0, -0.5, 0.0))
    low = LowLayer(clear_from=0.5, min_hits=3)
    # The robot at x = 0, 0.1, 0.2 (θ = 0) sees a return at x = 0.775 each time: cell
    # (row 10, col 35). Two beams of one tick in that cell are one vote.
    traj = [(float(k), 0.1 * k, 0.0, 0.0) for k in range(4)]
    for k in range(3):
        low.add(float(k), beam([0.775 - 0.1 * k, 0.775 - 0.1 * k], float(k)))
    low.add(3.0, beam([0.6], 3.0, angle=math.pi / 2))  # seen once at (0.3, 0.6): noise
    low.add(9.0, beam([0.775], 9.0))  # no trajectory row: left out
    g = low.grid(np.array(traj), like)
    assert g.resolution == like.resolution and g.origin == like.origin
    assert [tuple(c) for c in np.argwhere(g.grid > 0.5)] == [(10, 35)]
    assert not (LowLayer(0.5, min_hits=4).grid(np.array(traj), like).grid > 0.5).any()
    # Placed by poses that disagree by a cell, the three returns do not make a cell.
    off = np.array(traj)
    off[1, 1] += 0.05
    assert not (low.grid(off, like).grid > 0.5).any()
    # Out of the map: ignored, not an error.
    assert not (low.grid(np.array(traj) + [0.0, 5.0, 0.0, 0.0], like).grid > 0.5).any()


def test_a_cell_seen_free_often_enough_is_free():
    """Three hits where a walker passed; then the rays of later ticks see the floor there
    free (+inf: nothing within range) from `clear_from` out. A NaN bin says nothing."""
    like = GridMap(np.zeros((20, 40), np.float32), 0.05, (-1.0, -0.5, 0.0))

    def layer(free_ticks: int, nan_ticks: int = 0) -> np.ndarray:
        low = LowLayer(clear_from=0.5)
        for k in range(3):
            low.add(float(k), beam([0.775], float(k)))
        for k in range(3, 3 + free_ticks):
            low.add(float(k), beam([np.inf], float(k)))
        for k in range(3 + free_ticks, 3 + free_ticks + nan_ticks):
            low.add(float(k), beam([np.nan], float(k)))
        n = 3 + free_ticks + nan_ticks
        traj = np.array([(float(k), 0.0, 0.0, 0.0) for k in range(n)])
        return np.argwhere(low.grid(traj, like).grid > 0.5)

    # 3 hits of 11 ticks that saw it (> 0.25, the main map's rule) stay; of 12, go.
    assert [tuple(c) for c in layer(8)] == [(10, 35)]
    assert len(layer(9)) == 0
    assert [tuple(c) for c in layer(8, nan_ticks=20)] == [(10, 35)]
    # Nearer than clear_from a ray vouches for nothing: a return at 0.4 m stays.
    low = LowLayer(clear_from=0.5)
    for k in range(10):
        low.add(float(k), beam([0.4] if k < 3 else [np.inf], float(k)))
    traj = np.array([(float(k), 0.0, 0.0, 0.0) for k in range(10)])
    assert [tuple(c) for c in np.argwhere(low.grid(traj, like).grid > 0.5)] == [(10, 28)]


def test_bad_low_layer_input_is_an_error():
    with pytest.raises(ValueError, match="min_hits"):
        LowLayer(0.5, min_hits=0)
    with pytest.raises(ValueError, match="occupied_share"):
        LowLayer(0.5, occupied_share=1.0)
    with pytest.raises(ValueError, match="clear_from"):
        LowLayer(float("nan"))
    like = GridMap(np.zeros((4, 4), np.float32), 0.05, (0.0, 0.0, 0.3))
    with pytest.raises(ValueError, match="yaw"):
        LowLayer(0.5).grid(np.zeros((0, 4)), like)


def test_write_map_reads_back_with_its_exact_origin(tmp_path):
    grid = np.full((3, 5), 0.0, np.float32)
    grid[1, 2] = 1.0
    grid[0, 0] = -1.0
    origin = (-0.20000000000000018, 1.0 / 3.0, 0.0)
    write_map(str(tmp_path / "m.yaml"), grid, 0.05, origin)
    back = read_map(str(tmp_path / "m.yaml"))
    assert back.origin == origin and back.resolution == 0.05
    assert np.array_equal(back.grid, grid)
    with pytest.raises(ValueError, match="grid"):
        write_map(str(tmp_path / "bad.yaml"), np.full((2, 2), np.nan), 0.05)
    with pytest.raises(ValueError, match="resolution"):
        write_map(str(tmp_path / "bad.yaml"), grid, 0.0)
    with pytest.raises(OSError, match="missing"):
        write_map(str(tmp_path / "missing" / "m.yaml"), grid, 0.05)


@pytest.fixture(scope="module")
def lamp_room(tmp_path_factory):
    d = tmp_path_factory.mktemp("lamp_room")
    (d / "room.toml").write_text(ROOM)
    cfg = MissionConfig(
        scenario=str(d / "room.toml"), particles=8, seed=1, navigate=False, low_layer=True
    )
    m = Mission(cfg, out=d / "out")
    m.run_mapping()
    return m, d / "out"


def test_the_mapping_run_lays_the_lamps_base_on_the_map(lamp_room):
    m, out = lamp_room
    saved = read_map(str(out / "map_low.yaml"))
    main = read_map(str(out / "map.yaml"))
    assert saved.grid.shape == main.grid.shape and saved.origin == main.origin
    assert np.array_equal(saved.grid, m.low_map.grid)
    pts = cell_centres(saved)[saved.grid.ravel() > 0.5]
    d = np.hypot(pts[:, 0] - LAMP[0], pts[:, 1] - LAMP[1])
    # The base is a 0.15 m disc (about 28 cells of 5 cm): most of it, nothing elsewhere
    # (a cell holds a return whose centre lies within half its diagonal of it).
    assert len(pts) >= 20
    assert d.max() <= 0.15 + 0.05 * math.sqrt(0.5) + 0.01
    # The main map does not hold the base: the mapping band starts above it.
    ring = cell_centres(main)[main.grid.ravel() > 0.5]
    dm = np.hypot(ring[:, 0] - LAMP[0], ring[:, 1] - LAMP[1])
    assert not ((dm > 0.08) & (dm < 0.18)).any()  # at most the pole's cells


def test_phase_2_knows_the_base_before_seeing_it(lamp_room):
    m, out = lamp_room
    main = read_map(str(out / "map.yaml"))
    world = m.make_world(2)
    nav = Navigator(*main, config=m.navigator_config(world, clear_static=True))
    before = nav.costs()
    n = nav.set_low_layer(*read_map(str(out / "map_low.yaml")))
    assert n == int((m.low_map.grid > 0.5).sum())
    # The base's cells (the pole's excepted, which the main map holds) turn lethal.
    base = (m.low_map.grid > 0.5) & (main.grid < 0.65)
    assert base.sum() >= 15
    assert (before[base] < 254).all() and (nav.costs()[base] == 254).all()
    with pytest.raises(ValueError, match="grid"):
        nav.set_low_layer(np.full((2, 2), np.nan), 0.05)
    assert Mission.low_yaml(out / "map.yaml") == out / "map_low.yaml"


def test_the_low_layer_is_off_by_default(tmp_path):
    (tmp_path / "room.toml").write_text(ROOM)
    cfg = MissionConfig(
        scenario=str(tmp_path / "room.toml"), particles=8, seed=1, navigate=False, waypoints=1
    )
    m = Mission(cfg, out=tmp_path / "out")
    m.run_mapping()
    assert m.low_map is None
    assert (tmp_path / "out" / "map.yaml").exists()
    assert not (tmp_path / "out" / "map_low.yaml").exists()
