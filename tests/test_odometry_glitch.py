"""scripts/odometry_glitch.py: a heading glitch turns the odometry once and leaves every
other step as it was; a gap leaves out the lines of its span; bad input is named."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from egm_py import open_log

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "odometry_glitch.py"


def run(*args):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=60
    )


@pytest.fixture
def log(tmp_path):
    """A robot driving along a circle: 40 FLASER scans 0.1 s apart, an ODOM line at each."""
    lines = ["# a comment\n", "PARAM robot_width 0.5\n"]
    for i in range(40):
        t = 0.1 * i
        th = 0.02 * i
        x, y = math.sin(th) * 5, 5 - math.cos(th) * 5
        ranges = " ".join(["3.0"] * 180)
        pose = f"{x:.6f} {y:.6f} {th:.6f}"
        lines.append(f"ODOM {pose} 0.5 0.1 0 {t:.3f} host {t:.3f}\n")
        lines.append(f"FLASER 180 {ranges} {pose} {pose} {t:.3f} host {t:.3f}\n")
    p = tmp_path / "in.clf"
    p.write_text("".join(lines))
    return p


def steps(odom):
    """Each odometry pose relative to the one before (x, y, θ in the earlier frame)."""
    out = []
    for (x0, y0, t0), (x1, y1, t1) in zip(odom, odom[1:], strict=False):
        c, s = math.cos(t0), math.sin(t0)
        dx, dy = x1 - x0, y1 - y0
        out.append((c * dx + s * dy, -s * dx + c * dy, math.remainder(t1 - t0, math.tau)))
    return np.array(out)


def test_a_heading_glitch_turns_one_step_and_keeps_the_others(log, tmp_path):
    out = tmp_path / "h.clf"
    r = run(log, out, "heading", "--at", 2.0, "--turn", 1.4)
    assert r.returncode == 0, r.stderr
    before = steps(np.asarray(open_log(log).odom))
    after = steps(np.asarray(open_log(out).odom))
    assert before.shape == after.shape == (39, 3)
    jump = 19  # from scan 19 (t = 1.9) to scan 20 (t = 2.0)
    assert after[jump, 2] == pytest.approx(before[jump, 2] + 1.4, abs=1e-5)
    rest = np.delete(np.arange(39), jump)
    np.testing.assert_allclose(after[rest], before[rest], atol=1e-5)
    # Other lines are copied as they were.
    assert out.read_text().splitlines()[:2] == ["# a comment", "PARAM robot_width 0.5"]


def test_a_gap_leaves_out_its_span(log, tmp_path):
    out = tmp_path / "g.clf"
    assert run(log, out, "gap", "--at", 1.0, "--length", 1.0).returncode == 0
    stamps = [float(line.split()[-1]) for line in out.read_text().splitlines()[2:]]
    assert not [t for t in stamps if 1.0 <= t < 2.0]
    assert len(open_log(out).odom) == 30


def test_bad_input_is_named(log, tmp_path):
    r = run(log, tmp_path / "x.clf", "heading", "--at", 1.0)
    assert r.returncode == 2 and "--turn" in r.stderr
    r = run(log, tmp_path / "x.clf", "gap", "--at", 1.0, "--length", -1)
    assert r.returncode == 2 and "--length must be positive" in r.stderr
    bad = tmp_path / "bad.clf"
    bad.write_text(log.read_text() + "FLASER 180 1 2 3\n")
    r = run(bad, tmp_path / "x.clf", "heading", "--at", 1.0, "--turn", 0.5)
    assert r.returncode == 1 and "line 83" in r.stderr and "FLASER" in r.stderr
    r = run(tmp_path / "missing.clf", tmp_path / "x.clf", "gap", "--at", 1.0, "--length", 1)
    assert r.returncode == 1 and "missing.clf" in r.stderr
