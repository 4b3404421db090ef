"""The graph back end (`Slam("graph")`, `egm slam --preset graph`) through the same Python
face and CLI as the filter, on every kind of input egm reads."""

from __future__ import annotations

import json

import egm_py
import numpy as np
import pytest
from egm_py import Slam, slam_presets
from egm_py.cli import main


def test_graph_is_a_preset_beside_the_filters():
    assert {"gm", "egm", "graph"} <= set(slam_presets())
    assert Slam("graph").backend == "graph" and Slam("egm").backend == "rbpf"


def test_graph_has_the_filters_methods_on_the_synthetic_drive():
    log, truth = egm_py._egm.synthetic_drive(1)
    slam = Slam("graph")
    nodes = slam.process_log(log, 0, 600)
    assert 20 < nodes < 600 and slam.scans_processed == 600
    assert slam.particles.shape == (1, 4) and slam.particles[0, 3] == 1.0
    traj = slam.trajectory()
    assert traj.shape == (600, 4) and np.allclose(traj[:, 0], log.stamps[:600])
    # The graph's frame starts at the first scan; truth starts at (0.5, 0.5, 0). The error
    # is the trajectory's after a rigid (SE(2)) alignment, as ATE is defined and as
    # tests/graph_synthetic.rs measures it; the alignment itself stays small (the first
    # scans' heading, about 1 degree, sets the frame).
    est, ref = traj[:, 1:3], truth[:600, 1:3]
    a, b = est - est.mean(0), ref - ref.mean(0)
    u, _, vt = np.linalg.svd(a.T @ b)
    rot = (u @ vt).T
    err = np.hypot(*((rot @ a.T).T - b).T)
    assert err.max() < 0.1, err.max()
    assert abs(np.degrees(np.arctan2(rot[1, 0], rot[0, 0]))) < 2.0
    assert np.hypot(*(est.mean(0) + 0.5 - ref.mean(0))) < 0.3
    grid, res, origin = slam.map()
    assert res == 0.05 and (grid == 1).any() and (grid == 0).any() and (grid == -1).any()
    hits, visits, res2, origin2 = slam.map_counts()
    assert hits.shape == grid.shape and (res2, origin2) == (res, origin)
    assert np.array_equal(grid < 0, visits == 0)
    s = json.loads(slam.summary_json())
    assert s["backend"] == "graph" and s["nodes"] == nodes and s["scans"] == 600
    assert s["optimisations"] >= 1 and s["closures_found"] >= 0
    assert slam.config()["submap"]["nodes_per_submap"] > 0


def test_graph_config_errors_name_the_field():
    with pytest.raises(ValueError, match="loop_closure.min_score"):
        Slam("graph", config={"loop_closure": {"min_score": 2}})
    with pytest.raises(ValueError, match="unknown field"):
        Slam("graph", config={"loop_closure": {"min_scor": 0.5}})
    with pytest.raises(ValueError, match="particles"):
        Slam("graph", particles=0)
    with pytest.raises(ValueError, match="angle_increment"):
        Slam("graph").update((0, 0, 0), egm_py.LaserScan(np.ones(10, np.float32), -1.0, 0.0))


def _walk(path, n=80, glitch_at=None, glitch=0.0):
    """A CARMEN log of a robot driving along a corridor with a bump in one wall; from scan
    `glitch_at` on, the odometry's heading is `glitch` rad off (turned about the pose
    there: a gyro glitch, the robot drives straight on)."""
    lines = []
    for i in range(n):
        x = 0.05 * i
        ranges = []
        for k in range(180):
            a = np.radians(-89.5 + k)
            wall_y = 1.5 if not (2.0 < x + 3 * np.cos(a) < 2.5) else 1.2
            r = min(wall_y / abs(np.sin(a)) if abs(np.sin(a)) > 1e-3 else 20.0, 20.0)
            ranges.append(round(r, 3))
        t = 0.1 * i
        ox, oy, oth = x, 0.0, 0.0
        if glitch_at is not None and i >= glitch_at:
            px = 0.05 * glitch_at
            ox, oy, oth = px + (x - px) * np.cos(glitch), (x - px) * np.sin(glitch), glitch
        odo = f"{ox:.4f} {oy:.4f} {oth:.4f}"
        lines.append(f"FLASER 180 {' '.join(map(str, ranges))} {odo} {odo} {t} host {t}\n")
    p = path / "walk.clf" if path.is_dir() else path
    p.write_text("".join(lines))
    return p


