"""Conversions between ROS 2 messages and egm's arrays, and a small TF buffer.

tf2_ros has no wheel, so the nodes keep the transforms they need themselves: `TfBuffer`
holds the planar (x, y, yaw) part of every transform seen on /tf and /tf_static, with a
time history per edge, and answers `lookup(target, source, t)` by interpolation along the
chain from `source` up to `target`.
"""

from __future__ import annotations

import array
import bisect
import math
import threading
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray, Quaternion, TransformStamped
from nav_msgs.msg import MapMetaData, OccupancyGrid
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

from egm_py.ros2.core import Scan, compose, interpolate


# ----- time and rotations -----
def to_sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def to_stamp(t: float) -> Time:
    sec = math.floor(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Time(sec=int(sec), nanosec=nsec)


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quat_of(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def pose_msg(p) -> Pose:
    m = Pose()
    m.position.x, m.position.y = float(p[0]), float(p[1])
    m.orientation = quat_of(float(p[2]))
    return m


def transform_msg(parent: str, child: str, pose, t: float) -> TransformStamped:
    m = TransformStamped()
    m.header.stamp = to_stamp(t)
    m.header.frame_id = parent
    m.child_frame_id = child
    m.transform.translation.x, m.transform.translation.y = float(pose[0]), float(pose[1])
    m.transform.rotation = quat_of(float(pose[2]))
    return m


def planar(transform) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Transform."""
    tr = transform.translation
    return (tr.x, tr.y, yaw_of(transform.rotation))


def matrix(transform) -> np.ndarray:
    """4×4 homogeneous matrix of a geometry_msgs/Transform."""
    q, t = transform.rotation, transform.translation
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = (t.x, t.y, t.z)
    return m


def xyz_rpy(m: np.ndarray) -> dict:
    """{x, y, z, roll, pitch, yaw} (ZYX Euler angles) of a 4×4 matrix."""
    r = m[:3, :3]
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    x, y, z = (float(v) for v in m[:3, 3])
    return {"x": x, "y": y, "z": z, "roll": roll, "pitch": pitch, "yaw": yaw}


def transform3_msg(parent: str, child: str, mount: dict, t: float) -> TransformStamped:
    """A TransformStamped of a 3D mount {x, y, z, roll, pitch, yaw}."""
    m = TransformStamped()
    m.header.stamp = to_stamp(t)
    m.header.frame_id = parent
    m.child_frame_id = child
    tr = m.transform.translation
    tr.x, tr.y, tr.z = (float(mount.get(k, 0.0)) for k in ("x", "y", "z"))
    cr, sr = math.cos(mount.get("roll", 0.0) / 2), math.sin(mount.get("roll", 0.0) / 2)
    cp, sp = math.cos(mount.get("pitch", 0.0) / 2), math.sin(mount.get("pitch", 0.0) / 2)
    cy, sy = math.cos(mount.get("yaw", 0.0) / 2), math.sin(mount.get("yaw", 0.0) / 2)
    q = m.transform.rotation
    q.w = cr * cp * cy + sr * sp * sy
    q.x = sr * cp * cy - cr * sp * sy
    q.y = cr * sp * cy + sr * cp * sy
    q.z = cr * cp * sy - sr * sp * cy
    return m


# ----- scans -----
def scan_of(msg: LaserScan) -> Scan:
    return Scan(
        np.asarray(msg.ranges, dtype=np.float32),
        float(msg.angle_min),
        float(msg.angle_increment),
        float(msg.range_min),
        float(msg.range_max),
        to_sec(msg.header.stamp),
        msg.header.frame_id,
    )


def scan_msg(scan: Scan, frame: str, t: float | None = None) -> LaserScan:
    m = LaserScan()
    m.header.stamp = to_stamp(scan.stamp if t is None else t)
    m.header.frame_id = frame
    n = len(scan.ranges)
    m.angle_min = float(scan.angle_min)
    m.angle_increment = float(scan.angle_increment)
    m.angle_max = float(scan.angle_min + scan.angle_increment * max(n - 1, 0))
    m.range_min = float(scan.range_min)
    m.range_max = float(scan.range_max)
    m.ranges = array.array("f", np.asarray(scan.ranges, dtype=np.float32).tobytes())
    return m


# ----- point clouds -----
_XYZ = [
    PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
    PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
    PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
]
_NP = {
    PointField.INT8: "i1",
    PointField.UINT8: "u1",
    PointField.INT16: "<i2",
    PointField.UINT16: "<u2",
    PointField.INT32: "<i4",
    PointField.UINT32: "<u4",
    PointField.FLOAT32: "<f4",
    PointField.FLOAT64: "<f8",
}


def cloud_msg(points: np.ndarray, frame: str, t: float, width: int = 0, height: int = 1):
    """An x, y, z float32 PointCloud2; `width` × `height` keeps an organized layout."""
    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    m = PointCloud2()
    m.header.stamp = to_stamp(t)
    m.header.frame_id = frame
    if width * height != len(pts):
        width, height = len(pts), 1
    m.height, m.width = height, width
    m.fields = _XYZ
    m.is_bigendian = False
    m.point_step = 12
    m.row_step = 12 * width
    m.is_dense = bool(np.isfinite(pts).all())
    m.data = array.array("B", pts.tobytes())
    return m


def xyz_of(msg: PointCloud2) -> np.ndarray:
    """(n, 3) float32 of a PointCloud2's x, y, z fields (any other fields skipped)."""
    if msg.is_bigendian:
        raise ValueError("big-endian PointCloud2 is not supported")
    fields = {f.name: f for f in msg.fields}
    missing = [k for k in "xyz" if k not in fields]
    if missing:
        raise ValueError(f"PointCloud2 has no field {missing[0]!r} (fields: {sorted(fields)})")
    dtype = np.dtype(
        {
            "names": list("xyz"),
            "formats": [_NP[fields[k].datatype] for k in "xyz"],
            "offsets": [fields[k].offset for k in "xyz"],
            "itemsize": msg.point_step,
        }
    )
    n = msg.width * msg.height
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if msg.row_step == msg.point_step * msg.width:
        rec = np.frombuffer(buf[: n * msg.point_step].tobytes(), dtype=dtype, count=n)
    else:  # padded rows
        rows = [
            buf[r * msg.row_step : r * msg.row_step + msg.point_step * msg.width]
            for r in range(msg.height)
        ]
        rec = np.frombuffer(np.concatenate(rows).tobytes(), dtype=dtype, count=n)
    out = np.empty((n, 3), dtype=np.float32)
    for i, k in enumerate("xyz"):
        out[:, i] = rec[k]
    return out


# ----- maps -----
def occupancy_msg(grid, resolution, origin, frame: str, t: float):
    """(OccupancyGrid, MapMetaData) of a grid (1 occupied, 0 free, -1 unknown; row 0 at
    the bottom): 100 / 0 / -1 as map_server publishes it."""
    g = np.asarray(grid, dtype=np.float32)
    data = np.where(g < 0, -1, np.clip(np.rint(g * 100.0), 0, 100)).astype(np.int8)
    meta = MapMetaData()
    meta.map_load_time = to_stamp(t)
    meta.resolution = float(resolution)
    meta.height, meta.width = int(g.shape[0]), int(g.shape[1])
    meta.origin = pose_msg(origin)
    m = OccupancyGrid()
    m.header.stamp = to_stamp(t)
    m.header.frame_id = frame
    m.info = meta
    m.data = array.array("b", data.tobytes())  # a list would be checked item by item
    return m, meta


def grid_of(msg: OccupancyGrid):
    """(grid float32 (H, W), resolution, origin) of an OccupancyGrid: -1 unknown, else the
    value / 100."""
    h, w = msg.info.height, msg.info.width
    d = np.asarray(msg.data, dtype=np.int8).reshape(h, w).astype(np.float32)
    grid = np.where(d < 0, -1.0, d / 100.0).astype(np.float32)
    o = msg.info.origin
    return grid, float(msg.info.resolution), (o.position.x, o.position.y, yaw_of(o.orientation))


def pose_array(poses: np.ndarray, frame: str, t: float) -> PoseArray:
    m = PoseArray()
    m.header.stamp = to_stamp(t)
    m.header.frame_id = frame
    m.poses = [pose_msg(p) for p in np.asarray(poses)[:, :3]]
    return m


# ----- TF -----
class TfBuffer:
    """Planar transforms parent→child, `history` seconds of them per edge (static ones
    forever). Thread-safe; `wait_for` blocks until an edge has data at or after a time."""

    def __init__(self, history: float = 30.0):
        self.history = history
        self._parent: dict[str, str] = {}
        self._static: dict[str, tuple] = {}  # child -> pose
        self._static3: dict[str, np.ndarray] = {}  # child -> 4×4 in the parent
        self._dynamic: dict[str, deque] = {}  # child -> deque[(t, pose)], by stamp
        self._last: dict[str, tuple] = {}  # child -> the pose received last
        self._cond = threading.Condition()

    def add(self, msg, static: bool = False) -> None:
        with self._cond:
            for tr in msg.transforms:
                child, parent = tr.child_frame_id.lstrip("/"), tr.header.frame_id.lstrip("/")
                self._parent[child] = parent
                pose = planar(tr.transform)
                if static:
                    self._static[child] = pose
                    self._static3[child] = matrix(tr.transform)
                    continue
                t = to_sec(tr.header.stamp)
                self._last[child] = pose
                q = self._dynamic.setdefault(child, deque())
                if q and t < q[-1][0]:
                    if t < q[0][0]:
                        continue
                    items = list(q)
                    bisect.insort(items, (t, pose), key=lambda e: e[0])
                    q.clear()
                    q.extend(items)
                else:
                    q.append((t, pose))
                while q and q[-1][0] - q[0][0] > self.history:
                    q.popleft()
            self._cond.notify_all()

    def _edge(self, child: str, t: float | None, before: bool = False):
        """The pose of `child` in its parent at t (None: latest), interpolated, or with
        `before` the latest at or before t; None when t lies outside the edge's history
        (with `before`: before its start)."""
        if child in self._static:
            return self._static[child]
        q = self._dynamic.get(child)
        if not q:
            return None
        if t is None:
            return self._last[child]
        if t < q[0][0]:
            return None
        if before:
            return q[bisect.bisect_right(q, t, key=lambda e: e[0]) - 1][1]
        if t > q[-1][0]:
            return None
        k = bisect.bisect_left(q, t, key=lambda e: e[0])
        t1, p1 = q[k]
        if k == 0 or t1 == t:
            return p1
        t0, p0 = q[k - 1]
        return interpolate(p0, p1, (t - t0) / (t1 - t0))

    def lookup(self, target: str, source: str, t: float | None = None, before: bool = False):
        """Pose of `source` in `target` at t (None: as last received), or None if unknown;
        each transform interpolated at t, or with `before` the latest at or before t.
        `target` must be an ancestor of `source` (or equal)."""
        target, source = target.lstrip("/"), source.lstrip("/")
        with self._cond:
            pose = (0.0, 0.0, 0.0)
            frame = source
            for _ in range(64):
                if frame == target:
                    return pose
                e = self._edge(frame, t, before)
                if e is None:
                    return None
                pose = compose(e, pose)
                frame = self._parent[frame]
            return None

    def mount(self, target: str, source: str) -> dict | None:
        """The full 3D pose (x, y, z, roll, pitch, yaw) of `source` in `target` along static
        transforms only (a sensor's mount), or None if there is no such chain."""
        target, source = target.lstrip("/"), source.lstrip("/")
        with self._cond:
            m = np.eye(4)
            frame = source
            for _ in range(64):
                if frame == target:
                    return xyz_rpy(m)
                e = self._static3.get(frame)
                if e is None:
                    return None
                m = e @ m
                frame = self._parent[frame]
            return None

    def latest(self, child: str) -> float | None:
        """Stamp of the newest dynamic transform of `child`."""
        with self._cond:
            q = self._dynamic.get(child.lstrip("/"))
            return q[-1][0] if q else None

    def wait_for(self, child: str, t: float, timeout: float) -> bool:
        """Blocks up to `timeout` s until `child`'s edge is static or has data at ≥ t."""

        def ready():
            if child in self._static:
                return True
            q = self._dynamic.get(child)
            return bool(q) and q[-1][0] >= t

        with self._cond:
            return self._cond.wait_for(ready, timeout)

    def has(self, child: str) -> bool:
        with self._cond:
            return child.lstrip("/") in self._parent
