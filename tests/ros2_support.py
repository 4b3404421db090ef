"""Shared by tests/test_ros2_*.py: skip without the ROS 2 extra, a DDS domain per test."""

from __future__ import annotations

import itertools
import os

import pytest

_ids = itertools.count()


def require_ros2():
    """Skips the test (with the reason) when the ROS 2 part of the environment is absent."""
    from egm_py.ros2 import available

    ok, why = available()
    if not ok:
        pytest.skip(f"ROS 2 tests need the ROS 2 extra (scripts/setup_ros2.sh): {why}")


def domain_id() -> int:
    """A DDS domain for one test: this process and the nodes it starts only (loopback
    discovery), distinct from other tests and parallel runs (by pid)."""
    return 1 + (os.getpid() * 7 + next(_ids)) % 100


@pytest.fixture
def ros2(tmp_path):
    """(environment for node processes, domain id, log dir) of one test."""
    require_ros2()
    from egm_py.ros2.harness import ros_env

    d = domain_id()
    return ros_env(d), d, tmp_path
