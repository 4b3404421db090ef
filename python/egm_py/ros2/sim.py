"""`egm ros2 sim`: egm's rapier world as a ROS 2 simulator.

Publishes `/clock` (run the other nodes with use_sim_time), `odom` (nav_msgs/Odometry) and
`odom` → `base_link` on /tf, every sensor of the setup on a topic of its own — a LiDAR as
`<sensor>/scan` (LaserScan), an RGB-D camera as `<sensor>/points` (PointCloud2, x forward,
y left, z up in frame `<sensor>`) — with its mount on /tf_static, and the true pose as
`~/ground_truth` (nav_msgs/Odometry in `map`, as Gazebo's p3d plugin). Drives by
`cmd_vel` (geometry_msgs/Twist; the robot stops when none came for `cmd_vel_timeout` s), or,
with `autopilot`, along the mission's reference path through the scenario's waypoints
(a pure-pursuit follower on the true pose, for unattended mapping runs); `~/done`
(std_msgs/Bool, transient local) turns true when the tour is over.
"""

from __future__ import annotations

import math
import re
import threading
import time

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Bool
from tf2_msgs.msg import TFMessage

from egm_py.ros2 import base, config, core, msgs


def topic_name(sensor: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", sensor).strip("_") or "sensor"


class Autopilot:
    """Pure pursuit along a list of polylines (one per leg), on the true pose."""

    def __init__(self, legs: list, speed: float, lookahead: float = 0.35):
        self.legs = [np.asarray(p, dtype=float) for p in legs if p is not None and len(p) > 1]
        self.speed, self.lookahead = speed, lookahead
        self.leg, self.k = 0, 0

    @property
    def done(self) -> bool:
        return self.leg >= len(self.legs)

    def command(self, pose) -> tuple[float, float]:
        while not self.done:
            path = self.legs[self.leg]
            x, y, th = pose
            if math.hypot(path[-1, 0] - x, path[-1, 1] - y) < 0.15:
                self.leg, self.k = self.leg + 1, 0
                continue
            # advance the target vertex while it is within the lookahead
            while (
                self.k < len(path) - 1
                and math.hypot(path[self.k, 0] - x, path[self.k, 1] - y) < self.lookahead
            ):
                self.k += 1
            tx, ty = path[self.k]
            err = core.wrap(math.atan2(ty - y, tx - x) - th)
            w = max(-1.0, min(1.0, 2.0 * err))
            v = self.speed * max(0.0, math.cos(err)) ** 2 if abs(err) < 1.2 else 0.0
            return v, w
        return 0.0, 0.0


class SimNode(Node):
    def __init__(self, name: str = "egm_sim"):
        super().__init__(name)
        self.p = p = base.declare(self, config.SIM)
        if p["setup"] not in core.SENSOR_SETUPS:
            raise ValueError(f"setup = {p['setup']!r}: expected one of {core.SENSOR_SETUPS}")
        self.world = core.open_world(p["scenario"], p["setup"], int(p["seed"]))
        self.cmd = (0.0, 0.0)
        self.cmd_t = -math.inf
        self.autopilot = None
        if p["autopilot"]:
            legs = core.reference_paths(self.world)
            n = int(p["autopilot_waypoints"])
            self.autopilot = Autopilot(legs[:n] if n > 0 else legs, float(p["autopilot_speed"]))
        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", base.TF)
        self.static_pub = self.create_publisher(TFMessage, "/tf_static", base.LATCHED)
        self.odom_pub = self.create_publisher(Odometry, "odom", 20)
        self.truth_pub = self.create_publisher(Odometry, "~/ground_truth", 20)
        self.done_pub = self.create_publisher(Bool, "~/done", base.LATCHED)
        self.sensor_pubs: dict[str, object] = {}
        self.static: list = []
        self.create_subscription(Twist, "cmd_vel", self._on_cmd, 10)
        self._run = True
        self.done = False
        self.steps = 0
        self.sim_time = 0.0
        self.get_logger().info(
            f"egm sim: {self.world.name} with setup {p['setup']} (seed {p['seed']})"
            + (", autopilot" if self.autopilot else ", driven by cmd_vel")
        )
        # from here on only the loop thread touches the world (it is not shareable)
        self._thread = threading.Thread(target=self._loop, name="egm-sim", daemon=True)
        self._thread.start()

    def _on_cmd(self, msg: Twist) -> None:
        self.cmd = (msg.linear.x, msg.angular.z)
        self.cmd_t = time.monotonic()

    def _sensor_pub(self, r: dict):
        sid = r["sensor"]
        pub = self.sensor_pubs.get(sid)
        if pub is None:
            name = topic_name(sid)
            if r["type"] == "lidar":
                pub = self.create_publisher(LaserScan, f"{name}/scan", base.SENSOR)
            else:
                pub = self.create_publisher(PointCloud2, f"{name}/points", base.SENSOR)
            self.sensor_pubs[sid] = pub
            self.static.append(
                msgs.transform3_msg(self.p["base_frame"], name, dict(r["mount"]), r["stamp"])
            )
            self.static_pub.publish(TFMessage(transforms=self.static))
        return pub

    def _publish_reading(self, r: dict) -> None:
        pub = self._sensor_pub(r)
        frame = topic_name(r["sensor"])
        if r["type"] == "lidar":
            ls = r["scan"]  # an egm_py.LaserScan
            scan = core.Scan(
                ls.ranges, ls.angle_min, ls.angle_increment, ls.range_min, ls.range_max, ls.stamp
            )
            pub.publish(msgs.scan_msg(scan, frame))
        else:
            w, h = (r["width"], r["height"]) if r["organized"] else (0, 1)
            pub.publish(msgs.cloud_msg(r["points"], frame, r["stamp"], w, h))

    def _odometry(self, pose, frame: str, child: str, t: float, v, w) -> Odometry:
        m = Odometry()
        m.header.stamp = msgs.to_stamp(t)
        m.header.frame_id = frame
        m.child_frame_id = child
        m.pose.pose = msgs.pose_msg(pose)
        m.twist.twist.linear.x = float(v)
        m.twist.twist.angular.z = float(w)
        return m

    def _loop(self) -> None:
        p = self.p
        dt, rtf = float(p["step"]), float(p["real_time_factor"])
        wall0, sim0 = time.monotonic(), self.world.time
        self.clock_pub.publish(Clock(clock=msgs.to_stamp(sim0)))
        while self._run:
            t = self.world.time
            if p["duration"] > 0 and t - sim0 >= p["duration"]:
                break
            if self.autopilot is not None and t - sim0 < float(p["autopilot_delay"]):
                v, w = 0.0, 0.0
            elif self.autopilot is not None:
                v, w = self.autopilot.command(self.world.true_pose)
                if self.autopilot.done and not self.done:
                    self.done = True
                    self.done_pub.publish(Bool(data=True))
                    self.get_logger().info(f"autopilot: tour done at t = {t:.1f} s")
            elif time.monotonic() - self.cmd_t < float(p["cmd_vel_timeout"]):
                v, w = self.cmd
            else:
                v, w = 0.0, 0.0
            self.world.step(v, w, dt)
            self.steps += 1
            t = self.sim_time = self.world.time
            self.clock_pub.publish(Clock(clock=msgs.to_stamp(t)))
            odom = self.world.odom_pose
            self.tf_pub.publish(
                TFMessage(
                    transforms=[msgs.transform_msg(p["odom_frame"], p["base_frame"], odom, t)]
                )
            )
            self.odom_pub.publish(self._odometry(odom, p["odom_frame"], p["base_frame"], t, v, w))
            self.truth_pub.publish(
                self._odometry(self.world.true_pose, p["map_frame"], p["base_frame"], t, v, w)
            )
            for r in self.world.read_sensors():
                self._publish_reading(r)
            if rtf > 0:
                ahead = (t - sim0) / rtf - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(ahead)

    def close(self) -> None:
        self._run = False
        self._thread.join(timeout=5.0)
        self.get_logger().info(f"{self.steps} steps, t = {self.sim_time:.1f} s")


def main(argv: list[str] | None = None) -> int:
    return base.run_node(SimNode, argv)
