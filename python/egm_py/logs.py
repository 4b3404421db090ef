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


def _write_order(reader, conns, n: int) -> list[int]:
    """Indices into `reader.messages(conns)` (stamp order) in the order the messages were
    written. ROS 1 bags index each message by (stamp, chunk, offset); the stamp order is
    that index sorted, so sorting it by (chunk, offset) instead gives the write order.
    Other bags keep the stamp order."""
    ros1 = [r for r in getattr(reader, "readers", []) if hasattr(r, "indexes")]
    if len(ros1) != 1:
        return list(range(n))
    ids = {c.id for c in conns}
    entries = sorted(e for cid, idx in ros1[0].indexes.items() if cid in ids for e in idx)
    if len(entries) != n:
        return list(range(n))
    return sorted(range(n), key=lambda k: (entries[k].chunk_pos, entries[k].offset))


def read_bag(
    path: Path,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    beam_layout: tuple[float, float] | None = None,
) -> LaserLog:
    """sensor_msgs/LaserScan + nav_msgs/Odometry from a ROS 1 or ROS 2 bag.

    Messages are taken in acquisition order: for a ROS 1 bag the order in which they were
    written (a bag reader yields them by stamp, and some logs have stamps that run
    backwards), else by stamp. Each scan gets the pose of the latest odometry message
    before it in that order, as CARMEN's FLASER lines carry it. The scan header is the
    bag's own unless `beam_layout` replaces it."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading bags needs the optional package: pip install 'egm[bags]'") from e

    scans, header = [], None
    last_odom = None
    with AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
        for t in (scan_topic, odom_topic):
            if t not in topics:
                raise ValueError(f"{path}: topic {t!r} not in the bag (topics: {sorted(topics)})")
        conns = [c for c in reader.connections if c.topic in (scan_topic, odom_topic)]
        messages = list(reader.messages(connections=conns))
        for k in _write_order(reader, conns, len(messages)):
            conn, _t, raw = messages[k]
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == scan_topic:
                if header is None:
                    header = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
                ranges = np.asarray(msg.ranges, dtype=np.float32)
                scans.append([_stamp(msg.header), last_odom, ranges])
            else:
                p = msg.pose.pose
                last_odom = (p.position.x, p.position.y, _yaw(p.orientation))
                # Scans before the first odometry message take that first pose.
                for sc in scans:
                    if sc[1] is None:
                        sc[1] = last_odom
    if not scans:
        raise ValueError(f"{path}: no messages on {scan_topic!r}")
    if last_odom is None:
        raise ValueError(f"{path}: no messages on {odom_topic!r}")
    beams = {len(r) for _, _, r in scans}
    if len(beams) != 1:
        raise ValueError(
            f"{path}: scans on {scan_topic!r} have different beam counts {sorted(beams)}"
        )
    stamps = np.array([s for s, _, _ in scans])
    pose = np.array([o for _, o, _ in scans], dtype=float)
    ranges = np.stack([r for _, _, r in scans])
    amin, ainc, rmin, rmax = header
    if beam_layout is not None:
        amin, ainc = beam_layout
    return LaserLog.from_arrays(stamps, pose, ranges, amin, ainc, rmin, rmax)
