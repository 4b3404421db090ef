"""Hostile input (issue 15): every class of bad, odd or hostile input ends in a clear
error (CLI: exit 2 and one line `egm CMD: error: ...`; Python: an exception) or in a
documented, counted handling — never a panic, a traceback, a hang, gigabytes of memory or
a half-written run. CLI runs are subprocesses under an address-space limit
(RLIMIT_AS), so a run that tries to take the machine fails the test instead."""

from __future__ import annotations

import gzip
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from egm_py import LaserScan, _egm
from egm_py.cli import describe, main

#: The address-space bound of every CLI run here (MiB): Python, numpy, the extension and
#: two worker threads fit in it with room; a map or log grown out of bounds does not.
LIMIT_MIB = 1536


def drive_scan(log, i: int) -> dict:
    """Scan i of a LaserLog as a dict (odom, stamp, ranges and the header fields)."""
    sc = log.scan(i)
    return {
        "odom": tuple(log.odom[i]),
        "stamp": sc.stamp,
        "ranges": sc.ranges,
        "angle_min": sc.angle_min,
        "angle_increment": sc.angle_increment,
        "range_min": sc.range_min,
        "range_max": sc.range_max,
    }


def feed(slam, odom, ranges, angle_min, angle_increment, range_max, stamp):
    return slam.update(
        odom, LaserScan(ranges, angle_min, angle_increment, range_max=range_max, stamp=stamp)
    )


def run_cli(*args, limit_mib=LIMIT_MIB, timeout=120, env=None, cwd=None):
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (limit_mib << 20, limit_mib << 20))

    e = dict(os.environ, MALLOC_ARENA_MAX="2", RAYON_NUM_THREADS="2", **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "egm_py.cli", *map(str, args)],
        preexec_fn=limit,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=e,
        cwd=cwd,
    )


def assert_one_line_error(p, command: str, *needles: str) -> str:
    """Exit 2, no traceback, and one `egm CMD: error:` line saying all of `needles`."""
    err = p.stderr.strip()
    assert p.returncode == 2, (p.returncode, p.stdout[-2000:], err[-3000:])
    assert "Traceback" not in err and "panicked" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith(f"egm {command}: error: ")]
    assert len(lines) == 1, err
    for n in needles:
        assert n.lower() in lines[0].lower(), (n, lines[0])
    return lines[0]


