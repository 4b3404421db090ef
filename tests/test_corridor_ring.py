"""scripts/corridor_ring.py: the synthetic long-loop log reads as a CARMEN log, its
relations agree with its truth, and its loop-gap score tells a closed loop from an open one."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from egm_py import open_log

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "corridor_ring.py"


def run(*args):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=120
    )


def write_tum(path, poses):
    with open(path, "w") as f:
        for i, (x, y, th) in enumerate(poses):
            t = 100.0 + 0.1 * i
            f.write(f"{t:.6f} {x} {y} 0 0 0 {np.sin(th / 2)} {np.cos(th / 2)}\n")


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    stem = tmp_path_factory.mktemp("ring") / "r"
    proc = run(stem, "--width", 12, "--height", 10, "--laps", 1.2, "--seed", 7)
    assert proc.returncode == 0, proc.stderr
    return stem


def test_the_log_reads_and_its_relations_follow_the_truth(ring):
    log = open_log(f"{ring}.clf")
    truth = np.load(f"{ring}_truth.npy")
    assert len(log.stamps) == len(truth)
    rel = np.loadtxt(f"{ring}.relations")
    assert len(rel) > 400
    # every relation is the truth's motion between the scans at its stamps
    t1, t2 = ((rel[:, :2] - 100.0) / 0.1).round().astype(int).T
    a, b = truth[t1], truth[t2]
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    np.testing.assert_allclose(c * dx + s * dy, rel[:, 2], atol=1e-5)
    np.testing.assert_allclose(-s * dx + c * dy, rel[:, 3], atol=1e-5)
    # the odometry drifts: it is not the truth
    odom = np.asarray(log.odom)
    assert np.hypot(*(odom[-1, :2] - truth[-1, :2])) > 0.3


def test_the_loop_gap_is_zero_for_the_truth_and_large_for_the_odometry(ring, tmp_path):
    truth = np.load(f"{ring}_truth.npy")
    write_tum(tmp_path / "truth.tum", truth)
    out = run(ring, "--gap", tmp_path / "truth.tum")
    assert out.returncode == 0, out.stderr
    assert "loop gap 0.000 m" in out.stdout, out.stdout
    write_tum(tmp_path / "odom.tum", np.asarray(open_log(f"{ring}.clf").odom))
    out = run(ring, "--gap", tmp_path / "odom.tum")
    gap = float(out.stdout.split()[2])
    assert gap > 0.2, out.stdout


def test_bad_arguments_are_named(tmp_path):
    out = run(tmp_path / "r", "--width", 3)
    assert out.returncode == 2 and "--width 3.0" in out.stderr
    out = run(tmp_path / "missing", "--gap", tmp_path / "none.tum")
    assert out.returncode == 2 and "missing_truth.npy" in out.stderr
