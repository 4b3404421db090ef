"""The SLAM face from Python: bad input gives clear exceptions; real logs map."""

import json

import egm_py
import numpy as np
import pytest
from egm_py import EgmFormatError, LaserLog, LaserScan, Slam
from egm_py.cli import main


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def flaser(n, stamp, ranges=None, x=0.0):
    r = ranges if ranges is not None else [2.0] * n
    return f"FLASER {n} {' '.join(map(str, r))} {x} 0 0 {x} 0 0 {stamp} host {stamp}\n"


def test_malformed_carmen_line_names_file_line_and_token(tmp_path):
    log = write(
        tmp_path,
        "bad.clf",
        "# header\n" + flaser(3, 1.0) + "FLASER 3 1.0 oops 2.0 0 0 0 0 0 0 2 h 2\n",
    )
    with pytest.raises(EgmFormatError) as e:
        LaserLog.read_carmen(str(log))
    msg = str(e.value)
    assert "bad.clf:3" in msg and '"oops"' in msg


def test_missing_file_is_oserror(tmp_path):
    with pytest.raises(OSError, match="nope.clf"):
        LaserLog.read_carmen(str(tmp_path / "nope.clf"))
    with pytest.raises(FileNotFoundError):
        egm_py.open_log(tmp_path / "nope.clf")


def test_empty_log_is_an_error(tmp_path):
    log = write(tmp_path, "empty.clf", "# nothing here\n")
    with pytest.raises(EgmFormatError, match="no laser messages"):
        LaserLog.read_carmen(str(log))


def test_negative_or_zero_particles_are_rejected():
    for n in (-3, 0):
        with pytest.raises(ValueError, match="particles"):
            Slam("egm", particles=n)
    with pytest.raises(ValueError, match="preset"):
        Slam("nonsense")
    with pytest.raises(ValueError, match="resolution"):
        Slam("egm", config={"resolution": -1})
    with pytest.raises(ValueError, match="config.*dict"):
        Slam("egm", config='{"resolution": 0.1}')  # JSON text: configs are dicts
    for bad in (-0.1, 4.0):
        with pytest.raises(ValueError, match="rescue.rotation_search"):
            Slam("egm", config={"rescue": {"rotation_search": bad}})
    with pytest.raises(ValueError, match="rescue.score_ratio"):
        Slam("egm", config={"rescue": {"score_ratio": 1.5}})
    with pytest.raises(ValueError, match="matcher.angular_step"):
        Slam("egm", config={"matcher": {"kind": "hill_climb", "angular_step": 0}})
    with pytest.raises(ValueError, match="heading_search_sigmas"):
        Slam("egm", config={"heading_search_sigmas": -1})
    assert Slam("egm").config()["rescue"]["rotation_search"] == 0.5
    assert Slam("gm").config()["rescue"]["rotation_search"] == 0.0  # GMapping: no rescue
    # GMapping climbs from each particle's guess; egm searches the prior's headings.
    assert Slam("gm").config()["heading_search_sigmas"] == 0.0
    assert Slam("egm").config()["heading_search_sigmas"] == 3.0
    with pytest.raises(ValueError, match="loop_search.min_score"):
        Slam("egm", config={"loop_search": {"min_score": 0}})
    with pytest.raises(ValueError, match="loop_search.linear_window"):
        Slam("egm", config={"loop_search": {"linear_window": -1}})
    # GMapping closes loops only through its particles; egm also searches its old keyframes.
    assert Slam("gm").config()["loop_search"]["enabled"] is False
    assert Slam("egm").config()["loop_search"]["enabled"] is True


def test_misspelt_config_key_is_an_error_not_ignored():
    # Regression: SlamConfig took unknown keys silently, so a typo ran the preset unchanged.
    with pytest.raises(ValueError, match="unknown field `jitter.fracton`"):
        Slam("egm", config={"jitter": {"fracton": 0.2}})
    with pytest.raises(ValueError, match="unknown field `partcles`"):
        Slam("gm", config={"partcles": 5})


def test_scans_may_change_their_beam_count():
    slam = Slam("egm", particles=3)
    r = np.full(10, 2.0, dtype=np.float32)
    slam.update((0, 0, 0), LaserScan(r, -1.0, 0.2, range_max=30.0))
    slam.update((0.1, 0, 0), LaserScan(r[:9], -0.9, 0.2, range_max=30.0, stamp=0.1))
    slam.update(
        (1.2, 0, 0), LaserScan(np.full(31, 2.0, np.float32), -1.5, 0.1, range_max=30.0, stamp=0.2)
    )
    assert slam.scans_processed == 3


