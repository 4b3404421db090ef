import json

from egm_py.cli import main


def test_demo_maps_the_synthetic_world_better_than_odometry(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--seeds", "1", "--particles", "10"]) == 0
    d = json.loads((tmp_path / "demo.json").read_text())
    odo = d["summary"]["odometry"]["ate_m"]
    for preset in ("egm", "gm"):
        assert d["summary"][preset]["median"] < odo / 3, d["summary"]
    for f in ("map_egm.png", "map_gm.png", "trajectories.png"):
        assert (tmp_path / f).stat().st_size > 1000
