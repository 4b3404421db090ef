"""`egm export`: a recorded run as one MCAP file with standard ROS 2 messages (CDR,
ros2msg schemas), which Foxglove opens. Topics: /scan (sensor_msgs/msg/LaserScan, the
merged scan in base_link), /odom (nav_msgs/msg/Odometry), /map (nav_msgs/msg/OccupancyGrid
snapshots), /ground_truth and /estimate (geometry_msgs/msg/PoseStamped in map),
/particlecloud (geometry_msgs/msg/PoseArray) and /tf (tf2_msgs/msg/TFMessage:
map -> odom -> base_link).

Needs the optional packages `mcap` and `rosbags` (pip install 'egm[export]')."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from egm_py.geometry import Pose2
from egm_py.recording import Recording, phase_offsets

#: Topic -> ROS 2 message type of an exported run.
TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/ground_truth": "geometry_msgs/msg/PoseStamped",
    "/estimate": "geometry_msgs/msg/PoseStamped",
    "/particlecloud": "geometry_msgs/msg/PoseArray",
    "/tf": "tf2_msgs/msg/TFMessage",
}


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("MCAP needs the optional packages: pip install 'egm[export]'") from e
    return get_typestore(Stores.ROS2_JAZZY)


class Ros2Messages:
    """Builds ROS 2 message objects (rosbags types); every stamp is in seconds."""

    def __init__(self):
        self.ts = _typestore()
        self.t = self.ts.types

    def serialize(self, msg) -> bytes:
        return self.ts.serialize_cdr(msg, msg.__msgtype__)

    def header(self, stamp: float, frame: str):
        sec = math.floor(stamp)
        nsec = min(int(round((stamp - sec) * 1e9)), 999_999_999)
        t = self.t
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
        )

    def quaternion(self, theta: float):
        return self.t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)
        )

    def pose(self, x: float, y: float, theta: float):
        t = self.t
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=self.quaternion(float(theta)),
        )

    def laser_scan(
        self,
        stamp: float,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        ranges: np.ndarray,
        frame: str = "base_link",
        scan_time: float = 0.0,
    ):
        r = np.asarray(ranges, dtype=np.float32)
        return self.t["sensor_msgs/msg/LaserScan"](
            header=self.header(stamp, frame),
            angle_min=float(angle_min),
            angle_max=float(angle_min + angle_increment * (len(r) - 1)),
            angle_increment=float(angle_increment),
            time_increment=0.0,
            scan_time=float(scan_time),
            range_min=float(range_min),
            range_max=float(range_max),
            ranges=r,
            intensities=np.zeros(0, dtype=np.float32),
        )

    def log_items(self, log, n: int, beam_stride: int = 1, range_limits=None) -> list:
        """The first `n` scans of a `LaserLog` with their odometry as (topic, stamp s,
        message), `/odom` written before its `/scan`: a bag's content for tests and seeds.
        `beam_stride` keeps every k-th beam (smaller messages); `range_limits` (min, max)
        replaces the scans' own."""
        out = []
        for i in range(n):
            s = log.scan(i)
            t = s.stamp
            out.append(("/odom", t, self.odometry(t, tuple(log.odom[i]))))
            r = np.ascontiguousarray(s.ranges[::beam_stride], dtype=np.float32)
            lo, hi = range_limits if range_limits is not None else (s.range_min, s.range_max)
            scan = self.laser_scan(t, s.angle_min, s.angle_increment * beam_stride, lo, hi, r)
            out.append(("/scan", t, scan))
        return out

    def odometry(self, stamp: float, pose, twist=(0.0, 0.0, 0.0)):
        """`pose` (x, y, θ) of base_link in odom; `twist` (vx, vy, ω) in base_link."""
        t = self.t
        cov = np.zeros(36, dtype=np.float64)
        v3 = t["geometry_msgs/msg/Vector3"]
        return t["nav_msgs/msg/Odometry"](
            header=self.header(stamp, "odom"),
            child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(*pose), covariance=cov),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](
                    linear=v3(x=float(twist[0]), y=float(twist[1]), z=0.0),
                    angular=v3(x=0.0, y=0.0, z=float(twist[2])),
                ),
                covariance=cov,
            ),
        )

    def pose_stamped(self, stamp: float, pose, frame: str = "map"):
        return self.t["geometry_msgs/msg/PoseStamped"](
            header=self.header(stamp, frame), pose=self.pose(*pose)
        )

    def pose_array(self, stamp: float, poses: np.ndarray, frame: str = "map"):
        return self.t["geometry_msgs/msg/PoseArray"](
            header=self.header(stamp, frame),
            poses=[self.pose(p[0], p[1], p[2]) for p in poses],
        )

    def occupancy_grid(self, stamp: float, cells: np.ndarray, resolution: float, origin):
        """`cells` uint8 (H, W) percent with 255 unknown, row 0 = bottom (as ROS)."""
        t = self.t
        h, w = cells.shape
        data = np.where(cells == 255, -1, cells).astype(np.int8).ravel()
        return t["nav_msgs/msg/OccupancyGrid"](
            header=self.header(stamp, "map"),
            info=t["nav_msgs/msg/MapMetaData"](
                map_load_time=self.header(stamp, "").stamp,
                resolution=float(resolution),
                width=w,
                height=h,
                origin=self.pose(*origin),
            ),
            data=data,
        )

    def tf(self, stamp: float, transforms):
        """`transforms`: (parent, child, (x, y, θ)) triples."""
        t = self.t
        items = [
            t["geometry_msgs/msg/TransformStamped"](
                header=self.header(stamp, parent),
                child_frame_id=child,
                transform=t["geometry_msgs/msg/Transform"](
                    translation=t["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0),
                    rotation=self.quaternion(float(th)),
                ),
            )
            for parent, child, (x, y, th) in transforms
        ]
        return t["tf2_msgs/msg/TFMessage"](transforms=items)


class Ros2McapWriter:
    """Writes ROS 2 messages (CDR, ros2msg schemas) to one MCAP file. `msgs` builds them."""

    def __init__(self, path: str | Path):
        try:
            from mcap.writer import Writer
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("MCAP needs the optional package: pip install 'egm[export]'") from e
        self.msgs = Ros2Messages()
        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="ros2", library="egm")
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def _channel(self, topic: str, msgtype: str) -> int:
        if topic not in self._channels:
            text, _ = self.msgs.ts.generate_msgdef(msgtype, ros_version=2)
            sid = self._writer.register_schema(name=msgtype, encoding="ros2msg", data=text.encode())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=sid
            )
            self.counts[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, stamp: float, msg) -> None:
        """Writes `msg` on `topic` with log and publish time `stamp` (s)."""
        cid = self._channel(topic, msg.__msgtype__)
        ns = int(round(stamp * 1e9))
        data = self.msgs.serialize(msg)
        self._writer.add_message(channel_id=cid, log_time=ns, data=data, publish_time=ns)
        self.counts[topic] += 1

    def close(self) -> None:
        if not self._file.closed:
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> Ros2McapWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _twists(t: np.ndarray, odom: np.ndarray) -> np.ndarray:
    """(vx, vy, ω) in base_link from successive odometry poses (backward differences)."""
    out = np.zeros((len(t), 3))
    if len(t) < 2:
        return out
    dt = np.diff(t)
    dt[dt <= 0] = np.inf
    d = np.diff(odom, axis=0)
    th = odom[:-1, 2]
    c, s = np.cos(th), np.sin(th)
    out[1:, 0] = (c * d[:, 0] + s * d[:, 1]) / dt
    out[1:, 1] = (-s * d[:, 0] + c * d[:, 1]) / dt
    out[1:, 2] = ((d[:, 2] + np.pi) % (2 * np.pi) - np.pi) / dt
    return out


