"""Opening laser logs: CARMEN files (read in Rust) and ROS 1/2 bags (read with the
optional `rosbags` package), both as an `egm_py.LaserLog`."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from egm_py._egm import LaserLog

#: Message types the bag reader accepts on the scan and odometry topics.
SCAN_TYPES = ("sensor_msgs/msg/LaserScan",)
ODOM_TYPES = ("nav_msgs/msg/Odometry",)
#: The most memory (MiB) a bag's scans may take once read (the scans are held in memory
#: as one float32 array); `EGM_MEMORY_LIMIT_MIB` overrides it.
DEFAULT_MEMORY_LIMIT_MIB = 4096.0
_ROS1_MAGIC = b"#ROSBAG V2.0"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def memory_limit_mib() -> float:
    """The memory bound of log reading (MiB): `EGM_MEMORY_LIMIT_MIB` or the default."""
    raw = os.environ.get("EGM_MEMORY_LIMIT_MIB", "")
    try:
        v = float(raw) if raw else DEFAULT_MEMORY_LIMIT_MIB
    except ValueError:
        raise ValueError(f"EGM_MEMORY_LIMIT_MIB={raw!r}: not a number") from None
    if not (v > 0 and np.isfinite(v)):
        raise ValueError(f"EGM_MEMORY_LIMIT_MIB={raw!r}: must be > 0")
    return v


def _sniff(p: Path) -> str:
    """ "ros1", "mcap", "gzip" or "text" from a file's first bytes."""
    try:
        with p.open("rb") as f:
            head = f.read(16)
    except OSError as e:
        raise OSError(f"{p}: cannot read ({e.strerror or e})") from None
    if head.startswith(_ROS1_MAGIC):
        return "ros1"
    if head.startswith(_MCAP_MAGIC):
        return "mcap"
    if head.startswith(b"\x1f\x8b"):
        return "gzip"
    return "text"


def open_log(
    path: str | Path,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    beam_layout: tuple[float, float] | None = None,
    fov_deg: float = 180.0,
    repair_odometry: bool = True,
    laser_time_offset: float | None = None,
) -> LaserLog:
    """A CARMEN log (.clf/.log, optionally gzipped) or a ROS bag (.bag file, a ROS 2 bag
    folder or a bare ROS 2 .mcap file; recognised by content, whatever the name).
    `beam_layout` = (angle_min, angle_increment) replaces a bag's scan headers (for bags
    whose header is known to be wrong). `fov_deg` is the field of view of a CARMEN log's
    FLASER scans, which the log does not record (ROBOTLASER1 lines and bags carry their
    own layout). Every scan keeps its own layout: beam counts and angles may change
    within a log. `repair_odometry`: a CARMEN log whose odometry wrote reversals as
    forward travel (its poses against its own velocities) is rebuilt, and one whose scans
    carry held odometry samples (the ODOM line before each scan) takes the odometry
    interpolated at each scan's stamp; False keeps it as written. Scans that take the
    odometry at their stamps take it at `stamp + laser_time_offset` (s): None measures the
    laser's lag behind the odometry from the scans' own turns and applies it when clearly
    nonzero (`odometry_info()`'s `time_offset`); 0 keeps the stamps."""
    from egm_py.atomic import check_input

    p = check_input(path, "log", kind="any")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            raise ValueError(
                f"{p}: is a directory but not a ROS 2 bag folder (no metadata.yaml); give a"
                " log file, a ROS 1 .bag, a .mcap or a ROS 2 bag folder"
            )
        return read_bag(p, scan_topic, odom_topic, beam_layout, repair_odometry, laser_time_offset)
    kind = _sniff(p)
    if kind in ("ros1", "mcap") or p.suffix in (".bag", ".db3", ".mcap"):
        if p.suffix == ".bag" and kind not in ("ros1",):
            raise ValueError(f"{p}: not a ROS 1 bag (no '#ROSBAG V2.0' header)")
        if p.suffix == ".mcap" and kind != "mcap" and not (p.parent / "metadata.yaml").exists():
            raise ValueError(f"{p}: not an MCAP file (no MCAP magic)")
        return read_bag(p, scan_topic, odom_topic, beam_layout, repair_odometry, laser_time_offset)
    return LaserLog.read_carmen(
        str(p),
        fov_deg=fov_deg,
        memory_limit_mib=memory_limit_mib(),
        repair_odometry=repair_odometry,
        laser_time_offset=laser_time_offset,
    )