def test_cli_slam_graph_overrules_an_odometry_heading_glitch_and_says_so(tmp_path, capsys):
    def run(name: str, log) -> tuple[dict, np.ndarray]:
        out = tmp_path / name
        assert main(["slam", str(log), "--preset", "graph", "--out", str(out)]) == 0
        graph = json.loads((out / "run.json").read_text())["graph"]
        return graph, np.loadtxt(out / "trajectory.tum")

    clean, straight = run("clean", _walk(tmp_path / "clean.clf"))
    assert clean["odometry_turns_overruled"] == 0
    assert "odometry's glitch" not in capsys.readouterr().out
    glitched, tum = run("glitch", _walk(tmp_path / "glitch.clf", glitch_at=40, glitch=1.0))
    assert glitched["odometry_turns_overruled"] == 1
    assert "taken as the odometry's glitch" in capsys.readouterr().out
    # The robot drove straight on: every pose keeps the corridor's heading, and the walk
    # ends where it ends without the glitch (one scan's step is lost at the glitch).
    yaw = 2 * np.arctan2(tum[:, 6], tum[:, 7])
    assert np.abs(yaw).max() < 0.05, np.abs(yaw).max()
    assert np.hypot(*(tum[-1, 1:3] - straight[-1, 1:3])) < 0.1, (tum[-1], straight[-1])


def test_cli_slam_preset_graph_writes_the_same_outputs(tmp_path):
    log = _walk(tmp_path)
    out = tmp_path / "run"
    assert main(["slam", str(log), "--preset", "graph", "--out", str(out)]) == 0
    for f in ("map.pgm", "map.yaml", "map.png", "trajectory.tum", "trajectory.kitti", "run.json"):
        assert (out / f).stat().st_size > 0, f
    assert egm_py._egm.read_kitti(str(out / "trajectory.kitti")).shape == (80, 3)
    run = json.loads((out / "run.json").read_text())
    assert run["backend"] == "graph" and run["scans"] == 80
    g = run["graph"]
    for k in ("nodes", "submaps", "intra_edges", "consecutive_edges", "closures_found"):
        assert k in g, k
    assert g["nodes"] >= 10 and g["optimisation_seconds"] >= 0
    assert "closures_rejected" in g and g["closures_trusted"] <= g["closures_found"]
    assert len(run["per_optimisation"]) == g["optimisations"]


def test_cli_slam_graph_says_when_closure_searches_hit_the_window_cap(tmp_path, capsys):
    log = _walk(tmp_path)

    def run(name: str, config: dict) -> dict:
        out = tmp_path / name
        args = ["slam", str(log), "--preset", "graph", "--config", json.dumps(config)]
        assert main([*args, "--out", str(out)]) == 0
        return json.loads((out / "run.json").read_text())["graph"]

    small = {"submap": {"nodes_per_submap": 4}}
    g = run("free", small)
    assert g["closure_searches"] > 0 and g["searches_at_window_cap"] == 0, g
    assert "window cap" not in capsys.readouterr().out
    # The cap at the starting window: every search after some travel is held there.
    g = run("capped", {**small, "loop_closure": {"max_linear_window": 3.0}})
    assert 0 < g["searches_at_window_cap"] <= g["closure_searches"], g
    assert g["widest_window"] == 3.0
    printed = capsys.readouterr().out
    assert "held at the window cap (3.0 m)" in printed and "max_linear_window" in printed


def test_cli_slam_preset_graph_reads_a_ros2_mcap(tmp_path):
    pytest.importorskip("mcap", reason="MCAP needs the optional mcap package")
    pytest.importorskip("rosbags", reason="ROS 2 messages need the optional rosbags package")
    from egm_py.export import Ros2McapWriter, Ros2Messages

    log, _ = egm_py._egm.synthetic_drive(0)
    msgs = Ros2Messages()
    path = tmp_path / "drive.mcap"
    n = 150
    with Ros2McapWriter(path) as w:
        for i in range(n):
            s = log.scan(i)
            t = s.stamp
            w.write("/odom", t, msgs.odometry(t, tuple(log.odom[i])))
            w.write(
                "/scan",
                t,
                msgs.laser_scan(
                    t, s.angle_min, s.angle_increment, s.range_min, s.range_max, s.ranges
                ),
            )
    out = tmp_path / "run"
    assert main(["slam", str(path), "--preset", "graph", "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["backend"] == "graph" and run["scans"] == n


def test_graph_maps_the_start_of_the_intel_bag(datasets):
    pytest.importorskip("rosbags", reason="reading bags needs the optional rosbags package")
    log = egm_py.open_log(datasets / "intel" / "intel.bag")
    slam = Slam("graph")
    slam.process_log(log, 0, 1500)
    r = json.loads(
        egm_py.evaluate_relations(slam.trajectory(), str(datasets / "intel" / "intel.relations"))
    )
    assert r["matched"] > 100
    assert r["trans"]["mean"] < 0.05, r["trans"]
