"""A bad parameter stops every egm node at start-up with one line (exit 2); every node
ends with exit status 0 on Ctrl-C, also under sim time with no /clock (its
threads asleep on a stopped clock): a thread left running into interpreter finalization is
killed inside rclpy's C++ and aborts the process (SIGABRT, "terminate called without an
active exception"), which lost the node's outputs in about half the runs before."""

from __future__ import annotations

import time

import pytest
from ros2_support import ros2  # noqa: F401 - fixture

#: The slam node raced most often (its TF thread sleeps on the ROS clock); 4 runs of it
#: aborted 2 on average before the fix.
RUNS = {"slam": 4, "localize": 1, "fuse": 1, "sim": 1}
#: What a node needs to start at all (fuse refuses to run without an input).
PARAMS = {"fuse": {"laser_inputs": ["scan_front"], "cloud_inputs": ["camera/points"]}}


@pytest.mark.parametrize("node", sorted(RUNS))
def test_node_exits_cleanly_on_sigint_under_sim_time(ros2, node):  # noqa: F811
    from egm_py.ros2.harness import spawn, stop, wait_started

    env, _domain, tmp = ros2
    params = {"use_sim_time": node != "sim", **PARAMS.get(node, {})}
    for i in range(RUNS[node]):
        log = tmp / f"{node}-{i}.log"
        proc = spawn(node, params, env=env, log=log)
        # started (a slow host may take seconds to import rclpy), then its threads asleep
        wait_started(proc, log, node)
        time.sleep(1.0)
        code = stop(proc)
        assert code == 0, f"egm ros2 {node} run {i} exited {code}:\n{log.read_text()[-1500:]}"


@pytest.mark.parametrize(
    "node, param, needle",
    [
        ("slam", "particles:=-5", "`particles`"),
        ("slam", "delta:=0.0", "resolution"),
        ("slam", "laser_time_offset:=5.0", "laser_time_offset"),
        ("localize", "max_particles:=100000000", "MiB"),
        ("sim", "scenario:=nowhere", "nowhere.toml"),
    ],
)
def test_a_bad_parameter_stops_the_node_at_start_with_one_line(ros2, node, param, needle):  # noqa: F811
    """Refused at start-up (not at the first message), exit 2, one line naming it."""
    import subprocess
    import sys

    env, _domain, _tmp = ros2
    cmd = [sys.executable, "-m", "egm_py.cli", "ros2", node, "--ros-args", "-p", param]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
    errors = [ln for ln in r.stderr.splitlines() if "error:" in ln]
    assert r.returncode == 2, r.stderr
    assert len(errors) == 1 and needle in errors[0], r.stderr
    assert "Traceback" not in r.stderr and len(errors[0]) < 400, r.stderr


def test_a_stop_asked_for_while_the_node_starts_waits_for_it_then_tears_it_down(ros2):  # noqa: F811
    """Ctrl-C while the node is being made (a slow host, a large map) does not cut its
    constructor short (its threads would outlive the teardown): the node is finished, then
    closed as on any stop, exit 0. A second Ctrl-C (a start that hangs) stops at once."""
    import subprocess
    import sys

    env, _domain, _tmp = ros2
    script = """
import os, signal, sys, time
from rclpy.node import Node
from egm_py.ros2 import base

class Slow(Node):
    def __init__(self):
        super().__init__("egm_slow_start")
        for _ in range(int(sys.argv[1])):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)
        print("made", flush=True)

    def close(self):
        print("closed", flush=True)

sys.exit(base.run_node(Slow, []))
"""
    once = subprocess.run(
        [sys.executable, "-c", script, "1"], env=env, capture_output=True, text=True, timeout=60
    )
    assert once.returncode == 0, once.stderr
    assert once.stdout.split() == ["made", "closed"], once.stdout + once.stderr
    twice = subprocess.run(
        [sys.executable, "-c", script, "2"], env=env, capture_output=True, text=True, timeout=60
    )
    assert twice.stdout.split() == [], twice.stdout  # cut short: no node, nothing to close
    assert twice.returncode == 0 and "Traceback" not in twice.stderr, twice.stderr
