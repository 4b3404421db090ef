"""`egm ros2 slam` over real DDS: the Intel bag (scan + TF, with /clock) replayed into the
node gives `map` and map → odom at the configured rates, and its trajectory_out scores
within the seed spread of the offline `egm slam` on the same part of the bag."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from ros2_support import ros2  # noqa: F401 - fixture

INTEL = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "intel"
#: The first SECTION s of the bag (of 2,691 s), played at RATE × real time: the test stays
#: short. Dropped scans cost accuracy (20% dropped at random: 0.026-0.032 m instead of
#: 0.023-0.024 m), so the node gets a deep scan queue here; scripts/bench_ros2.py measures
#: the drops with the default queue.
SECTION = 180.0
RATE = 5.0
SEEDS = (0, 1, 2)
MAP_INTERVAL = 5.0
TF_PERIOD = 0.05


@pytest.fixture
def intel():
    bag = INTEL / "intel.bag"
    if not bag.exists():
        pytest.skip(f"{bag} not found (the Freiburg datasets live in ../shared/datasets)")
    return INTEL


def offline_errors(messages, relations: Path, out: Path) -> list[float]:
    """Mean relation translation error (m) of `egm slam`'s filter (egm's preset, which the
    node's parameters reproduce) per seed, on the same scans, each with the latest odometry
    transform before it (as `egm slam` pairs a bag's scans with odometry)."""
    from egm_py import LaserLog, Slam, evaluate_relations
    from egm_py.ros2.msgs import planar, to_sec

    odom, stamps, poses, ranges, first = None, [], [], [], None
    for _t, topic, msg in messages:
        if topic == "/tf":
            for tr in msg.transforms:
                if tr.header.frame_id == "odom" and tr.child_frame_id == "base_link":
                    odom = planar(tr.transform)
        elif odom is not None:
            first = first or msg
            stamps.append(to_sec(msg.header.stamp))
            poses.append(odom)
            ranges.append(np.asarray(msg.ranges, dtype=np.float32))
    log = LaserLog.from_arrays(
        np.array(stamps), np.array(poses), np.stack(ranges), first.angle_min,
        first.angle_increment, first.range_min, first.range_max,
    )  # fmt: skip
    errs = []
    for seed in SEEDS:
        slam = Slam("egm", seed=seed)
        slam.process_log(log)
        path = out / f"offline_{seed}.tum"
        slam.save_trajectory(str(path))
        errs.append(json.loads(evaluate_relations(str(path), str(relations)))["trans"]["mean"])
    return errs


def test_slam_node_maps_the_intel_bag_over_dds(ros2, intel):  # noqa: F811
    from egm_py import evaluate_relations
    from egm_py.ros2 import harness, replay
    from egm_py.ros2.msgs import to_sec
    from nav_msgs.msg import OccupancyGrid
    from tf2_msgs.msg import TFMessage

    env, domain, tmp = ros2
    messages, static = replay.load(intel / "intel.bag", ["/scan", "/tf"], 0.0, SECTION)
    traj = tmp / "ros2.tum"
    node = harness.spawn(
        "slam",
        {
            "use_sim_time": True,
            "seed": 0,
            "maxUrange": 30.0,  # egm's usable range (gmapping's default is 80 m)
            "trajectory_out": str(traj),
            "map_update_interval": MAP_INTERVAL,
            # 100 scans may wait while the filter updates (default 5): at RATE x
            # on a loaded machine the node keeps up instead of dropping
            "scan_queue": 100,
            "transform_publish_period": TF_PERIOD,
        },
        env,
        tmp / "slam.log",
    )
    try:
        with harness.Session("test_slam", domain) as s:
            from egm_py.ros2.base import LATCHED, TF

            maps = s.listen(OccupancyGrid, "/map", LATCHED)
            tfs = s.listen(TFMessage, "/tf", TF)
            player = replay.Player(s.node, messages, static, RATE)
            assert player.wait_for_subscribers(["/scan", "/tf"], 30.0), (
                "the slam node did not subscribe: " + (tmp / "slam.log").read_text()
            )
            time.sleep(0.5)  # its /tf_static subscription matches too
            player.play()
            time.sleep(2.0)  # the last scans are processed
        assert harness.stop(node) == 0, (tmp / "slam.log").read_text()
    finally:
        harness.stop(node)
    log = (tmp / "slam.log").read_text()

    # map at map_update_interval (s of scan time): one per interval over the section
    # (as gmapping: after a filter update, so from the robot's first metre on)
    stamps = [to_sec(m.header.stamp) for _, m in maps]
    assert stamps[-1] - stamps[0] > SECTION * 0.75, (stamps, log)
    gaps = np.diff(stamps)
    assert gaps.min() >= MAP_INTERVAL - 1e-6 and np.median(gaps) < MAP_INTERVAL * 2, gaps
    last = maps[-1][1]
    assert last.info.resolution == pytest.approx(0.05)
    data = np.asarray(last.data)
    assert (data == 100).sum() > 1000 and (data == 0).sum() > 10 * (data == 100).sum()

    # map → odom on /tf, at transform_publish_period (sim time) between scans
    m2o = sorted(
        to_sec(tr.header.stamp)
        for _, m in tfs
        for tr in m.transforms
        if tr.header.frame_id == "map" and tr.child_frame_id == "odom"
    )
    span = m2o[-1] - m2o[0]
    tf_rate = len(m2o) / span
    print(f"map -> odom: {len(m2o)} in {span:.1f} s of bag time ({tf_rate:.1f} Hz)")

    # trajectory_out near the offline runs. The node's inputs are not the offline
    # reader's (it interpolates odometry at each scan's stamp over DDS, the reader takes
    # the latest sample before the scan), so its error is one draw from a neighbouring
    # distribution: measured 0.0248 and 0.0267 m against offline seeds' 0.0229-0.0241 m.
    # Accepted up to the worst seed plus a fifth of the median (or the seeds' range, if
    # wider); a wrong or stale transform or lost scans cost several times that.
    relations = intel / "intel.relations"
    offline = offline_errors(messages, relations, tmp)
    ours = json.loads(evaluate_relations(str(traj), str(relations)))
    err = ours["trans"]["mean"]
    lo, hi = min(offline), max(offline)
    spread = max(hi - lo, 0.2 * np.median(offline))
    print(f"relations matched {ours['matched']}: node {err:.4f} m, offline {offline}")
    assert ours["matched"] > 50
    assert span > SECTION * 0.9
    assert tf_rate >= 0.7 / TF_PERIOD, (len(m2o), span)
    assert err <= hi + spread, (err, offline, log)


def test_laser_time_offset_shifts_every_scan_stamp(ros2, intel):  # noqa: F811
    """`laser_time_offset` (urg_node's time_offset) is added to each scan's stamp before the
    node reads it: the trajectory it writes is stamped at the bag's scan stamps plus it."""
    from egm_py.ros2 import harness, replay
    from egm_py.ros2.msgs import to_sec

    env, domain, tmp = ros2
    offset = -0.125
    messages, static = replay.load(intel / "intel.bag", ["/scan", "/tf"], 0.0, 40.0)
    scans = np.array([to_sec(m.header.stamp) for _, topic, m in messages if topic == "/scan"])
    traj = tmp / "ros2.tum"
    params = {"use_sim_time": True, "trajectory_out": str(traj), "scan_queue": 100}
    params["laser_time_offset"] = offset
    node = harness.spawn("slam", params, env, tmp / "slam.log")
    try:
        with harness.Session("test_slam_offset", domain) as s:
            player = replay.Player(s.node, messages, static, RATE)
            assert player.wait_for_subscribers(["/scan", "/tf"], 30.0), (
                "the slam node did not subscribe: " + (tmp / "slam.log").read_text()
            )
            time.sleep(0.5)
            player.play()
            time.sleep(2.0)
        assert harness.stop(node) == 0, (tmp / "slam.log").read_text()
    finally:
        harness.stop(node)
    stamps = np.loadtxt(traj, ndmin=2)[:, 0]
    assert len(stamps) > 5, (tmp / "slam.log").read_text()
    # each written stamp is a scan's stamp shifted by the offset (to the microsecond)
    nearest = np.abs((stamps - offset)[:, None] - scans[None, :]).min(axis=1)
    assert nearest.max() < 1e-5, nearest
    # ... and not the unshifted stamps (scans come 0.03-0.5 s apart: a few may coincide)
    unshifted = np.abs(stamps[:, None] - scans[None, :]).min(axis=1)
    assert np.mean(unshifted < 1e-5) < 0.5, unshifted
