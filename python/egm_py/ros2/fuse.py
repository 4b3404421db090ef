"""`egm ros2 fuse`: pointcloud_to_laserscan and the fault-tolerant scan merger in one node.

Inputs by parameter: `laser_inputs` (sensor_msgs/LaserScan topics) and `cloud_inputs`
(sensor_msgs/PointCloud2 topics, projected into the `min_height`..`max_height` band of
`target_frame`). Each input's mount comes from TF (`target_frame` → its header frame, static
transforms; identity with a warning after `tf_wait` s without one). Every `scan_time` s one
merged 360° `scan` (LaserScan in `target_frame`) goes out, motion-compensated with the
`odom_frame` → `target_frame` odometry on /tf. `~/status` (diagnostic_msgs/DiagnosticArray,
once a second) holds one status per input — OK, or a named ERROR/WARN when it went silent
(stale), never sent, or sent garbage — and the merged output goes on with the others.

Each input is projected on a thread of its own (a mailbox of one: a message arriving while
the previous one is still being projected is dropped and counted).
"""

from __future__ import annotations

import json
import math
import time

from rclpy.node import Node
from sensor_msgs.msg import LaserScan, PointCloud2
from tf2_msgs.msg import TFMessage

from egm_py.ros2 import base, config, core, msgs


