"""Driving egm's nodes from a script (bringup, tests, benchmarks): start a node as its own
process, and listen / publish from this one over DDS with a private rclpy context."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from egm_py.ros2.base import FASTDDS_PROFILE, EventsExecutor


def ros_env(domain_id: int | None = None, base: dict | None = None) -> dict:
    """The environment for a node process: loopback discovery only, a domain of its own."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(FASTDDS_PROFILE))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _param_words(params: dict) -> list[str]:
    words = []
    for k, v in params.items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        elif isinstance(v, (list, tuple)):
            v = "[" + ",".join(repr(x) if isinstance(x, str) else str(x) for x in v) + "]"
        words += ["-p", f"{k}:={v}"]
    return words


def spawn(
    node: str,
    params: dict | None = None,
    env: dict | None = None,
    log: str | Path | None = None,
    args: list[str] | None = None,
    remap: dict | None = None,
    name: str | None = None,
) -> subprocess.Popen:
    """`egm ros2 NODE [args] --ros-args -p k:=v ...` as a child process (its output to
    `log`), with this interpreter."""
    cmd = [sys.executable, "-m", "egm_py.cli", "ros2", node, *(args or []), "--ros-args"]
    cmd += _param_words(params or {})
    for a, b in (remap or {}).items():
        cmd += ["-r", f"{a}:={b}"]
    if name:
        cmd += ["-r", f"__node:={name}"]
    out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115 - closed by the child
    return subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)


def wait_started(proc: subprocess.Popen, log: str | Path, node: str, timeout: float = 60.0):
    """Until the node's log has its start line (`egm NODE…`, logged once it is made: its
    subscriptions, timers and threads up). Raises if the process ends or `timeout` passes."""
    needle = f"]: egm {node}"
    end = time.monotonic() + timeout
    while needle not in Path(log).read_text(errors="replace"):
        if proc.poll() is not None:
            raise RuntimeError(f"egm ros2 {node} exited {proc.returncode} before it started")
        if time.monotonic() > end:
            raise TimeoutError(f"egm ros2 {node}: no start line in {log} after {timeout:.0f} s")
        time.sleep(0.1)


def stop(proc: subprocess.Popen, timeout: float = 20.0) -> int:
    """SIGINT (the node shuts down cleanly and writes its outputs), then SIGKILL."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


class Session:
    """A private rclpy context with one node spun on a background thread.

    `listen(type, topic, qos)` returns a list that fills with (monotonic time, message);
    publishers are made with `node.create_publisher` as usual."""

    def __init__(self, name: str = "egm_harness", domain_id: int | None = None):
        # the nodes' Fast DDS profile here too (read when this process makes its first
        # participant)
        os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(FASTDDS_PROFILE))
        self.context = Context()
        kw = {"domain_id": domain_id} if domain_id is not None else {}
        rclpy.init(context=self.context, **kw)
        self.node = Node(name, context=self.context)
        self.executor = (
            EventsExecutor(context=self.context)
            if EventsExecutor is not None
            else SingleThreadedExecutor(context=self.context)
        )
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._run = True
        self._thread.start()

    def _spin(self) -> None:
        while self._run and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutdown race
                if not self._run:
                    return
                raise

    def listen(self, msg_type, topic: str, qos=10) -> list:
        got: list = []
        self.node.create_subscription(
            msg_type, topic, lambda m: got.append((time.monotonic(), m)), qos
        )
        return got

    def wait_until(self, cond, timeout: float, what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return
            time.sleep(0.05)
        raise TimeoutError(f"timed out after {timeout} s waiting for {what}")

    def close(self) -> None:
        self._run = False
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
