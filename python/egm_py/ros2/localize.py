"""`egm ros2 localize`: egm's AMCL with nav2_amcl's interface.

The map comes from the `map` topic (nav_msgs/OccupancyGrid, transient local) or, with
`yaml_filename` set, from a map_server YAML. Subscribes `scan` and `initialpose`
(geometry_msgs/PoseWithCovarianceStamped); takes odometry from TF (`odom_frame_id` →
`base_frame_id`) and the laser mount from TF (identity with a warning). Publishes
`amcl_pose` (PoseWithCovarianceStamped), `particle_cloud` (geometry_msgs/PoseArray:
nav2_msgs has no wheel) and `global_frame_id` → `odom_frame_id` on /tf, stamped
`transform_tolerance` ahead as nav2_amcl does. The service `reinitialize_global_localization`
(std_srvs/Empty) spreads the particles over the whole map's free space.

The filter runs off the executor thread; scans arriving while it is busy are dropped and
counted (`~/status`).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from egm_py.ros2 import base, config, core, msgs


class LocalizeNode(Node):
    def __init__(self, name: str = "amcl"):
        super().__init__(name)
        self.p = p = base.declare(self, config.AMCL)
        self.overlay = config.amcl_overlay(p)
        # the filter is built at the first scan (it needs the laser's mount); a bad parameter
        # is refused now, at start-up: the same config on a one-cell map
        core.Localizer(np.zeros((1, 1), np.float32), 1.0, (0.0, 0.0, 0.0), self.overlay, 0)
        self.tf = msgs.TfBuffer()
        self.map = None
        self.amcl: core.Localizer | None = None
        self.pending_pose = None  # (pose, cov) to apply once the filter exists
        self.pending_global = False
        self.map_to_odom = None
        self.no_tf = 0
        self.updates = 0
        if p["set_initial_pose"]:
            self.pending_pose = (
                (p["initial_pose.x"], p["initial_pose.y"], p["initial_pose.yaw"]),
                None,
            )
        self.create_subscription(TFMessage, "/tf", self._on_tf, base.TF)
        self.create_subscription(
            TFMessage, "/tf_static", lambda m: self.tf.add(m, static=True), base.LATCHED
        )
        if p["yaml_filename"]:
            self.map = core.read_map(p["yaml_filename"])
        else:
            self.create_subscription(OccupancyGrid, p["map_topic"], self._on_map, base.LATCHED)
        self.create_subscription(LaserScan, p["scan_topic"], self._on_scan, base.SENSOR)
        self.create_subscription(PoseWithCovarianceStamped, "initialpose", self._on_initialpose, 10)
        self.create_service(Empty, "reinitialize_global_localization", self._on_global)
        self.pose_pub = self.create_publisher(PoseWithCovarianceStamped, "amcl_pose", base.LATCHED)
        self.cloud_pub = self.create_publisher(PoseArray, "particle_cloud", base.SENSOR)
        self.tf_pub = self.create_publisher(TFMessage, "/tf", base.TF)
        self.status_pub = self.create_publisher(base.DiagnosticArray, "~/status", 10)
        self.worker = base.Worker("egm-amcl", self._process, self._error)
        # scans wait for odometry TF at their stamp (as nav2_amcl's tf2 message filter)
        self.waiting = base.TfMessageFilter(
            self, self.tf, p["base_frame_id"], float(p["tf_wait"]), self.worker.submit
        )
        self.create_timer(0.1, self._republish_tf)
        self.create_timer(1.0, self._publish_status, clock=base.WALL)  # on after /clock stops
        self.get_logger().info(
            f"egm localize: {p['scan_topic']} on "
            + (p["yaml_filename"] or p["map_topic"])
            + f" → amcl_pose, {p['global_frame_id']} → {p['odom_frame_id']}"
        )

    def _error(self, e: Exception) -> None:
        self.get_logger().error(f"scan skipped: {e}")

    # executor thread
    def _on_map(self, msg: OccupancyGrid) -> None:
        if self.map is not None and self.p["first_map_only"]:
            return
        self.map = msgs.grid_of(msg)
        self.amcl = None  # rebuilt on the next scan, keeping the pose estimate
        self.get_logger().info(f"map {msg.info.width}×{msg.info.height} received")

    def _on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        p = msg.pose.pose
        c = np.asarray(msg.pose.covariance, dtype=np.float64).reshape(6, 6)
        cov = c[np.ix_([0, 1, 5], [0, 1, 5])]
        if not np.any(cov):
            cov = None
        pose = (p.position.x, p.position.y, msgs.yaw_of(p.orientation))
        self.pending_pose = (pose, cov)
        self.get_logger().info(f"initial pose ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.2f})")

    def _on_global(self, _req, resp):
        self.pending_global = True
        self.get_logger().info("global localization requested")
        return resp

    def _on_tf(self, msg: TFMessage) -> None:
        self.tf.add(msg)
        self.waiting.release()

    def _on_scan(self, msg: LaserScan) -> None:
        if self.map is not None:
            self.waiting.add(msg)

    # worker thread
    def _build(self, frame: str) -> None:
        base_f = self.p["base_frame_id"]
        if frame and frame != base_f and not self.tf.has(frame):
            self.tf.wait_for(frame, 0.0, 1.0)  # a static transform may still be coming
        mount = self.tf.lookup(base_f, frame) if frame and frame != base_f else (0.0, 0.0, 0.0)
        if mount is None:
            mount = (0.0, 0.0, 0.0)
            self.get_logger().warning(f"no transform {base_f} → {frame!r}: laser at the base")
        over = {**self.overlay, "laser_pose": dict(zip(("x", "y", "theta"), mount, strict=True))}
        grid, res, origin = self.map
        old = self.amcl.estimate() if self.amcl is not None else None
        self.amcl = core.Localizer(grid, res, origin, over, int(self.p["seed"]))
        if old is not None and self.pending_pose is None:
            self.pending_pose = old

    def _process(self, msg: LaserScan) -> None:
        scan = msgs.scan_of(msg)
        if self.amcl is None:
            self._build(scan.frame)
        if self.pending_global:
            self.pending_global, self.pending_pose = False, None
            self.amcl.global_localization()
        if self.pending_pose is not None:
            pose, cov = self.pending_pose
            self.pending_pose = None
            self.amcl.set_initial_pose(pose, cov)
        odom_f, base_f = self.p["odom_frame_id"], self.p["base_frame_id"]
        odom = self.tf.lookup(odom_f, base_f, scan.stamp)
        if odom is None:
            self.no_tf += 1
            if self.no_tf in (1, 10, 100, 1000):
                newest = self.tf.latest(base_f)
                self.get_logger().warning(
                    f"no transform {odom_f} → {base_f} at {scan.stamp:.3f} (TF reaches"
                    f" {newest if newest is None else round(newest, 3)}; {self.no_tf} scans)"
                )
            return
        if not self.amcl.update(odom, scan):
            return
        self.updates += 1
        pose, cov = self.amcl.estimate()
        self.map_to_odom = core.compose(pose, core.inverse(odom))
        m = PoseWithCovarianceStamped()
        m.header.stamp = msgs.to_stamp(scan.stamp)
        m.header.frame_id = self.p["global_frame_id"]
        m.pose.pose = msgs.pose_msg(pose)
        c6 = np.zeros((6, 6))
        c6[np.ix_([0, 1, 5], [0, 1, 5])] = cov
        m.pose.covariance = c6.ravel().tolist()
        self.pose_pub.publish(m)
        self.cloud_pub.publish(
            msgs.pose_array(self.amcl.particles(), self.p["global_frame_id"], scan.stamp)
        )
        self._send_tf(scan.stamp + float(self.p["transform_tolerance"]))

    def _send_tf(self, t: float) -> None:
        if self.map_to_odom is None or not self.p["tf_broadcast"]:
            return
        tr = msgs.transform_msg(
            self.p["global_frame_id"], self.p["odom_frame_id"], self.map_to_odom, t
        )
        self.tf_pub.publish(TFMessage(transforms=[tr]))

    def _republish_tf(self) -> None:
        self._send_tf(base.now_s(self) + float(self.p["transform_tolerance"]))

    def _publish_status(self) -> None:
        w = self.worker
        no_tf = self.no_tf + self.waiting.dropped
        ok = self.map is not None and no_tf == 0
        s = base.diagnostic(
            f"{self.get_name()}: localize",
            base.OK if ok else base.WARN,
            "no map yet" if self.map is None else f"{self.updates} filter updates",
            scans_received=w.received,
            scans_processed=w.done,
            scans_dropped=w.dropped,
            scans_without_tf=no_tf,
            updates=self.updates,
        )
        self.status_pub.publish(base.diagnostics([s], base.now_s(self)))

    def close(self) -> None:
        self.worker.stop()
        w = self.worker
        self.get_logger().info(
            f"{w.received} scans received, {w.done} processed, {w.dropped} dropped while busy,"
            f" {self.no_tf + self.waiting.dropped} without odometry TF, {self.updates} updates"
        )


def main(argv: list[str] | None = None) -> int:
    return base.run_node(LocalizeNode, argv)
