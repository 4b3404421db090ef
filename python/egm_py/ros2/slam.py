"""`egm ros2 slam`: egm's SLAM as a drop-in for slam_gmapping.

Subscribes `scan` (sensor_msgs/LaserScan), takes the robot's odometry from TF
(`odom_frame` → `base_frame` at the scan's stamp) and the laser's mount from TF
(`base_frame` → the scan's frame; identity with a warning when TF has none). Publishes
`map` and `map_metadata` (transient local) every `map_update_interval` s of scan time,
`map_frame` → `odom_frame` on /tf every `transform_publish_period` s (stamped ahead by one
period, as gmapping does) and once right after each processed scan (stamped with the
scan), `~/entropy` (std_msgs/Float64), `particlecloud` (geometry_msgs/PoseArray) and
`~/status` (diagnostic_msgs/DiagnosticArray: scans received, processed, dropped, updates).

The filter runs on a worker thread; the executor only files messages. A scan that arrives
while the filter is busy and one scan already waits is dropped and counted.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import MapMetaData, OccupancyGrid
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Float64
from tf2_msgs.msg import TFMessage

from egm_py.ros2 import base, config, core, msgs


class SlamNode(Node):
    def __init__(self, name: str = "slam_gmapping"):
        super().__init__(name)
        self.p = p = base.declare(self, config.SLAM)
        for k in config.SLAM_UNUSED:
            if p[k] != config.SLAM[k]:
                self.get_logger().warning(f"parameter {k} = {p[k]} is accepted but unused by egm")
        if p["preset"] not in core.slam_presets():
            raise ValueError(f"preset = {p['preset']!r}: expected one of {core.slam_presets()}")
        policy = "ess" if p["preset"] == "egm" else "always"
        self.filter = core.SlamFilter(p["preset"], config.slam_overlay(p, policy), int(p["seed"]))
        self.tf = msgs.TfBuffer()
        self.map_to_odom = (0.0, 0.0, 0.0)
        self.mounts: dict[str, tuple] = {}
        self.last_map_t: float | None = None
        self.scans_seen = 0
        self.updates = 0
        self.no_tf = 0
        self.update_ms: list[float] = []
        if p["odom_lookup"] not in ("latest", "before", "interpolate"):
            raise ValueError(
                f"odom_lookup = {p['odom_lookup']!r}: expected latest, before or interpolate"
            )
        self.mode = p["odom_lookup"]
        self.offset = float(p["laser_time_offset"])
        if not (math.isfinite(self.offset) and abs(self.offset) <= 2.0):
            raise ValueError(f"laser_time_offset = {self.offset!r}: must be within +-2 s")
        self.held = 0  # scans paired with the latest odometry, older than they are
        # scans wait for odometry TF at their stamp (in the executor, not the worker)
        self.waiting = base.TfMessageFilter(
            self, self.tf, p["base_frame"], float(p["tf_wait"]),
            lambda m: self.worker.submit((m, None)),
        )  # fmt: skip

        self.create_subscription(TFMessage, "/tf", self._on_tf, base.TF)
        self.create_subscription(
            TFMessage, "/tf_static", lambda m: self.tf.add(m, static=True), base.LATCHED
        )
        self.create_subscription(LaserScan, "scan", self._on_scan, base.SENSOR)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", base.TF)
        self.map_pub = self.create_publisher(OccupancyGrid, "map", base.LATCHED)
        self.meta_pub = self.create_publisher(MapMetaData, "map_metadata", base.LATCHED)
        self.entropy_pub = self.create_publisher(Float64, "~/entropy", 10)
        self.cloud_pub = self.create_publisher(PoseArray, "particlecloud", 10)
        self.status_pub = self.create_publisher(base.DiagnosticArray, "~/status", 10)
        self.worker = base.Worker(
            "egm-slam", self._process, self._error, depth=int(p["scan_queue"])
        )
        self._run = True
        self._tf_thread = None
        if float(p["transform_publish_period"]) > 0:
            # a thread of its own sleeping on the ROS clock: the period holds even while the
            # executor is busy filing scans and TF at several times real time
            self._tf_thread = threading.Thread(target=self._tf_loop, name="egm-slam-tf")
            self._tf_thread.start()
        self.create_timer(1.0, self._publish_status, clock=base.WALL)  # on after /clock stops
        self.get_logger().info(
            f"egm slam ({p['preset']}, {p['particles']} particles, seed {p['seed']}):"
            f" scan → map, {p['map_frame']} → {p['odom_frame']}"
        )

    # executor thread: file the message, never block
    def _on_tf(self, msg: TFMessage) -> None:
        self.tf.add(msg)
        self.waiting.release()

    def _on_scan(self, msg: LaserScan) -> None:
        self.scans_seen += 1
        if (self.scans_seen - 1) % max(int(self.p["throttle_scans"]), 1):
            return
        if self.offset:
            msg.header.stamp = msgs.to_stamp(msgs.to_sec(msg.header.stamp) + self.offset)
        if self.mode == "latest":  # the odometry received last, now
            odom = self.tf.lookup(self.p["odom_frame"], self.p["base_frame"])
            self.worker.submit((msg, odom))
            return
        self.waiting.add(msg)

    def _odometry(self, t: float):
        odom_f, base_f = self.p["odom_frame"], self.p["base_frame"]
        odom = self.tf.lookup(odom_f, base_f, t, before=self.mode == "before")
        newest = self.tf.latest(base_f)
        if odom is None and newest is not None and t > newest:
            # no odometry since (its publisher is silent while the robot stands, or late):
            # the latest pose holds
            odom = self.tf.lookup(odom_f, base_f)
            self.held += 1
        return odom

    def _error(self, e: Exception) -> None:
        self.get_logger().error(f"scan skipped: {e}")

    def _mount(self, frame: str):
        m = self.mounts.get(frame)
        if m is not None:
            return m
        base_frame = self.p["base_frame"]
        m = None
        if frame and frame != base_frame:
            if not self.tf.has(frame):
                self.tf.wait_for(frame, 0.0, 1.0)  # a static transform may still be coming
            m = self.tf.lookup(base_frame, frame)
        if m is None:
            m = (0.0, 0.0, 0.0)
            if frame != base_frame:
                self.get_logger().warning(
                    f"no transform {base_frame} → {frame!r} in TF: the laser is taken to sit"
                    f" at {base_frame}'s origin"
                )
        self.mounts[frame] = m
        return m

    # worker thread
    def _process(self, item) -> None:
        msg, odom = item
        scan = msgs.scan_of(msg)
        if self.p["maxRange"] > 0:
            scan.range_max = min(scan.range_max, float(self.p["maxRange"]))
        mount = self._mount(scan.frame)
        odom_f, base_f = self.p["odom_frame"], self.p["base_frame"]
        if odom is None:
            odom = self._odometry(scan.stamp)
        if odom is None:
            self.no_tf += 1
            if self.no_tf in (1, 10, 100, 1000):
                self.get_logger().warning(
                    f"no transform {odom_f} → {base_f} at the scan's stamp {scan.stamp:.3f}"
                    f" ({self.no_tf} scans skipped so far)"
                )
            return
        t0 = time.perf_counter()
        updated = self.filter.update(odom, scan, mount)
        if updated:
            self.updates += 1
            self.update_ms.append((time.perf_counter() - t0) * 1e3)
            best = self.filter.best_pose
            self.map_to_odom = core.compose(best, core.inverse(odom))
            parts = self.filter.particles()
            self.entropy_pub.publish(Float64(data=core.weight_entropy(parts[:, 3])))
            self.cloud_pub.publish(msgs.pose_array(parts, self.p["map_frame"], scan.stamp))
        self._send_tf(scan.stamp)
        interval = float(self.p["map_update_interval"])
        if updated and (self.last_map_t is None or scan.stamp - self.last_map_t >= interval):
            self._publish_map(scan.stamp)

    def _publish_map(self, t: float) -> None:
        grid, res, origin = self.filter.map()
        m, meta = msgs.occupancy_msg(grid, res, origin, self.p["map_frame"], t)
        self.map_pub.publish(m)
        self.meta_pub.publish(meta)
        self.last_map_t = t

    def _send_tf(self, t: float) -> None:
        tr = msgs.transform_msg(self.p["map_frame"], self.p["odom_frame"], self.map_to_odom, t)
        self.tf_pub.publish(TFMessage(transforms=[tr]))

    def _tf_loop(self) -> None:
        period = float(self.p["transform_publish_period"])
        clock = self.get_clock()
        step = Duration(seconds=period)
        due = clock.now()
        while self._run:
            due = max(due + step, clock.now()) if self.updates else clock.now() + step
            if not clock.sleep_until(due, self.context):
                return  # shutdown
            if self._run and self.updates:
                self._send_tf(base.now_s(self) + period)

    def _publish_status(self) -> None:
        w = self.worker
        no_tf = self.no_tf + self.waiting.dropped
        level = base.OK if w.dropped == 0 and no_tf == 0 else base.WARN
        s = base.diagnostic(
            f"{self.get_name()}: slam",
            level,
            f"{w.done} scans processed, {w.dropped} dropped while busy",
            scans_received=w.received,
            scans_processed=w.done,
            scans_dropped=w.dropped,
            scans_without_tf=no_tf,
            scans_with_older_tf=self.held,
            updates=self.updates,
            busy_s=f"{w.busy_s:.3f}",
        )
        self.status_pub.publish(base.diagnostics([s], base.now_s(self)))

    def close(self) -> None:
        self._run = False
        self.worker.stop()
        w = self.worker
        self.get_logger().info(
            f"{w.received} scans received, {w.done} processed, {w.dropped} dropped while busy,"
            f" {self.no_tf + self.waiting.dropped} without odometry TF"
            f" ({self.held} with the latest, older),"
            f" {self.updates} filter updates"
            f" (median {np.median(self.update_ms) if self.update_ms else 0:.0f} ms);"
            f" worker busy {w.busy_s:.1f} s"
        )
        out = self.p["trajectory_out"]
        if out:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            self.filter.save_trajectory(out)
            self.get_logger().info(f"trajectory written to {out} (the processed scans')")
        if self.p["map_out"]:
            Path(self.p["map_out"]).parent.mkdir(parents=True, exist_ok=True)
            self.filter.save_map(self.p["map_out"])
            self.get_logger().info(f"map written to {self.p['map_out']}")

    def join(self) -> None:
        """After the context is shut down: the TF thread, asleep on a ROS clock that may have
        stopped (/clock ends with the bag), wakes on the shutdown and is joined here. A thread
        left running into interpreter finalization is killed inside rclpy's C++ and aborts
        the process ("terminate called without an active exception")."""
        if self._tf_thread is not None:
            self._tf_thread.join(timeout=5.0)


def main(argv: list[str] | None = None) -> int:
    return base.run_node(SlamNode, argv)