def write_carmen(path: Path, n: int = 300, edit=None) -> Path:
    """The synthetic drive's first n scans as a CARMEN FLASER log; `edit(i, odom, stamp)`
    may return a changed (odom, stamp) for scan i."""
    log, _ = _egm.synthetic_drive(0)
    lines = []
    for i in range(min(n, len(log))):
        s = drive_scan(log, i)
        odom, stamp = tuple(s["odom"]), float(s["stamp"])
        if edit is not None:
            odom, stamp = edit(i, odom, stamp)
        r = np.where(np.isfinite(s["ranges"]), s["ranges"], 30.0)
        rs = " ".join(f"{v:.3f}" for v in r)
        o = " ".join(f"{v:.6g}" for v in odom)
        lines.append(f"FLASER {len(r)} {rs} {o} {o} {stamp:.6f} h {stamp:.6f}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def small_log(tmp_path_factory) -> Path:
    return write_carmen(tmp_path_factory.mktemp("log") / "small.clf", n=200)


# ---- 1. finite but absurd numbers --------------------------------------------------------


def _corrupt(i, odom, stamp):
    if i == 120:
        return (1e7, odom[1], odom[2]), stamp
    if i == 160:
        return (odom[0], 1e300, odom[2]), stamp
    return odom, stamp


@pytest.mark.parametrize("preset", ["egm", "graph"])
def test_a_corrupt_odometry_reading_is_skipped_counted_and_never_mapped(tmp_path, preset):
    log = write_carmen(tmp_path / "corrupt.clf", edit=_corrupt)
    p = run_cli("slam", log, "--out", tmp_path / "out", "--particles", 5, "--preset", preset)
    assert p.returncode == 0, p.stderr
    assert "2 scans not mapped for an implausible odometry jump" in p.stderr
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    jumps = run["inputs"]["odometry_jumps"]
    assert [j["scan_index"] for j in jumps] == [120, 160]
    assert all(j["action"] == "skipped" for j in jumps)
    # The map covers the room (12 m x 8 m), not the jump.
    grid, res, _ = _egm.read_map(str(tmp_path / "out" / "map.yaml"))
    assert grid.shape[0] * res < 60 and grid.shape[1] * res < 60, grid.shape
    assert (tmp_path / "out" / "map.pgm").stat().st_size < 2 << 20
    # Every scan still has a pose (the skipped ones keep the last accepted one).
    assert len((tmp_path / "out" / "trajectory.tum").read_text().splitlines()) == 300


def test_refusing_implausible_odometry_names_the_scan(tmp_path):
    log = write_carmen(tmp_path / "corrupt.clf", edit=_corrupt)
    cfg = json.dumps({"odometry_bounds": {"on_violation": "error"}})
    p = run_cli("slam", log, "--out", tmp_path / "out", "--particles", 5, "--config", cfg)
    assert_one_line_error(p, "slam", "scan 120", "odometry_bounds")
    assert not (tmp_path / "out" / "map.yaml").exists()


def test_slam_update_skips_a_jump_and_reports_it():
    log, _ = _egm.synthetic_drive(0)
    slam = _egm.Slam("egm", particles=3, seed=0)
    for i in range(60):
        s = drive_scan(log, i)
        odom = (5e8, 0.0, 0.0) if i == 30 else s["odom"]
        done = feed(
            slam,
            odom,
            s["ranges"],
            s["angle_min"],
            s["angle_increment"],
            s["range_max"],
            s["stamp"],
        )
        if i == 30:
            assert done is False
    rep = json.loads(slam.input_report_json())
    assert rep["odometry_jumps_total"] == 1 and rep["odometry_jumps"][0]["scan_index"] == 30
    grid, res, _ = slam.map()
    assert max(grid.shape) * res < 100
    strict = _egm.Slam("egm", config={"odometry_bounds": {"on_violation": "error"}})
    s = drive_scan(log, 0)
    args = (s["ranges"], s["angle_min"], s["angle_increment"], s["range_max"])
    feed(strict, s["odom"], *args, 0.0)
    with pytest.raises(ValueError, match=r"odometry at scan 1 .*beyond the plausible"):
        feed(strict, (1e6, 0.0, 0.0), *args, 0.1)


def test_an_odometry_reset_is_reanchored_not_mapped_as_a_jump():
    log, _ = _egm.synthetic_drive(0)
    slam = _egm.Slam("egm", particles=3, seed=0)
    for i in range(80):
        s = drive_scan(log, i)
        x, y, th = s["odom"]
        odom = (x + 1000.0, y, th) if i >= 40 else (x, y, th)  # the odometry frame moved
        feed(
            slam,
            odom,
            s["ranges"],
            s["angle_min"],
            s["angle_increment"],
            s["range_max"],
            s["stamp"],
        )
    rep = json.loads(slam.input_report_json())
    assert [j["action"] for j in rep["odometry_jumps"]] == ["skipped", "reanchored"]
    grid, res, _ = slam.map()
    assert max(grid.shape) * res < 100


@pytest.mark.parametrize("resolution", [1e-12, 1e-6, 0.0, -0.05])
def test_resolution_near_zero_is_a_clear_error(resolution):
    with pytest.raises(ValueError, match="resolution"):
        _egm.Slam("egm", config={"resolution": resolution})


def test_the_grid_stays_bounded_when_the_plausibility_bound_is_lifted(tmp_path):
    log = write_carmen(tmp_path / "corrupt.clf", edit=_corrupt)
    cfg = {"odometry_bounds": {"max_jump": 1e308, "max_turn_jump": 1e308}}
    p = run_cli(
        "slam", log, "--out", tmp_path / "out", "--particles", 5, "--config", json.dumps(cfg)
    )
    assert p.returncode == 0, p.stderr
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert run["inputs"]["beams_outside_map_bound"] > 0
    assert "memory bound" in p.stderr


# ---- 2. one error path -------------------------------------------------------------------


def test_a_rust_panic_becomes_an_exception_naming_the_call():
    for worker in (False, True):
        with pytest.raises(_egm.EgmInternalError, match=r"_guard_selftest: internal error"):
            _egm._guard_selftest(in_worker=worker)
    assert issubclass(_egm.EgmInternalError, Exception)


def test_the_cli_turns_any_failure_into_one_line_and_exit_2(monkeypatch, capsys):
    from egm_py import cli_slam

    class PanicException(BaseException):  # what pyo3 raises for an unguarded panic
        pass

    PanicException.__module__ = "pyo3_runtime"
    for exc in (
        PanicException("index out of bounds: the len is 3 but the index is 7"),
        KeyError("ranges"),
        RuntimeError(""),
        MemoryError(),
    ):

        def boom(args, exc=exc):
            raise exc

        monkeypatch.setattr(cli_slam, "run_eval", boom)
        assert main(["eval", "a", "b"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("egm eval: error: "), err
    assert describe(KeyError("ranges")) == "KeyError: 'ranges'"
    assert main(["--debug", "eval", "a", "b"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_bad_values_and_missing_inputs_are_one_line_errors(tmp_path, small_log):
    out = tmp_path / "out"
    assert_one_line_error(run_cli("slam", small_log, "--seed", -1, "--out", out), "slam", "seed")
    assert_one_line_error(
        run_cli("slam", tmp_path / "nope.clf", "--out", out), "slam", "no such file"
    )
    assert_one_line_error(
        run_cli("slam", small_log, "--config", "{", "--out", out),
        "slam",
        "--config",
        "not a JSON object",
    )
    assert_one_line_error(run_cli("slam", "/dev/zero", "--out", out), "slam", "binary")
    assert_one_line_error(run_cli("mission", "--seed", -3, "--out", out), "mission", "seed")
    assert_one_line_error(run_cli("world", tmp_path / "no.toml", "--out", out / "w.png"), "world")


def test_damaged_and_empty_bags_are_one_line_errors(tmp_path):
    pytest.importorskip("rosbags", reason="bags need the optional rosbags package")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + os.urandom(3000))
    fake = tmp_path / "fake.bag"
    fake.write_bytes(b"#ROSBAG V2.0\n" + os.urandom(2000))
    notbag = tmp_path / "text.bag"
    notbag.write_text("FLASER 1 1 0 0 0 0 0 0 0 h 0\n")
    meta = tmp_path / "ros2"
    meta.mkdir()
    (meta / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 99\n")
    for bag in (empty, junk, fake, notbag, meta):
        assert_one_line_error(run_cli("slam", bag, "--out", tmp_path / "o"), "slam", str(bag))


@pytest.fixture(scope="module")
def mcap_log(tmp_path_factory) -> Path:
    pytest.importorskip("mcap", reason="MCAP needs the optional mcap package")
    pytest.importorskip("rosbags", reason="ROS 2 messages need the optional rosbags package")
    from egm_py.export import Ros2McapWriter, Ros2Messages

    log, _ = _egm.synthetic_drive(0)
    msgs = Ros2Messages()
    path = tmp_path_factory.mktemp("mcap") / "drive.mcap"
    with Ros2McapWriter(path) as w:
        for i in range(60):
            s = drive_scan(log, i)
            t = s["stamp"]
            w.write("/odom", t, msgs.odometry(t, s["odom"]))
            scan = msgs.laser_scan(
                t,
                s["angle_min"],
                s["angle_increment"],
                s["range_min"],
                s["range_max"],
                s["ranges"],
            )
            w.write("/scan", t, scan)
    return path


def test_a_readers_own_value_error_is_named_with_the_bag(tmp_path, monkeypatch):
    """A damaged bag makes the reader raise ValueErrors of its own (a UnicodeDecodeError
    in a header string, found by scripts/fuzz_bags.py): the error names the file."""
    from egm_py import logs

    bag = tmp_path / "damaged.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n" + bytes(64))

    def damaged(path, topics):
        raise UnicodeDecodeError("utf-8", b"\x80", 0, 1, "invalid start byte")
        yield  # pragma: no cover

    monkeypatch.setattr(logs, "_rosbags_messages", damaged)
    with pytest.raises(ValueError, match=r"damaged.bag: cannot read the bag \(UnicodeDecodeError"):
        logs.read_bag(bag)


def test_a_topic_of_the_wrong_type_is_named(tmp_path, mcap_log):
    p = run_cli("slam", mcap_log, "--odom-topic", "/scan", "--out", tmp_path / "o")
    assert_one_line_error(p, "slam", "both '/scan'")
    p = run_cli(
        "slam", mcap_log, "--scan-topic", "/odom", "--odom-topic", "/scan", "--out", tmp_path / "o"
    )
    assert_one_line_error(p, "slam", "'/odom' is nav_msgs/msg/Odometry, not a scan topic")
    truncated = tmp_path / "cut.mcap"
    truncated.write_bytes(mcap_log.read_bytes()[: mcap_log.stat().st_size // 2])
    assert_one_line_error(run_cli("slam", truncated, "--out", tmp_path / "o"), "slam", "cut.mcap")


# ---- 3. limits that are accepted but cannot run ------------------------------------------


def test_particles_beyond_the_memory_bound_are_refused_with_the_estimate(tmp_path, small_log):
    t0 = time.perf_counter()
    p = run_cli("slam", small_log, "--particles", 1_000_000, "--out", tmp_path / "o")
    assert_one_line_error(p, "slam", "MiB", "memory_limit_mib")
    assert time.perf_counter() - t0 < 30
    with pytest.raises(ValueError, match="MiB"):
        _egm.Slam("egm", particles=1_000_000)


def test_amcl_particles_beyond_the_bound_are_refused_with_the_estimate():
    from egm_py import nav

    grid = np.zeros((20, 20), dtype=np.float32)
    with pytest.raises(ValueError, match=r"max_particles.*MiB"):
        nav.Amcl(grid, 0.05, max_particles=100_000_000)


def test_a_carmen_log_beyond_the_memory_bound_stops_at_its_line(tmp_path, monkeypatch):
    from egm_py.logs import open_log

    line = "FLASER 180 " + "2.0 " * 180 + "0 0 0 0 0 0 1.0 h 1.0\n"
    log = tmp_path / "big.clf"
    log.write_text(line * 2000)
    monkeypatch.setenv("EGM_MEMORY_LIMIT_MIB", "1")
    with pytest.raises(ValueError, match=r"big.clf: line \d+: .*memory_limit_mib 1"):
        open_log(log)
    monkeypatch.delenv("EGM_MEMORY_LIMIT_MIB")
    assert len(open_log(log)) == 2000


@pytest.mark.parametrize(
    "edit, needle",
    [
        ("size = [1e7, 10.0]", "bound"),
        ("size = [10.0, 10.0]\n[[walls]]\nfrom = [1.0, 1.0]\nto = [1e12, 1.0]", "outside"),
        ("size = [10.0, 10.0]\nwall_thickness = 1e9", "bound"),
    ],
)
def test_worlds_beyond_the_bounds_are_refused(tmp_path, edit, needle):
    sc = tmp_path / "big.toml"
    sc.write_text(f'name = "big"\nhome = [1.0, 1.0, 0.0]\nwaypoints = [[2.0, 2.0]]\n{edit}\n')
    p = run_cli("world", sc, "--out", tmp_path / "w.png")
    assert_one_line_error(p, "world", needle)


def test_a_decompression_bomb_and_binary_streams_stop_at_the_bound(tmp_path):
    bomb = tmp_path / "bomb.tum"
    with gzip.open(bomb, "wb", compresslevel=9) as f:
        chunk = b"\n" * (1 << 20)
        for _ in range(300):
            f.write(chunk)
    assert bomb.stat().st_size < 2 << 20
    rel = tmp_path / "r.relations"
    rel.write_text("0 1 0 0 0 0 0 0\n")
    p = run_cli("eval", bomb, rel, limit_mib=1024)
    assert_one_line_error(p, "eval", "MiB")
    p = run_cli("eval", "/dev/zero", rel, limit_mib=1024)
    assert_one_line_error(p, "eval", "binary")


def test_a_map_image_beyond_the_bound_is_refused(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n200000 200000\n255\n" + b"\0" * 100)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(ValueError, match="bound"):
        _egm.read_map(str(tmp_path / "m.yaml"))
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 1e-30\norigin: [0, 0, 0]\n")
    with pytest.raises(ValueError, match="resolution"):
        _egm.read_map(str(tmp_path / "m.yaml"))


def test_a_bag_beyond_the_memory_bound_is_refused_before_reading(tmp_path, mcap_log):
    p = run_cli("slam", mcap_log, "--out", tmp_path / "o", env={"EGM_MEMORY_LIMIT_MIB": "0.01"})
    assert_one_line_error(p, "slam", "MiB", "EGM_MEMORY_LIMIT_MIB")


# ---- 4. no silent wrong output -----------------------------------------------------------


def test_stamps_that_run_backwards_or_repeat_are_reported(tmp_path):
    def edit(i, odom, stamp):
        if i == 50:
            return odom, stamp - 10.0
        return odom, stamp

    log = write_carmen(tmp_path / "stamps.clf", n=120, edit=edit)
    lines = log.read_text().splitlines()
    prev = lines[78].split()
    cur = lines[79].split()
    cur[-1] = cur[-3] = prev[-1]
    lines[79] = " ".join(cur)
    log.write_text("\n".join(lines) + "\n")
    p = run_cli("slam", log, "--out", tmp_path / "o", "--particles", 3)
    assert p.returncode == 0, p.stderr
    assert "stamps run backwards" in p.stderr
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    st = run["stamps"]
    assert (st["backwards"], st["repeated"]) == (1, 1)
    assert st["first_backwards_scan"] == 50 and st["first_repeated_scan"] == 79
    rtf = run["timing"]["real_time_factor"]
    assert rtf is not None and 0 < rtf < 1e5


def _tum(path: Path, scale: float = 1.0, quat=None) -> Path:
    rows = []
    for k in range(20):
        th = 0.3 * k
        q = quat or (0.0, 0.0, scale * np.sin(th / 2), scale * np.cos(th / 2))
        rows.append(f"{k:.1f} {0.5 * k:.3f} {0.1 * k:.3f} 0 " + " ".join(f"{v:.9f}" for v in q))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_eval_normalises_quaternions_and_rejects_zero_or_tilted_ones(tmp_path):
    rel = tmp_path / "r.relations"
    rel.write_text("\n".join(f"{k:.1f} {k + 1:.1f} 0.5 0.1 0 0 0 0.25" for k in range(19)) + "\n")
    a = run_cli("eval", _tum(tmp_path / "unit.tum"), rel, "--json")
    b = run_cli("eval", _tum(tmp_path / "scaled.tum", 7.5), rel, "--json")
    assert a.returncode == b.returncode == 0, (a.stderr, b.stderr)
    ra, rb = json.loads(a.stdout), json.loads(b.stdout)
    assert ra["matched"] == 19
    assert abs(ra["rot_deg"]["mean"] - rb["rot_deg"]["mean"]) < 1e-6
    p = run_cli("eval", _tum(tmp_path / "zero.tum", quat=(0, 0, 0, 0)), rel)
    assert_one_line_error(p, "eval", "zero.tum:1", "norm")
    p = run_cli("eval", _tum(tmp_path / "tilt.tum", quat=(0.3, 0, 0, 0.95)), rel)
    assert_one_line_error(p, "eval", "tilt.tum:1", "planar")


# ---- 5. atomic runs, checks before the work ----------------------------------------------


def test_a_missing_relations_file_is_refused_before_the_work(tmp_path, small_log):
    out = tmp_path / "o"
    t0 = time.perf_counter()
    p = run_cli("slam", small_log, "--relations", tmp_path / "none.relations", "--out", out)
    assert_one_line_error(p, "slam", "none.relations", "no such file")
    assert time.perf_counter() - t0 < 20
    assert not out.exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_an_unwritable_output_folder_is_refused_before_the_work(tmp_path, small_log):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        p = run_cli("slam", small_log, "--out", ro / "sub")
        assert_one_line_error(p, "slam", "ro/sub")
    finally:
        ro.chmod(0o755)


def test_an_output_never_overwrites_an_input(tmp_path, small_log):
    out = tmp_path / "o"
    out.mkdir()
    log = out / "trajectory.tum"
    log.write_bytes(small_log.read_bytes())
    p = run_cli("slam", log, "--out", out)
    assert_one_line_error(p, "slam", "overwrite the input")
    assert log.read_bytes() == small_log.read_bytes()
    p = run_cli("slam", small_log, "--out", small_log)
    assert_one_line_error(p, "slam", "not a directory")


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_an_interrupted_run_leaves_the_previous_run_intact(tmp_path, small_log):
    out = tmp_path / "o"
    assert run_cli("slam", small_log, "--out", out, "--particles", 3).returncode == 0
    before = _snapshot(out)
    assert {"map.yaml", "run.json", "trajectory.tum", ".egm-run.json"} <= set(before)
    long_log = write_carmen(tmp_path / "long.clf", n=1233)
    e = dict(os.environ, MALLOC_ARENA_MAX="2", RAYON_NUM_THREADS="2")
    for sig in (signal.SIGINT, signal.SIGTERM):
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "egm_py.cli",
                "slam",
                str(long_log),
                "--out",
                str(out),
                "--particles",
                "300",
            ],
            stderr=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=e,
            # SIGINT as at a terminal even when the tests run in the background (a
            # non-interactive shell starts background jobs with SIGINT ignored, and Python
            # then keeps it ignored)
            preexec_fn=_default_sigint,
        )
        # Wait until the run has started writing (its temporary folder exists).
        deadline = time.time() + 60
        while not list(out.glob(".egm-partial-*")) and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        proc.send_signal(sig)
        got, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, (sig, err, got)
        assert "interrupted" in err and "Traceback" not in err, err
        assert _snapshot(out) == before
        assert not list(out.glob(".egm-partial-*"))


def test_a_finished_run_replaces_exactly_the_previous_runs_files(tmp_path, small_log):
    out = tmp_path / "o"
    out.mkdir()
    (out / "stale.png").write_text("from the previous run")
    (out / "notes.txt").write_text("the user's")
    (out / ".egm-run.json").write_text(json.dumps({"files": ["stale.png", "../notes.txt"]}))
    (out / ".egm-partial-999999999-x").mkdir()  # a killed run's leftovers
    assert run_cli("slam", small_log, "--out", out, "--particles", 3).returncode == 0
    names = {p.name for p in out.iterdir()}
    assert "stale.png" not in names and "notes.txt" in names
    assert not [n for n in names if n.startswith(".egm-partial-")]
    assert {"map.yaml", "map.pgm", "map.png", "trajectory.tum", "run.json"} <= names


def test_a_single_output_file_is_replaced_whole_or_not_at_all(tmp_path):
    """Reports, tables, docs/paper.md and each sweep cell's run.npz are written through
    `atomic.replacing`: a writer that fails midway leaves the previous file as it was."""
    from egm_py import atomic

    path = tmp_path / "tables.md"
    atomic.write_file(path, "old\n")
    with pytest.raises(RuntimeError), atomic.replacing(path) as tmp:
        tmp.write_text("half of the new")
        raise RuntimeError("killed midway")
    assert path.read_text() == "old\n"
    with atomic.replacing(path) as tmp:
        tmp.write_text("new\n")
    assert path.read_text() == "new\n"
    assert [p.name for p in tmp_path.iterdir()] == ["tables.md"]  # no temporary left


# ---- 6. confusing messages ---------------------------------------------------------------


def test_numpy_arguments_of_another_dtype_convert_or_say_what_is_wrong():
    log, _ = _egm.synthetic_drive(0)
    s = drive_scan(log, 0)
    slam = _egm.Slam("egm", particles=2)
    args = (s["angle_min"], s["angle_increment"], s["range_max"], s["stamp"])
    assert feed(slam, s["odom"], s["ranges"].astype(np.float64), *args) is True
    assert feed(slam, s["odom"], list(s["ranges"]), *args) is False
    with pytest.raises(
        TypeError,
        match=r"ranges: expected a 1-D array of float32, got an array"
        r" of dtype complex128",
    ):
        feed(slam, s["odom"], s["ranges"].astype(complex), *args)
    with pytest.raises(
        ValueError, match=r"ranges: expected a 1-D array of float32, .*shape \[2, 3\]"
    ):
        feed(slam, s["odom"], np.zeros((2, 3), np.float32), *args)
    n = 3
    got = _egm.LaserLog.from_arrays(
        np.arange(n),  # int64 stamps
        np.zeros((n, 3), np.float32),
        np.ones((n, 4)),
        -1.0,
        0.5,
        0.0,
        10.0,
    )
    assert len(got) == n
    with pytest.raises(TypeError, match="stamps: expected a 1-D array of float64"):
        _egm.LaserLog.from_arrays(
            np.array(["a", "b", "c"]),
            np.zeros((n, 3)),
            np.ones((n, 4), np.float32),
            -1.0,
            0.5,
            0.0,
            10.0,
        )


def test_a_directory_a_symlink_loop_and_a_dangling_link_are_named(tmp_path):
    d = tmp_path / "adir"
    d.mkdir()
    assert_one_line_error(
        run_cli("slam", d, "--out", tmp_path / "o"),
        "slam",
        "is a directory but not a ros 2 bag folder",
    )
    loop = tmp_path / "loop.clf"
    os.symlink(loop, loop)
    assert_one_line_error(run_cli("slam", loop, "--out", tmp_path / "o"), "slam", "symbolic links")
    dangling = tmp_path / "dangling.clf"
    os.symlink(tmp_path / "gone", dangling)
    assert_one_line_error(run_cli("slam", dangling, "--out", tmp_path / "o"), "slam", "dangling")
    rel = tmp_path / "r.relations"
    rel.write_text("0 1 0 0 0 0 0 0\n")
    assert_one_line_error(run_cli("eval", d, rel), "eval", "is a directory")


# ---- fuzzing: the short run of the bag/MCAP front doors (long run: scripts/fuzz_bags.py) --


def test_bag_front_doors_survive_a_short_mutation_run(tmp_path):
    pytest.importorskip("mcap", reason="MCAP needs the optional mcap package")
    pytest.importorskip("rosbags", reason="bags need the optional rosbags package")
    import signal as sig

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import fuzz_bags

    old = sig.signal(sig.SIGALRM, fuzz_bags._alarm)
    try:
        for door in ("ros1", "mcap", "ros2"):
            c = fuzz_bags.run(door, 150, 3, 10.0, tmp_path, tmp_path / "findings")
            assert c["panics"] == 0 and c["hangs"] == 0, c
            assert c["read"] > 0 and c["errors"] > 0, c
    finally:
        sig.signal(sig.SIGALRM, old)
