"""The plotting package: figures are written whole or not at all, and the geometry that
left matplotlib (point in polygon, for the overhang recall) answers as matplotlib did."""

from __future__ import annotations

import numpy as np
import pytest
from egm_py import plots
from egm_py.geometry import points_in_polygon
from egm_py.plots import style


def test_save_writes_the_figure_and_leaves_no_temporary(tmp_path):
    fig, ax = style.pyplot().subplots()
    ax.plot([0, 1], [0, 1])
    out = plots.save(fig, tmp_path / "sub" / "line.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.parent.iterdir()) == ["line.png"]
    assert not style.pyplot().fignum_exists(fig.number)  # closed


def test_a_failed_save_keeps_the_previous_file(tmp_path):
    path = tmp_path / "fig.png"
    path.write_bytes(b"previous")
    fig, ax = style.pyplot().subplots()
    ax.plot([0, 1], [0, 1])
    with pytest.raises(ValueError):
        plots.save(fig, path, dpi=-1)  # matplotlib refuses a negative resolution
    assert path.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_points_in_polygon_answers_as_matplotlib_on_the_scenario_outlines():
    from egm_py.sim import World, scenario_path
    from matplotlib.path import Path

    rng = np.random.default_rng(3)
    world = World.from_file(str(scenario_path("complex")), "AS", 0)
    outlines = [np.asarray(p["outline"]) for p in world.parts()]
    corners = np.concatenate(outlines)
    inside_any = 0
    for o in outlines:
        lo, hi = o.min(axis=0) - 0.2, o.max(axis=0) + 0.2
        pts = np.vstack(
            [
                corners,  # every part's corners: shared edges and corners are the hard cases
                (o + np.roll(o, -1, axis=0)) / 2,  # the midpoints of its own edges
                rng.uniform(lo, hi, (200, 2)),
                np.round(rng.uniform(lo, hi, (200, 2)) * 20) / 20,  # on a 5 cm lattice
            ]
        )
        mine = points_in_polygon(pts, o)
        np.testing.assert_array_equal(mine, Path(o).contains_points(pts))
        inside_any += int(mine.sum())
    assert inside_any > 100


def test_points_in_polygon_on_a_concave_outline():
    l_shape = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    pts = [(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (1.5, 1.5), (3, 0.5), (-0.1, 1)]
    assert points_in_polygon(pts, l_shape).tolist() == [True, True, True, False, False, False]
    assert points_in_polygon(pts, l_shape[:2]).tolist() == [False] * 6  # no area