def stamp_report(stamps) -> dict:
    """How a log's scan stamps run, for run.json: how many go backwards or repeat (and the
    first such scan), and the span the forward steps cover (s). Scans are processed in
    the order given whatever their stamps; these counts say when that order is suspect."""
    t = np.asarray(stamps, dtype=float)
    d = np.diff(t)
    back, rep = np.flatnonzero(d < 0), np.flatnonzero(d == 0)
    return {
        "backwards": int(back.size),
        "repeated": int(rep.size),
        "first_backwards_scan": int(back[0] + 1) if back.size else None,
        "first_repeated_scan": int(rep[0] + 1) if rep.size else None,
        "forward_span_s": float(d[d > 0].sum()) if d.size else 0.0,
        "handling": "processed in file order; the span and real-time factor count forward steps",
    }


def _yaw(q) -> float:
    """Yaw of a quaternion of any scale (the form without the unit-norm assumption)."""
    return float(
        np.arctan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)
    )


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def write_order(reader, conns, n: int) -> list[int]:
    """Indices into `reader.messages(conns)` (a rosbags AnyReader's stamp order) in the
    order the messages were written. ROS 1 bags index each message by (stamp, chunk,
    offset); the stamp order is that index sorted, so sorting it by (chunk, offset) instead
    gives the write order. Other bags keep the stamp order. Logs converted from CARMEN have
    stamps that run backwards in places: in write order they are read as `egm slam` and the
    ROS 2 replay (`egm_py.ros2.replay`) both see them."""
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
    repair_odometry: bool = True,
    laser_time_offset: float | None = None,
) -> LaserLog:
    """sensor_msgs/LaserScan + nav_msgs/Odometry from a ROS 1 bag, a ROS 2 bag folder
    (metadata.yaml with sqlite3 or mcap storage, or a file inside it) or a bare ROS 2
    .mcap file.

    Messages are taken in acquisition order: for a ROS 1 bag and a bare MCAP file the order
    in which they were written (a bag reader yields them by stamp, and some logs have
    stamps that run backwards), for a ROS 2 bag folder by stamp. Each scan gets the pose of
    the latest odometry message before it in that order, as CARMEN's FLASER lines carry
    it; when both streams' header stamps run forward, the odometry interpolated at the
    scan's stamp instead, as tf gives it (`repair_odometry=False` keeps the latest
    message; `odometry_info()` says which), and at `stamp + laser_time_offset` (None:
    measured, see `open_log`). Each scan keeps its own header (beam count,
    angles, range limits) unless `beam_layout` replaces the angles of all of them."""
    path = Path(path)
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        if (path.parent / "metadata.yaml").exists():
            path = path.parent  # a storage file of a ROS 2 bag: read the bag
        elif path.suffix == ".db3":
            raise ValueError(f"{path}: a ROS 2 .db3 file is read with its bag folder")
    if scan_topic == odom_topic:
        raise ValueError(f"--scan-topic and --odom-topic are both {scan_topic!r}")
    try:
        if path.suffix == ".mcap" and path.is_file() or (path.is_file() and _sniff(path) == "mcap"):
            messages = _mcap_messages(path, (scan_topic, odom_topic))
        else:
            messages = _rosbags_messages(path, (scan_topic, odom_topic))
        return _pair_scans(
            path,
            messages,
            scan_topic,
            odom_topic,
            beam_layout,
            repair_odometry,
            laser_time_offset,
        )
    except (OSError, ImportError):
        raise
    except ValueError as e:
        if str(path) in str(e):
            raise  # ours: it names the bag already
        raise ValueError(
            f"{path}: cannot read the bag ({type(e).__name__}: {' '.join(str(e).split())})"
            " - truncated, damaged or of an unsupported version?"
        ) from e
    except MemoryError:
        raise ValueError(
            f"{path}: cannot read the bag (a length field asks for more memory than there"
            " is) - damaged or truncated?"
        ) from None
    except Exception as e:  # noqa: BLE001 - the readers' own errors, struct/KeyError on damage
        raise ValueError(
            f"{path}: cannot read the bag ({type(e).__name__}: {' '.join(str(e).split())})"
            " - truncated, damaged or of an unsupported version?"
        ) from e


def _check_topics(path: Path, wanted, types: dict[str, str]) -> None:
    """Both topics exist and carry the expected types (`types`: topic → message type)."""
    expect = {wanted[0]: SCAN_TYPES, wanted[1]: ODOM_TYPES}
    for t, ok in expect.items():
        if t not in types:
            raise ValueError(f"{path}: topic {t!r} not in the bag (topics: {sorted(types)})")
        if types[t] not in ok:
            role = "scan" if ok is SCAN_TYPES else "odometry"
            fitting = sorted(k for k, v in types.items() if v in ok)
            raise ValueError(
                f"{path}: topic {t!r} is {types[t]}, not a {role} topic ({ok[0]});"
                f" {role} topics in the bag: {fitting or 'none'}"
            )


