"""scripts/reference_gaps.py: each leg's reference path and the room it leaves, on the true
world and on saved maps; a saved map that is the true world rasterized reads as the perfect
map of its cell size, and a folder with no maps is named."""

import subprocess
import sys
from pathlib import Path

import numpy as np
from egm_py.sim import World, scenario_path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "reference_gaps.py"


def run(*args):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=300
    )


def write_map(folder: Path, grid_map) -> None:
    """A map_server map (trinary PGM, row 0 of the grid at the image's bottom)."""
    folder.mkdir(parents=True)
    grid = np.asarray(grid_map.grid)[::-1]
    img = np.where(grid >= 0.5, 0, 254).astype(np.uint8)
    h, w = img.shape
    (folder / "map.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    ox, oy, _ = grid_map.origin
    (folder / "map.yaml").write_text(
        f"image: map.pgm\nmode: trinary\nresolution: {grid_map.resolution}\n"
        f"origin: [{ox}, {oy}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )


def test_a_perfect_saved_map_reads_as_the_perfect_raster(tmp_path):
    world = World.from_file(str(scenario_path("simple")), setup="AS", seed=0)
    write_map(tmp_path / "seed0", world.occupancy(resolution=0.05))
    res = run("--scenario", "simple", "--resolutions", "0.05", "--maps", tmp_path)
    assert res.returncode == 0, res.stderr
    rows = [line.split("|")[1:-1] for line in res.stdout.splitlines() if "→P" in line]
    assert len(rows) == len(world.waypoints)
    for cells in rows:
        length, true, perfect, maps, below = (c.strip() for c in cells[1:])
        assert float(length) > 0 and float(true) >= 1.0 - 0.05  # the reference keeps 1 cm
        assert maps == f"{perfect} [{perfect}, {perfect}]"
        assert int(below) == (float(perfect) < 0)


def test_a_folder_without_maps_is_named(tmp_path):
    res = run("--scenario", "simple", "--maps", tmp_path)
    assert res.returncode == 2 and str(tmp_path) in res.stderr and "seed*/map.yaml" in res.stderr
