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
    fov_deg: float = 180.0,
) -> LaserLog:
    """A CARMEN log (.clf/.log, optionally gzipped) or a ROS bag (.bag file, a ROS 2 bag
    folder or a bare ROS 2 .mcap file). `beam_layout` = (angle_min, angle_increment)
    replaces a bag's scan headers (for bags whose header is known to be wrong). `fov_deg`
    is the field of view of a CARMEN log's FLASER scans, which the log does not record
    (ROBOTLASER1 lines and bags carry their own layout). Every scan keeps its own layout:
    beam counts and angles may change within a log."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if p.suffix == ".bag" or p.is_dir() or p.suffix in (".db3", ".mcap"):
        return read_bag(p, scan_topic, odom_topic, beam_layout)
    return LaserLog.read_carmen(str(p), fov_deg=fov_deg)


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
    """sensor_msgs/LaserScan + nav_msgs/Odometry from a ROS 1 bag, a ROS 2 bag folder
    (metadata.yaml with sqlite3 or mcap storage, or a file inside it) or a bare ROS 2
    .mcap file.

    Messages are taken in acquisition order: for a ROS 1 bag and a bare MCAP file the order
    in which they were written (a bag reader yields them by stamp, and some logs have
    stamps that run backwards), for a ROS 2 bag folder by stamp. Each scan gets the pose of
    the latest odometry message before it in that order, as CARMEN's FLASER lines carry
    it. Each scan keeps its own header (beam count, angles, range limits) unless
    `beam_layout` replaces the angles of all of them."""
    path = Path(path)
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        if (path.parent / "metadata.yaml").exists():
            path = path.parent  # a storage file of a ROS 2 bag: read the bag
        elif path.suffix == ".db3":
            raise ValueError(f"{path}: a ROS 2 .db3 file is read with its bag folder")
    if path.suffix == ".mcap" and path.is_file():
        messages = _mcap_messages(path, (scan_topic, odom_topic))
    else:
        messages = _rosbags_messages(path, (scan_topic, odom_topic))
    return _pair_scans(path, messages, scan_topic, odom_topic, beam_layout)


def _check_topics(path: Path, wanted, topics) -> None:
    for t in wanted:
        if t not in topics:
            raise ValueError(f"{path}: topic {t!r} not in the bag (topics: {sorted(topics)})")


def _rosbags_messages(path: Path, topics: tuple[str, str]):
    """(topic, message) of a ROS 1 bag or ROS 2 bag folder, in acquisition order."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading bags needs the optional package: pip install 'egm[bags]'") from e

    with AnyReader([path]) as reader:
        _check_topics(path, topics, {c.topic for c in reader.connections})
        conns = [c for c in reader.connections if c.topic in topics]
        messages = list(reader.messages(connections=conns))
        for k in _write_order(reader, conns, len(messages)):
            conn, _t, raw = messages[k]
            yield conn.topic, reader.deserialize(raw, conn.msgtype)


def _mcap_messages(path: Path, topics: tuple[str, str]):
    """(topic, message) of a bare ROS 2 MCAP file (CDR, ros2msg schemas), in write order."""
    try:
        from mcap.reader import make_reader
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading MCAP needs: pip install 'egm[bags,export]'") from e

    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is not None:
            _check_topics(path, topics, {c.topic for c in summary.channels.values()})
        store = get_typestore(Stores.EMPTY)
        known: set[int] = set()
        for schema, channel, message in reader.iter_messages(
            topics=list(topics), log_time_order=False
        ):
            if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                raise ValueError(
                    f"{path}: topic {channel.topic!r} is {channel.message_encoding!r} with schema"
                    f" encoding {getattr(schema, 'encoding', None)!r}; expected ROS 2"
                    " (cdr, ros2msg)"
                )
            if schema.id not in known:
                store.register(get_types_from_msg(schema.data.decode(), schema.name))
                known.add(schema.id)
            yield channel.topic, store.deserialize_cdr(message.data, schema.name)


def _pair_scans(path: Path, messages, scan_topic, odom_topic, beam_layout) -> LaserLog:
    """Scans of `messages` ((topic, message) in acquisition order), each with the latest
    odometry pose before it (scans before the first odometry take that first pose)."""
    scans = []
    last_odom = None
    for topic, msg in messages:
        if topic == scan_topic:
            header = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
            ranges = np.asarray(msg.ranges, dtype=np.float32)
            scans.append([_stamp(msg.header), last_odom, ranges, header])
        elif topic == odom_topic:
            p = msg.pose.pose
            last_odom = (p.position.x, p.position.y, _yaw(p.orientation))
            for sc in scans:
                if sc[1] is None:
                    sc[1] = last_odom
    if not scans:
        raise ValueError(f"{path}: no messages on {scan_topic!r}")
    if last_odom is None:
        raise ValueError(f"{path}: no messages on {odom_topic!r}")
    stamps = np.array([s[0] for s in scans])
    pose = np.array([s[1] for s in scans], dtype=float)
    ranges = [s[2] for s in scans]
    header = np.array([s[3] for s in scans], dtype=np.float32)
    amin, ainc, rmin, rmax = header.T
    if beam_layout is not None:
        amin = np.full(len(scans), beam_layout[0], dtype=np.float32)
        ainc = np.full(len(scans), beam_layout[1], dtype=np.float32)
    return LaserLog.from_arrays(stamps, pose, ranges, amin, ainc, rmin, rmax)