def _check_size(path: Path, n_scans: int, beams: int) -> None:
    """Refuses a bag whose scans would not fit the memory bound, before reading them."""
    need = n_scans * beams * 4 * 2 / 2**20  # the ranges, and their copy when stacked
    limit = memory_limit_mib()
    if need > limit:
        raise ValueError(
            f"{path}: {n_scans} scans of {beams} beams need about {need:.0f} MiB, more than"
            f" the limit of {limit:.0f} MiB (EGM_MEMORY_LIMIT_MIB)"
        )


def _rosbags_messages(path: Path, topics: tuple[str, str]):
    """(topic, message) of a ROS 1 bag or ROS 2 bag folder, in acquisition order."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("reading bags needs the optional package: pip install 'egm[bags]'") from e

    with AnyReader([path]) as reader:
        _check_topics(path, topics, {c.topic: c.msgtype for c in reader.connections})
        conns = [c for c in reader.connections if c.topic in topics]
        n = sum(c.msgcount for c in conns)
        order = write_order(reader, conns, n)
        # Each message is decoded as it is read and kept in its compact form only (a pose,
        # or the ranges as float32): the raw bytes are never all held at once.
        rank = np.empty(len(order), dtype=np.int64)
        rank[np.asarray(order, dtype=np.int64)] = np.arange(len(order))
        kept = []
        for k, (conn, _t, raw) in enumerate(reader.messages(connections=conns)):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == topics[0] and not kept:
                _check_size(path, n, len(msg.ranges))
            kept.append((int(rank[k]) if k < len(rank) else k, conn.topic, _compact(msg)))
        kept.sort(key=lambda e: e[0])
        for _, topic, msg in kept:
            yield topic, msg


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
            schemas = summary.schemas
            _check_topics(
                path,
                topics,
                {
                    c.topic: getattr(schemas.get(c.schema_id), "name", "?")
                    for c in summary.channels.values()
                },
            )
            # Decompressed, the chunks must fit the bound (a small file may be a bomb).
            raw = sum(ci.uncompressed_size for ci in summary.chunk_indexes)
            if raw / 2**20 > memory_limit_mib():
                raise ValueError(
                    f"{path}: its chunks hold {raw / 2**20:.0f} MiB uncompressed, more than the"
                    f" limit of {memory_limit_mib():.0f} MiB (EGM_MEMORY_LIMIT_MIB)"
                )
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


class _Scan:
    """What the reader keeps of a LaserScan message."""

    __slots__ = ("angle_increment", "angle_min", "header", "range_max", "range_min", "ranges")

    def __init__(self, msg) -> None:
        self.header = _Header(msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.angle_min, self.angle_increment = msg.angle_min, msg.angle_increment
        self.range_min, self.range_max = msg.range_min, msg.range_max
        self.ranges = np.asarray(msg.ranges, dtype=np.float32)


class _Header:
    __slots__ = ("stamp",)

    def __init__(self, sec: int, nanosec: int) -> None:
        self.stamp = _Stamp(sec, nanosec)


class _Stamp:
    __slots__ = ("nanosec", "sec")

    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec, self.nanosec = sec, nanosec


def _compact(msg):
    """A scan as `_Scan`; other messages (odometry) as they are."""
    return _Scan(msg) if hasattr(msg, "ranges") else msg


def _pair_scans(
    path: Path,
    messages,
    scan_topic,
    odom_topic,
    beam_layout,
    repair_odometry=True,
    laser_time_offset=None,
) -> LaserLog:
    """Scans of `messages` ((topic, message) in acquisition order), each with the latest
    odometry pose before it (scans before the first odometry take that first pose), then
    with `repair_odometry` the odometry at its stamp where the stamps allow it
    (`LaserLog.interpolate_held_odometry`)."""
    scans, odometry = [], []
    last_odom = None
    waiting = []  # scans before the first odometry
    held, limit = 0, memory_limit_mib() * 2**20
    for topic, msg in messages:
        if topic == scan_topic:
            header = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
            ranges = np.asarray(msg.ranges, dtype=np.float32)
            held += 2 * ranges.nbytes + 200  # the ranges, their stacked copy, the record
            if held > limit:
                raise ValueError(
                    f"{path}: after {len(scans)} scans the log needs more than the limit of"
                    f" {limit / 2**20:.0f} MiB (EGM_MEMORY_LIMIT_MIB)"
                )
            scans.append([_stamp(msg.header), last_odom, ranges, header])
            if last_odom is None:
                waiting.append(scans[-1])
        elif topic == odom_topic:
            p = msg.pose.pose
            last_odom = (p.position.x, p.position.y, _yaw(p.orientation))
            odometry.append((_stamp(msg.header), *last_odom))
            for sc in waiting:
                sc[1] = last_odom
            waiting = []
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
    log = LaserLog.from_arrays(stamps, pose, ranges, amin, ainc, rmin, rmax)
    if repair_odometry:
        odom = np.array(odometry, dtype=float)
        log.interpolate_held_odometry(odom[:, 0], odom[:, 1:], laser_time_offset)
    return log
