"""`egm export` (a recorded run as a ROS 2 MCAP file) and reading scans + odometry from
ROS 2 bags (folders with sqlite3 or mcap storage) and bare MCAP files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from egm_py import open_log, synthetic_drive
from egm_py.cli import main
from egm_py.recording import Recording, phase_offsets
from synthetic_run import expected_counts

pytest.importorskip("mcap", reason="MCAP needs the optional mcap package")
pytest.importorskip("rosbags", reason="ROS 2 messages need the optional rosbags package")

from egm_py.export import TOPICS, Ros2McapWriter, Ros2Messages  # noqa: E402
from mcap.reader import make_reader  # noqa: E402


def _read_mcap(path):
    """(topic -> schema name, topic -> count, topic -> decoded messages) with mcap's reader
    (and rosbags' CDR decoder for the content)."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    schemas, counts, msgs = {}, {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            schemas[channel.topic] = schema.name
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            msgs.setdefault(channel.topic, []).append(
                (message.log_time, ts.deserialize_cdr(message.data, schema.name))
            )
    stats = summary.statistics.channel_message_counts
    by_topic = {summary.channels[c].topic: n for c, n in stats.items()}
    assert by_topic == counts  # the summary's statistics agree with the messages
    return schemas, counts, msgs


def test_export_has_the_topics_schemas_and_counts_of_the_run(run_dir, tmp_path):
    out = tmp_path / "run.mcap"
    assert main(["export", str(run_dir), "--mcap", str(out)]) == 0
    rec = Recording.load(run_dir)
    schemas, counts, msgs = _read_mcap(out)
    assert schemas == TOPICS
    assert counts == expected_counts(rec)
    m, n = rec["mapping"], rec["navigation"]
    off = phase_offsets(rec)["navigation"]
    # Scans: the merged scan in base_link, ranges exact (inf/NaN kept), stamps on one clock.
    scans = [x for _, x in msgs["/scan"]]
    assert scans[0].header.frame_id == "base_link"
    assert np.array_equal(scans[5].ranges, m.ranges[5], equal_nan=True)
    assert np.isclose(scans[0].angle_increment, m.scan_angles[0, 1])
    first_nav = scans[len(m)]
    stamp = first_nav.header.stamp.sec + first_nav.header.stamp.nanosec * 1e-9
    assert np.isclose(stamp, n.t[0] + off, atol=1e-6)
    assert [t for t, _ in msgs["/scan"]] == sorted(t for t, _ in msgs["/scan"])
    # Poses: truth and estimate in map, yaw from the quaternion.
    gt = msgs["/ground_truth"][42][1]
    q = gt.pose.orientation
    assert gt.header.frame_id == "map"
    assert np.isclose(gt.pose.position.x, m.truth[42, 0])
    assert np.isclose(2 * math.atan2(q.z, q.w), m.truth[42, 2])
    odom = msgs["/odom"][100][1]
    assert odom.child_frame_id == "base_link"
    assert np.isclose(odom.pose.pose.position.y, m.odom[100, 1])
    # The map: int8 percent with -1 unknown, row 0 = bottom, as stored.
    grid = msgs["/map"][len(m.map_t) - 1][1]
    cells = m.map_cells(len(m.map_t) - 1)
    assert (grid.info.height, grid.info.width) == cells.shape
    expect = np.where(cells == 255, -1, cells).astype(np.int8).ravel()
    assert np.array_equal(grid.data, expect)
    assert np.isclose(grid.info.origin.position.x, m.map_origin[-1, 0])
    # Particles and tf: map -> odom -> base_link composes to the estimate.
    cloud = msgs["/particlecloud"][0][1]
    assert len(cloud.poses) == len(m.particles(0))
    tf = msgs["/tf"][200][1].transforms
    assert [(x.header.frame_id, x.child_frame_id) for x in tf] == [
        ("map", "odom"),
        ("odom", "base_link"),
    ]
    a, b = tf[0].transform, tf[1].transform
    ya = 2 * math.atan2(a.rotation.z, a.rotation.w)
    x = a.translation.x + math.cos(ya) * b.translation.x - math.sin(ya) * b.translation.y
    assert np.isclose(x, m.estimate[200, 0])


def _synthetic_messages(n=120):
    """The synthetic drive's first n scans and odometry (odometry written before its scan)."""
    log, _ = synthetic_drive(0)
    msgs = Ros2Messages()
    return log, msgs, msgs.log_items(log, n)


def _same_as_log(got, log, n):
    assert len(got) == n
    assert np.allclose(got.stamps, log.stamps[:n], atol=1e-9)
    assert np.allclose(got.odom, log.odom[:n], atol=1e-9)
    for i in (0, n // 2, n - 1):
        a, b = got.scan(i), log.scan(i)
        assert np.array_equal(a.ranges, b.ranges, equal_nan=True)
        for k in ("angle_min", "angle_increment", "range_min", "range_max"):
            assert np.isclose(getattr(a, k), getattr(b, k)), k


def test_bare_mcap_round_trip_gives_the_logs_arrays(tmp_path):
    log, _, items = _synthetic_messages()
    path = tmp_path / "drive.mcap"
    with Ros2McapWriter(path) as w:
        for topic, t, msg in items:
            w.write(topic, t, msg)
    _same_as_log(open_log(path), log, 120)


@pytest.mark.parametrize("storage", ["SQLITE3", "MCAP"])
def test_ros2_bag_folder_round_trip(tmp_path, storage):
    from rosbags.rosbag2 import StoragePlugin, Writer

    log, msgs, items = _synthetic_messages()
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin[storage]) as w:
        conns = {
            topic: w.add_connection(topic, TOPICS[topic], typestore=msgs.ts)
            for topic in ("/scan", "/odom")
        }
        for topic, t, msg in items:
            w.write(conns[topic], int(round(t * 1e9)), msgs.serialize(msg))
    _same_as_log(open_log(bag), log, 120)
    # The storage file inside the folder reads as the bag.
    inner = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    _same_as_log(open_log(inner), log, 120)


def test_each_scan_takes_the_latest_odometry_written_before_it(tmp_path):
    msgs = Ros2Messages()
    r = np.full(5, 2.0, np.float32)
    path = tmp_path / "order.mcap"
    with Ros2McapWriter(path) as w:
        w.write("/scan", 0.0, msgs.laser_scan(0.0, -1.0, 0.5, 0.1, 10.0, r))  # before any odom
        w.write("/odom", 0.1, msgs.odometry(0.1, (1.0, 0.0, 0.0)))
        w.write("/odom", 0.2, msgs.odometry(0.2, (2.0, 0.0, 0.0)))
        w.write("/scan", 0.15, msgs.laser_scan(0.15, -1.0, 0.5, 0.1, 10.0, r))  # stamp earlier
        w.write("/odom", 0.3, msgs.odometry(0.3, (3.0, 0.0, 0.0)))
    got = open_log(path)
    # Write order, not stamp order: the second scan was written after the odometry at x = 2.
    assert got.odom[:, 0].tolist() == [1.0, 2.0]
    assert np.allclose(got.stamps, [0.0, 0.15], atol=1e-9)


def test_scans_take_the_odometry_at_their_stamp_where_the_stamps_run_forward(tmp_path):
    """Odometry at 10 Hz of a robot driving at 0.5 m/s, scans at 7 Hz between its
    messages: each scan gets the odometry interpolated at its stamp (as tf gives it), not
    the latest message (up to 5 cm behind); `repair_odometry=False` keeps the latest."""
    msgs = Ros2Messages()
    r = np.full(5, 2.0, np.float32)
    events = [(k / 10, "/odom") for k in range(40)] + [(0.02 + k / 7, "/scan") for k in range(25)]
    path = tmp_path / "drive.mcap"
    with Ros2McapWriter(path) as w:
        for t, topic in sorted(events):
            if topic == "/odom":
                w.write(topic, t, msgs.odometry(t, (0.5 * t, 0.0, 0.0)))
            else:
                w.write(topic, t, msgs.laser_scan(t, -1.0, 0.5, 0.1, 10.0, r))
    got = open_log(path)
    assert np.allclose(got.odom[:, 0], 0.5 * got.stamps, atol=1e-6)
    held = json.loads(got.odometry_info())["held"]
    assert held["scans_interpolated"] == 25 and held["held_scans"] == held["moving_scans"]
    kept = open_log(path, repair_odometry=False)
    lag = 0.5 * kept.stamps - kept.odom[:, 0]
    assert lag.min() >= 0 and lag.mean() > 0.01


def test_mcap_input_errors_are_clear(tmp_path):
    msgs = Ros2Messages()
    path = tmp_path / "odom_only.mcap"
    with Ros2McapWriter(path) as w:
        w.write("/odom", 0.1, msgs.odometry(0.1, (1.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match=r"topic '/scan' not in the bag \(topics: \['/odom'\]\)"):
        open_log(path)
    db3 = tmp_path / "lonely.db3"
    db3.write_bytes(b"")
    with pytest.raises(ValueError, match="bag folder"):
        open_log(db3)


def test_export_without_a_recording_is_a_clear_error(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--mcap", str(tmp_path / "x.mcap")]) == 2
    assert "recording.npz" in capsys.readouterr().err