def test_nan_and_inf_ranges_follow_rep117():
    slam = Slam("egm", particles=3)
    r = np.full(10, 2.0, dtype=np.float32)
    r[2], r[3] = np.nan, np.inf
    scan = LaserScan(r, -1.0, 0.2, range_max=30.0)
    assert slam.update((0, 0, 0), scan)
    with pytest.raises(ValueError, match="angle_increment"):
        slam.update((0, 0, 0), LaserScan(r, -1.0, 0.0, range_max=30.0, stamp=0.1))
    with pytest.raises(ValueError, match="odom"):
        slam.update((np.nan, 0, 0), scan.replace(stamp=0.1))


def test_relations_without_matching_stamps_is_an_error(tmp_path):
    traj = write(tmp_path, "t.tum", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n")
    rel = write(tmp_path, "r.relations", "50 60 1 0 0 0 0 0\n")
    with pytest.raises(ValueError, match="no relation"):
        egm_py.evaluate_relations(str(traj), str(rel))
    ok = write(tmp_path, "ok.relations", "1.0 2.0 1 0 0 0 0 0\n")
    r = json.loads(egm_py.evaluate_relations(str(traj), str(ok)))
    assert r["matched"] == 1 and r["trans"]["mean"] < 1e-9


def test_from_arrays_checks_shapes():
    with pytest.raises(ValueError, match="odom"):
        LaserLog.from_arrays(
            np.zeros(3), np.zeros((2, 3)), np.zeros((3, 5), np.float32), -1.0, 0.5, 0.0, 10.0
        )
    with pytest.raises(ValueError, match="ranges"):
        LaserLog.from_arrays(
            np.zeros(3), np.zeros((3, 3)), np.zeros((2, 5), np.float32), -1.0, 0.5, 0.0, 10.0
        )


def test_a_one_scan_log_takes_its_per_scan_arrays_as_arrays():
    # A bag with a single scan gives one-element header arrays: per scan, not numbers
    # (numpy deprecates taking a one-element array as a number; it will be an error).
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = LaserLog.from_arrays(
            np.zeros(1),
            np.zeros((1, 3)),
            [np.full(23, 2.0, np.float32)],
            np.array([-1.5], np.float32),
            np.array([0.125], np.float32),
            np.array([0.0], np.float32),
            np.array([30.0], np.float32),
        )
    assert [str(w.message) for w in caught] == []
    assert np.isclose(log.scan(0).angle_min, -1.5)
    assert np.isclose(log.scan(0).angle_increment, 0.125)
    with pytest.raises(ValueError, match="angle_min"):
        LaserLog.from_arrays(
            np.zeros(2), np.zeros((2, 3)), np.zeros((2, 5), np.float32), [-1.0], 0.5, 0.0, 10.0
        )


def test_from_arrays_takes_scans_of_different_layouts():
    ranges = [np.full(n, 2.0, np.float32) for n in (180, 181, 361)]
    amin = np.radians([-89.5, -90.0, -90.0])
    log = LaserLog.from_arrays(
        np.array([0.0, 0.1, 0.2]),
        np.zeros((3, 3)),
        ranges,
        amin,
        np.radians([1.0, 1.0, 0.5]),
        0.0,
        [30.0, 30.0, 20.0],
    )
    assert [len(log.scan(i).ranges) for i in range(3)] == [180, 181, 361]
    assert np.isclose(log.scan(2).angle_increment, np.radians(0.5))
    assert log.scan(2).range_max == 20.0
    with pytest.raises(ValueError, match="angle_min: expected 3, got 2"):
        LaserLog.from_arrays(np.zeros(3), np.zeros((3, 3)), ranges, [0.0, 0.1], 0.1, 0.0, 9.0)
    with pytest.raises(ValueError, match="scan 1 angle_increment"):
        LaserLog.from_arrays(np.zeros(3), np.zeros((3, 3)), ranges, 0.0, [0.1, 0.0, 0.1], 0, 9)


def test_carmen_layouts_follow_beam_count_and_fov(tmp_path):
    text = flaser(180, 0.0) + flaser(181, 0.1) + flaser(361, 0.2) + flaser(360, 0.3)
    path = write(tmp_path, "mixed.clf", text)
    log = egm_py.open_log(path)
    got = [np.degrees([log.scan(i).angle_min, log.scan(i).angle_increment]) for i in range(4)]
    want = [(-89.5, 1.0), (-90.0, 1.0), (-90.0, 0.5), (-89.75, 0.5)]
    assert np.allclose(got, want, atol=1e-4)
    wide = egm_py.open_log(path, fov_deg=270.0)
    assert np.isclose(np.degrees(wide.scan(1).angle_min), -135.0)
    slam = Slam("egm", particles=3)
    slam.process_log(log)
    assert slam.scans_processed == 4
    for bad in (0.0, -10.0, 400.0, float("nan")):
        with pytest.raises(ValueError, match="flaser_fov"):
            LaserLog.read_carmen(str(path), fov_deg=bad)


def test_cli_fov_option_checks_its_value(tmp_path, capsys):
    log = write(tmp_path, "walk.clf", "".join(flaser(21, 0.1 * i, x=0.02 * i) for i in range(30)))
    out = tmp_path / "run"
    for bad, why in (("0", "must be > 0"), ("361", "<= 360"), ("wide", "not a number")):
        with pytest.raises(SystemExit) as e:
            main(["slam", str(log), "--fov", bad, "--out", str(out)])
        assert e.value.code == 2
        assert why in capsys.readouterr().err
    assert main(["slam", str(log), "--fov", "240", "--particles", "3", "--out", str(out)]) == 0
    assert json.loads((out / "run.json").read_text())["flaser_fov_deg"] == 240.0


def test_api_exposes_particles_map_and_trajectory(tmp_path):
    lines = "".join(
        flaser(20, 0.1 * i, [3.0 + 0.01 * (k % 5) for k in range(20)], x=0.02 * i)
        for i in range(80)
    )
    log = LaserLog.read_carmen(str(write(tmp_path, "walk.clf", lines)))
    slam = Slam("egm", particles=7, seed=3)
    slam.process_log(log)
    assert slam.particles.shape == (7, 4)
    assert np.isclose(slam.particles[:, 3].sum(), 1.0)
    grid, res, origin = slam.map()
    assert grid.ndim == 2 and res == 0.05 and len(origin) == 3
    assert (grid > 0.5).any() and (grid == 0).any()
    traj = slam.trajectory()
    assert traj.shape == (80, 4)
    assert np.allclose(traj[:, 0], log.stamps)
    # The counts behind the map: same extent, occupied exactly where hits/visits > 0.25.
    hits, visits, res2, origin2 = slam.map_counts()
    assert hits.shape == visits.shape == grid.shape and (res2, origin2) == (res, origin)
    assert (hits <= visits).all()
    p = np.divide(hits, visits, out=np.zeros_like(hits), where=visits > 0)
    assert np.array_equal(grid > 0.5, (visits > 0) & (p > 0.25))
    assert np.array_equal(grid < 0, visits == 0)


def test_cli_slam_writes_outputs(tmp_path):
    lines = "".join(flaser(20, 0.1 * i, [3.0] * 20, x=0.02 * i) for i in range(60))
    log = write(tmp_path, "walk.clf", lines)
    out = tmp_path / "run"
    assert main(["slam", str(log), "--particles", "5", "--out", str(out)]) == 0
    for f in ("map.pgm", "map.yaml", "map.png", "trajectory.tum", "trajectory.kitti", "run.json"):
        assert (out / f).stat().st_size > 0, f
    kitti = egm_py.read_kitti(str(out / "trajectory.kitti"))
    assert kitti.shape == (60, 3)
    run = json.loads((out / "run.json").read_text())
    assert run["scans"] == 60 and run["config"]["particles"] == 5
    assert len(run["per_update"]) == run["updates"] >= 2
    # A short walk comes back nowhere: no loop is found, none closed.
    assert run["loop_closures"] == 0
    assert all(u["loop_closure"] is None for u in run["per_update"])
    assert main(["slam", str(tmp_path / "missing.clf"), "--out", str(out)]) == 2


def test_aces_maps_with_small_local_error(datasets):
    """The first 2000 scans of ACES: the relations inside that span are matched closely."""
    log = egm_py.open_log(datasets / "aces" / "aces.clf")
    slam = Slam("egm", seed=1)
    slam.process_log(log, 0, 2000)
    r = json.loads(
        egm_py.evaluate_relations(slam.trajectory(), str(datasets / "aces" / "aces.relations"))
    )
    assert r["matched"] > 200
    assert r["trans"]["mean"] < 0.08, r["trans"]
    assert r["rot_deg"]["mean"] < 2.0, r["rot_deg"]


def test_gzipped_log_reads_like_the_plain_one(tmp_path):
    import gzip

    text = "".join(flaser(10, 0.1 * i, [2.0 + 0.1 * i] * 10, x=0.05 * i) for i in range(5))
    plain = write(tmp_path, "a.clf", text)
    gz = tmp_path / "a.clf.gz"
    gz.write_bytes(gzip.compress(text.encode()))
    a, b = LaserLog.read_carmen(str(plain)), LaserLog.read_carmen(str(gz))
    assert len(a) == len(b) == 5
    assert np.array_equal(a.odom, b.odom)
    assert np.array_equal(a.scan(4).ranges, b.scan(4).ranges)


def test_bag_gives_the_same_scans_as_the_log(datasets):
    pytest.importorskip("rosbags", reason="reading bags needs the optional rosbags package")
    bag = egm_py.open_log(datasets / "intel" / "intel.bag")
    log = egm_py.open_log(datasets / "intel" / "intel.clf")
    assert len(bag) == len(log)
    # Acquisition order (the log's file order), not stamp order: stamps match one to one.
    assert np.array_equal(bag.stamps, log.stamps)
    assert np.array_equal(bag.scan(5000).ranges, log.scan(5000).ranges)
    # Each scan carries the latest odometry written before it, as the log's lines do.
    assert np.allclose(bag.odom, log.odom, atol=1e-9)
    # The bag's header spreads 180 beams over [-90°, 90°]; the log's layout is centred.
    s = log.scan(0)
    fixed = egm_py.read_bag(
        datasets / "intel" / "intel.bag", beam_layout=(s.angle_min, s.angle_increment)
    )
    assert np.isclose(fixed.scan(0).angle_increment, s.angle_increment)
    assert np.isclose(fixed.scan(0).angle_min, s.angle_min)


def _unsigned_reversal_log(tmp_path):
    """Forward 1 m, back 1 m, forward 1 m at 0.5 m/s, ODOM at 10 Hz and FLASER at 5 Hz,
    the poses integrating the unsigned speed (as FR079's do): the reversal reads as
    forward travel. Returns the log and the true x of each scan."""
    tv = [0.5] * 20 + [-0.5] * 20 + [0.5] * 20
    lines, x, truth, true_x = [], 0.0, [], 0.0
    for k in range(60):
        if k:
            v = 0.5 * (tv[k - 1] + tv[k])
            x += 0.1 * abs(v)
            true_x += 0.1 * v
        t = 0.1 * k
        lines.append(f"ODOM {x:.6f} 0 0 {tv[k]} 0 0 {t:.6f} host {t:.6f}\n")
        if k % 2 == 0:
            lines.append(flaser(20, round(t, 6), [3.0] * 20, x=round(x, 6)))
            truth.append(true_x)
    return write(tmp_path, "reversing.clf", "".join(lines)), np.array(truth)


def test_odometry_that_wrote_reversals_as_forward_travel_is_rebuilt(tmp_path, capsys):
    path, truth = _unsigned_reversal_log(tmp_path)
    log = LaserLog.read_carmen(str(path))
    info = json.loads(log.odometry_info())
    assert info["repaired"] and info["scans_rebuilt"] == 30
    assert info["reversing_contradicting"] == info["reversing_intervals"] == 19
    assert np.allclose(log.odom[:, 0], truth, atol=1e-5), log.odom[:, 0]
    kept = LaserLog.read_carmen(str(path), repair_odometry=False)
    assert not json.loads(kept.odometry_info())["repaired"]
    assert kept.odom[:, 0].max() > 2.7  # the faulty chain: all of it "forward" travel
    out = tmp_path / "run"
    assert main(["slam", str(path), "--particles", "3", "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["odometry"]["repaired"]
    assert "reversals were turned back" in capsys.readouterr().err
    assert main(["slam", str(path), "--particles", "3", "--raw-odometry", "--out", str(out)]) == 0
    assert not json.loads((out / "run.json").read_text())["odometry"]["repaired"]
    assert "turned back" not in capsys.readouterr().err


def _held_odometry_log(tmp_path):
    """A robot driving along x at 0.4 m/s: ODOM at 8 Hz, FLASER at 5 Hz between the ODOM
    lines, each carrying the pose of the ODOM line before it (a held sample, as ACES's
    logger wrote them). Returns the log and the true x of each scan."""
    events = [(k / 8, "odom") for k in range(40)] + [(0.03 + k / 5, "scan") for k in range(24)]
    lines, held, truth = [], None, []
    for t, kind in sorted(events):
        if kind == "odom":
            held = round(0.4 * t, 6)
            lines.append(f"ODOM {held:.6f} 0 0 0.4 0 0 {t:.6f} host {t:.6f}\n")
        else:
            lines.append(flaser(20, round(t, 6), [3.0] * 20, x=held))
            truth.append(0.4 * round(t, 6))
    return write(tmp_path, "held.clf", "".join(lines)), np.array(truth)


def test_held_odometry_samples_take_the_odometry_at_the_scan_stamp(tmp_path, capsys):
    path, truth = _held_odometry_log(tmp_path)
    log = LaserLog.read_carmen(str(path))
    held = json.loads(log.odometry_info())["held"]
    assert held["moving_scans"] == held["held_scans"] == held["scans_interpolated"] == 24
    assert np.allclose(log.odom[:, 0], truth, atol=1e-5), log.odom[:, 0] - truth
    kept = LaserLog.read_carmen(str(path), repair_odometry=False)
    assert json.loads(kept.odometry_info())["held"]["scans_interpolated"] == 0
    lag = truth - kept.odom[:, 0]
    assert lag.min() >= 0 and lag.mean() > 0.015  # up to one ODOM period (5 cm) behind
    out = tmp_path / "run"
    assert main(["slam", str(path), "--particles", "3", "--out", str(out)]) == 0
    assert json.loads((out / "run.json").read_text())["odometry"]["held"]["scans_interpolated"]
    assert "interpolated at their stamp" in capsys.readouterr().err
    assert main(["slam", str(path), "--particles", "3", "--raw-odometry", "--out", str(out)]) == 0
    assert not json.loads((out / "run.json").read_text())["odometry"]["held"]["scans_interpolated"]
    assert "interpolated" not in capsys.readouterr().err


def test_aces_held_odometry_interpolated_agrees_better_with_short_relations(datasets, tmp_path):
    """ACES's scans carry the ODOM line before them; at their stamps the odometry is
    closer to the benchmark's sub-second relations (0.034 against 0.038 m) - the motion a
    scan matcher's odometry prior pulls towards. Intel's stamps run backwards (kept)."""
    log_path, rel = datasets / "aces" / "aces.clf", datasets / "aces" / "aces.relations"
    if not log_path.exists():
        pytest.skip(f"{log_path} not found (it lives in ../shared/datasets)")
    fixed = LaserLog.read_carmen(str(log_path))
    raw = LaserLog.read_carmen(str(log_path), repair_odometry=False)
    held = json.loads(fixed.odometry_info())["held"]
    assert held["held_scans"] >= 0.9 * held["moving_scans"] > 1000, held
    r = np.loadtxt(rel)
    short = tmp_path / "short.relations"
    np.savetxt(short, r[r[:, 1] - r[:, 0] < 1.0], fmt="%.6f")

    def error(log):
        traj = np.c_[log.stamps, log.odom]
        return json.loads(egm_py.evaluate_relations(traj, str(short)))["trans"]["mean"]

    assert error(fixed) < 0.95 * error(raw), (error(fixed), error(raw))
    intel = datasets / "intel" / "intel.clf"
    if intel.exists():
        info = json.loads(LaserLog.read_carmen(str(intel)).odometry_info())["held"]
        assert not info["stamps_ordered"] and info["scans_interpolated"] == 0, info


def test_aces_laser_lag_is_measured_and_its_odometry_agrees_better_in_rotation(datasets, tmp_path):
    """ACES's scans were taken before their stamps (a serial laser stamped on arrival):
    the offset measured from the scans' own turns puts the odometry closer to the
    benchmark's sub-second relations, in rotation and in translation, than at the stamps."""
    log_path, rel = datasets / "aces" / "aces.clf", datasets / "aces" / "aces.relations"
    if not log_path.exists():
        pytest.skip(f"{log_path} not found (it lives in ../shared/datasets)")
    measured = LaserLog.read_carmen(str(log_path))
    at_stamps = LaserLog.read_carmen(str(log_path), laser_time_offset=0.0)
    offset = json.loads(measured.odometry_info())["time_offset"]
    assert -0.2 < offset["applied"] < -0.02, offset
    assert offset["scans_shifted"] == len(measured) and offset["pairs"] > 500, offset
    kept = json.loads(at_stamps.odometry_info())["time_offset"]
    assert kept["given"] and kept["scans_shifted"] == 0, kept
    r = np.loadtxt(rel)
    short = tmp_path / "short.relations"
    np.savetxt(short, r[r[:, 1] - r[:, 0] < 1.0], fmt="%.6f")

    def error(log):
        traj = np.c_[log.stamps, log.odom]
        e = json.loads(egm_py.evaluate_relations(traj, str(short)))
        return e["trans"]["mean"], e["rot_deg"]["mean"]

    (t1, r1), (t0, r0) = error(measured), error(at_stamps)
    assert t1 < t0 and r1 < 0.95 * r0, ((t1, r1), (t0, r0))


def test_a_bad_laser_time_offset_is_refused_by_name(tmp_path, capsys):
    path, _ = _held_odometry_log(tmp_path)
    for bad in (float("nan"), 3.0):
        with pytest.raises(ValueError, match="laser_time_offset"):
            LaserLog.read_carmen(str(path), laser_time_offset=bad)
    for bad in ("soon", "5", "nan"):
        with pytest.raises(SystemExit):
            main(["slam", str(path), "--time-offset", bad, "--out", str(tmp_path / "x")])
        assert "--time-offset" in capsys.readouterr().err
    out = tmp_path / "given"
    args = ["slam", str(path), "--particles", "3", "--time-offset", "-0.1", "--out", str(out)]
    assert main(args) == 0
    offset = json.loads((out / "run.json").read_text())["odometry"]["time_offset"]
    assert offset["given"] and offset["applied"] == -0.1 and offset["scans_shifted"] > 0, offset


def test_fr079_odometry_is_rebuilt_and_agrees_better_with_the_relations(datasets):
    """FR079's ODOM poses integrate the unsigned speed (its scans confirm the velocity:
    the robot reverses); the rebuilt odometry is closer to the benchmark's relations."""
    log_path, rel = datasets / "fr079" / "fr079.clf", datasets / "fr079" / "fr079.relations"
    if not log_path.exists():
        pytest.skip(f"{log_path} not found (it lives in ../shared/datasets)")
    fixed = LaserLog.read_carmen(str(log_path))
    raw = LaserLog.read_carmen(str(log_path), repair_odometry=False)
    info = json.loads(fixed.odometry_info())
    assert info["repaired"] and info["reversing_contradicting"] >= 0.9 * info["reversing_intervals"]
    assert info["forward_contradicting"] <= 0.1 * info["forward_intervals"]

    def error(log):
        traj = np.c_[log.stamps, log.odom]
        return json.loads(egm_py.evaluate_relations(traj, str(rel)))["trans"]["mean"]

    assert error(fixed) < 0.9 * error(raw), (error(fixed), error(raw))  # 5.0 vs 6.5 m

    # Where the benchmark says the robot backed up by more than 0.3 m within 3 s, turning
    # less than 0.3 rad, the rebuilt odometry backs up too; the raw one drives forward.
    r = np.loadtxt(rel)
    backing = r[(r[:, 2] < -0.3) & (r[:, 1] - r[:, 0] < 3.0) & (np.abs(r[:, 7]) < 0.3)]

    def backs_up(log):
        stamps = log.stamps
        i = np.searchsorted(stamps, backing[:, 0] - 1e-6)
        j = np.searchsorted(stamps, backing[:, 1] - 1e-6)
        a, b = log.odom[i], log.odom[j]
        dx = np.cos(a[:, 2]) * (b[:, 0] - a[:, 0]) + np.sin(a[:, 2]) * (b[:, 1] - a[:, 1])
        return float(np.mean(dx < 0))

    assert len(backing) >= 10
    assert backs_up(fixed) > 0.9 and backs_up(raw) < 0.1, (backs_up(fixed), backs_up(raw))