def export_mcap(rec: Recording, path: str | Path) -> dict[str, int]:
    """Writes `rec` as MCAP; returns the message count per topic. Phases follow each other
    on one clock (see `recording.phase_offsets`)."""
    offsets = phase_offsets(rec)
    rmin = float(rec.meta.get("range_min", 0.0))
    with Ros2McapWriter(path) as w:
        m = w.msgs
        for name, ph in rec.phases.items():
            off = offsets[name]
            rmax = rec.meta.get("range_max")
            if rmax is None:  # the largest finite reading, when the run did not say
                finite = ph.ranges[np.isfinite(ph.ranges)]
                rmax = float(finite.max()) if finite.size else 0.0
            period = float(np.median(np.diff(ph.t))) if len(ph.t) > 1 else 0.0
            twists = _twists(ph.t, ph.odom)
            for i, t in enumerate(ph.t + off):
                amin, ainc = ph.scan_angles[i]
                odom = tuple(ph.odom[i])
                map_odom = tuple(Pose2(*ph.estimate[i]) * Pose2(*odom).inverse())
                w.write(
                    "/scan",
                    t,
                    m.laser_scan(t, amin, ainc, rmin, rmax, ph.ranges[i], scan_time=period),
                )
                w.write("/odom", t, m.odometry(t, odom, twists[i]))
                w.write("/ground_truth", t, m.pose_stamped(t, ph.truth[i]))
                w.write("/estimate", t, m.pose_stamped(t, ph.estimate[i]))
                tf = [("map", "odom", map_odom), ("odom", "base_link", odom)]
                w.write("/tf", t, m.tf(t, tf))
            # Snapshots after the ticks: MCAP readers order messages by log time.
            for k, t in enumerate(ph.map_t + off):
                grid = m.occupancy_grid(t, ph.map_cells(k), ph.map_resolution[k], ph.map_origin[k])
                w.write("/map", t, grid)
            for k, t in enumerate(ph.particle_t + off):
                w.write("/particlecloud", t, m.pose_array(t, ph.particles(k)))
        return dict(w.counts)
