"""`egm ros2 localize` over real DDS: the sim drives the moderate office (LiDARs only) and
AMCL, given a saved map (map_server YAML) and a rough initialpose, converges onto the true
pose; the laser's mount comes from the sim's /tf_static."""

from __future__ import annotations

import math
import time

import numpy as np
from ros2_support import ros2  # noqa: F401 - fixture


def write_map(path, grid, resolution, origin) -> None:
    """map_server's format: PGM (0 occupied, 254 free, 205 unknown; top row first) + YAML."""
    g = np.asarray(grid)
    img = np.where(g < 0, 205, np.where(g > 0.5, 0, 254)).astype(np.uint8)[::-1]
    h, w = img.shape
    pgm = path.with_suffix(".pgm")
    pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    path.write_text(
        f"image: {pgm.name}\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]},"
        f" {origin[2]}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )


def test_localize_converges_from_a_rough_initial_pose(ros2):  # noqa: F811
    from egm_py.ros2 import core, harness
    from egm_py.ros2.base import LATCHED
    from egm_py.ros2.msgs import pose_msg, to_sec, yaw_of
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry

    env, domain, tmp = ros2
    world = core.open_world("moderate", "FB_L", 0)
    write_map(tmp / "map.yaml", *core.world_occupancy(world))
    sim = harness.spawn(
        "sim",
        {"scenario": "moderate", "setup": "FB_L", "autopilot": True,
         "autopilot_waypoints": 2, "real_time_factor": 2.0},
        env, tmp / "sim.log",
    )  # fmt: skip
    amcl = harness.spawn(
        "localize",
        {"use_sim_time": True, "yaml_filename": str(tmp / "map.yaml"),
         "scan_topic": "/lidar_front/scan", "base_frame_id": "base_link",
         "min_particles": 200, "max_particles": 1000},
        env, tmp / "amcl.log",
    )  # fmt: skip
    logs = lambda: "\n".join(p.read_text() for p in tmp.glob("*.log"))  # noqa: E731
    try:
        with harness.Session("test_localize", domain) as s:
            poses = s.listen(PoseWithCovarianceStamped, "/amcl_pose", LATCHED)
            truth = s.listen(Odometry, "/egm_sim/ground_truth", 50)
            init = s.node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
            s.wait_until(lambda: init.get_subscription_count() > 0, 30.0, "localize\n" + logs())
            s.wait_until(lambda: len(truth) > 0, 30.0, "the sim\n" + logs())
            # rough: 0.43 m and 12° off where the robot is now (it may have left home)
            now = truth[-1][1].pose.pose
            x, y, yaw = now.position.x, now.position.y, yaw_of(now.orientation)
            rough = (x + 0.35, y - 0.25, yaw + math.radians(12))
            m = PoseWithCovarianceStamped()
            m.header.frame_id = "map"
            m.pose.pose = pose_msg(rough)
            cov = np.zeros((6, 6))
            cov[0, 0] = cov[1, 1] = 0.25
            cov[5, 5] = math.radians(15) ** 2
            m.pose.covariance = cov.ravel().tolist()
            init.publish(m)
            s.wait_until(lambda: len(poses) >= 25, 90.0, "25 AMCL updates\n" + logs())
            time.sleep(0.5)
            est = [(to_sec(p.header.stamp), p.pose.pose) for _, p in poses]
            gt = [(to_sec(o.header.stamp), o.pose.pose) for _, o in truth]
    finally:
        for p in (sim, amcl):
            harness.stop(p)
    t_gt = np.array([t for t, _ in gt])

    def error(t, pose):
        k = int(np.clip(np.searchsorted(t_gt, t), 0, len(gt) - 1))
        g = gt[k][1]
        d = math.hypot(pose.position.x - g.position.x, pose.position.y - g.position.y)
        a = abs(core.wrap(yaw_of(pose.orientation) - yaw_of(g.orientation)))
        return d, a

    first = error(*est[0])
    last = [error(t, p) for t, p in est[-5:]]
    print(f"AMCL error: first {first}, last {last}")
    assert all(d < 0.15 and a < math.radians(5) for d, a in last), (first, last, logs())
