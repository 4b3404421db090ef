"""Opening laser logs: CARMEN files (read in Rust) and ROS 1/2 bags (read with the
optional `rosbags` package), both as an `egm_py.LaserLog`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egm_py._egm import LaserLog


def open_log(
    path: str | Path,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    beam_layout: tuple[float, float] | None = None,
) -> LaserLog:
    """A CARMEN log (.clf/.log, optionally gzipped) or a ROS bag (.bag file or a ROS 2
    bag folder). `beam_layout` = (angle_min, angle_increment) replaces a bag's scan
    header (for bags whose header is known to be wrong)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if p.suffix == ".bag" or p.is_dir() or p.suffix in (".db3", ".mcap"):
        return read_bag(p, scan_topic, odom_topic, beam_layout)
    return LaserLog.read_carmen(str(p))


def _yaw(q) -> float:
    return float(np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def read_bag(
    path: Path,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    beam_layout: tuple[float, float] | None = None,
) -> LaserLog:
    """sensor_msgs/LaserScan + nav_msgs/Odometry from a ROS 1 or ROS 2 bag.

    Scans come in acquisition order: by ROS 1 `header.seq` when the bag has it (a bag
    reader yields messages by stamp, and some logs have stamps that run backwards), else
    by stamp. The odometry pose of a scan is that of the latest odometry message at or
    before its stamp; the scan header is the bag's own."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading bags needs the optional package: pip install 'egm[bags]'") from e

    scans, odom = [], []
    header = None
    with AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
        for t in (scan_topic, odom_topic):
            if t not in topics:
                raise ValueError(f"{path}: topic {t!r} not in the bag (topics: {sorted(topics)})")
        conns = [c for c in reader.connections if c.topic in (scan_topic, odom_topic)]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == scan_topic:
                if header is None:
                    header = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
                seq = getattr(msg.header, "seq", None)
                scans.append((seq, _stamp(msg.header), np.asarray(msg.ranges, dtype=np.float32)))
            else:
                p = msg.pose.pose
                odom.append((_stamp(msg.header), p.position.x, p.position.y, _yaw(p.orientation)))
    if not scans:
        raise ValueError(f"{path}: no messages on {scan_topic!r}")
    if len(odom) < 1:
        raise ValueError(f"{path}: no messages on {odom_topic!r}")
    if all(s[0] is not None for s in scans):
        scans.sort(key=lambda s: s[0])
    beams = {len(r) for _, _, r in scans}
    if len(beams) != 1:
        raise ValueError(
            f"{path}: scans on {scan_topic!r} have different beam counts {sorted(beams)}"
        )
    od = np.array(sorted(odom))
    stamps = np.array([s for _, s, _ in scans])
    # The latest odometry at or before each scan (the first one for scans before it).
    latest = np.clip(np.searchsorted(od[:, 0], stamps, side="right") - 1, 0, len(od) - 1)
    pose = od[latest, 1:4]
    ranges = np.stack([r for _, _, r in scans])
    amin, ainc, rmin, rmax = header
    if beam_layout is not None:
        amin, ainc = beam_layout
    return LaserLog.from_arrays(stamps, pose, ranges, amin, ainc, rmin, rmax)