class FuseNode(Node):
    def __init__(self, name: str = "egm_fuse"):
        super().__init__(name)
        self.p = p = base.declare(self, config.FUSE)
        self.lasers = [t for t in p["laser_inputs"] if t]
        self.clouds = [t for t in p["cloud_inputs"] if t]
        if not self.lasers and not self.clouds:
            raise ValueError("fuse: no inputs (set laser_inputs and/or cloud_inputs)")
        self.filters = json.loads(p["filters"]) if p["filters"] else None
        if self.filters is not None and not isinstance(self.filters, list):
            raise ValueError(f"filters = {p['filters']!r}: expected a JSON list of filter dicts")
        n = round((p["angle_max"] - p["angle_min"]) / p["angle_increment"])
        cfg = {
            "angle_min": float(p["angle_min"]),
            "angle_increment": float(p["angle_increment"]),
            "range_min": float(p["range_min"]),
            "range_max": float(p["output_range_max"]),
            "use_inf": bool(p["use_inf"]),
            "inf_epsilon": float(p["inf_epsilon"]),
        }
        if n < 1:
            raise ValueError("fuse: angle_max must exceed angle_min by one angle_increment")
        self.merger = core.Merger(cfg)
        self.tf = msgs.TfBuffer()
        self.registered: dict[str, bool] = {}
        self.first_seen: dict[str, float] = {}
        self.workers: dict[str, base.Worker] = {}
        self.last_odom = -math.inf
        self.published = 0

        self.create_subscription(TFMessage, "/tf", self._on_tf, base.TF)
        self.create_subscription(
            TFMessage, "/tf_static", lambda m: self.tf.add(m, static=True), base.LATCHED
        )
        for topic in self.lasers:
            self._input(topic, LaserScan, self._laser)
        for topic in self.clouds:
            self._input(topic, PointCloud2, self._cloud)
        self.scan_pub = self.create_publisher(LaserScan, "scan", base.SENSOR)
        self.status_pub = self.create_publisher(base.DiagnosticArray, "~/status", 10)
        self.merge_worker = base.Worker("egm-fuse-merge", self._merge, self._error)
        self.create_timer(float(p["scan_time"]), lambda: self.merge_worker.submit(True))
        self.create_timer(1.0, self._publish_status, clock=base.WALL)  # on after /clock stops
        self.get_logger().info(
            f"egm fuse: {len(self.lasers)} LaserScan + {len(self.clouds)} PointCloud2 inputs"
            f" → scan ({n} beams in {p['target_frame']})"
        )

    def _input(self, topic: str, msg_type, work) -> None:
        w = base.Worker(f"egm-fuse-{topic}", lambda m, t=topic: work(t, m), self._error)
        self.workers[topic] = w
        self.create_subscription(msg_type, topic, w.submit, base.SENSOR)

    def _error(self, e: Exception) -> None:
        self.get_logger().error(str(e))

    def _on_tf(self, msg: TFMessage) -> None:
        self.tf.add(msg)
        odom_f, base_f = self.p["odom_frame"], self.p["target_frame"]
        for tr in msg.transforms:
            if tr.child_frame_id.lstrip("/") == base_f and tr.header.frame_id.lstrip("/") == odom_f:
                t = msgs.to_sec(tr.header.stamp)
                if t > self.last_odom:
                    self.merger.odometry(t, msgs.planar(tr.transform))
                    self.last_odom = t

    def _ready(self, topic: str, frame: str, kind: str) -> bool:
        """Registers the input with its mount once TF has it (or `tf_wait` passed)."""
        if topic in self.registered:
            return True
        target = self.p["target_frame"]
        mount = self.tf.mount(target, frame) if frame and frame != target else None
        if mount is None and frame and frame != target:
            first = self.first_seen.setdefault(topic, time.monotonic())
            if time.monotonic() - first < float(self.p["tf_wait"]):
                return False
            self.get_logger().warning(
                f"{topic}: no static transform {target} → {frame!r}; taken as identity"
            )
        mount = mount or {"x": 0.0, "y": 0.0, "z": 0.0, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}
        timeout = float(self.p["timeout"])
        if kind == "laser":
            self.merger.add_laser(topic, mount, timeout, self.filters)
        else:
            proj = {
                k: self.p[k]
                for k in (
                    "min_height",
                    "max_height",
                    "range_min",
                    "range_max",
                    "angle_min",
                    "angle_max",
                    "angle_increment",
                    "use_inf",
                    "inf_epsilon",
                )
            }
            self.merger.add_cloud(topic, mount, proj, timeout, self.filters)
        self.registered[topic] = True
        return True

    # input threads
    def _laser(self, topic: str, msg: LaserScan) -> None:
        if self._ready(topic, msg.header.frame_id, "laser"):
            self.merger.scan_in(topic, msgs.scan_of(msg))

    def _cloud(self, topic: str, msg: PointCloud2) -> None:
        if self._ready(topic, msg.header.frame_id, "cloud"):
            self.merger.cloud_in(topic, msgs.xyz_of(msg), msgs.to_sec(msg.header.stamp))

    # merge thread
    def _merge(self, _item) -> None:
        if not self.registered:
            return
        now = base.now_s(self)
        scan = self.merger.merge(now, float(self.p["range_min"]), float(self.p["output_range_max"]))
        if scan.stamp <= 0 or not math.isfinite(scan.stamp):
            return  # nothing merged yet
        self.scan_pub.publish(msgs.scan_msg(scan, self.p["target_frame"]))
        self.published += 1

    def _publish_status(self) -> None:
        now = base.now_s(self)
        known = {s["id"]: s for s in self.merger.status()} if self.registered else {}
        out = []
        for topic, w in self.workers.items():
            s = known.get(topic)
            counts = {"messages": w.received, "dropped_busy": w.dropped}
            if s is None:
                level, text = base.WARN, "no data yet" if w.received == 0 else "waiting for TF"
            else:
                counts.update(used=s["used"], rejected=s["rejected"], last_stamp=s["last_stamp"])
                state = s["state"]
                if state == "ok":
                    level, text = base.OK, "ok"
                elif state == "stale":
                    level, text = base.ERROR, f"stale: silent for {s['age']:.2f} s"
                elif state == "no_data":
                    level, text = base.WARN, "no data yet"
                else:
                    level, text = base.ERROR, f"garbage: {s.get('reason', '')}"
            out.append(base.diagnostic(f"{self.get_name()}: {topic}", level, text, topic, **counts))
        bad = [o.hardware_id for o in out if o.level != base.OK]
        summary = base.diagnostic(
            f"{self.get_name()}: merged scan",
            base.OK if not bad else base.WARN,
            "all inputs ok" if not bad else "degraded: " + ", ".join(bad),
            "scan",
            published=self.published,
        )
        self.status_pub.publish(base.diagnostics([summary, *out], now))

    def close(self) -> None:
        for w in (*self.workers.values(), self.merge_worker):
            w.stop()


def main(argv: list[str] | None = None) -> int:
    return base.run_node(FuseNode, argv)
