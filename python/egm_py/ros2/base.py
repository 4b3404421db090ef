"""What every egm node shares: QoS profiles, parameter declaration, the off-executor worker
that drops (and counts) what it cannot take, diagnostics, and `run_node`."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions

from egm_py.ros2.msgs import to_sec, to_stamp

#: egm's Fast DDS profile (a large shared-memory segment: see the file), for every node
#: and the test harness unless the user names their own (FASTDDS_DEFAULT_PROFILES_FILE).
FASTDDS_PROFILE = Path(__file__).with_name("params") / "fastdds.xml"

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # an rclpy without it
    EventsExecutor = None

#: map, map_metadata, /tf_static: the last message kept for late subscribers.
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Sensor inputs: best effort, matches reliable and best-effort publishers.
SENSOR = qos_profile_sensor_data
#: Wall time for timers that must run when /clock stops (status reports).
WALL = Clock(clock_type=ClockType.STEADY_TIME)
#: /tf (as tf2_ros): reliable, a deep queue.
TF = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def declare(node: Node, defaults: dict) -> dict:
    """Declares every parameter of `defaults` (name → default) and returns their values."""
    out = {}
    for name, default in defaults.items():
        out[name] = node.declare_parameter(name, default).value
    return out


class Worker:
    """One thread doing the heavy work off the executor, with a queue of `depth` items: an
    item that arrives while the thread is busy waits there if there is room, else it is
    dropped (counted). The executor never blocks, and nothing queues without bound."""

    def __init__(
        self, name: str, work: Callable, on_error: Callable[[Exception], None], depth: int = 1
    ):
        if depth < 1:
            raise ValueError(f"{name}: queue depth = {depth}: must be >= 1")
        self._work = work
        self._on_error = on_error
        self._cv = threading.Condition()
        self._queue: deque = deque()
        self._depth = depth
        self._busy = False
        self._stop = False
        self.received = 0
        self.dropped = 0
        self.done = 0
        self.busy_s = 0.0
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, item) -> bool:
        with self._cv:
            self.received += 1
            if len(self._queue) >= self._depth:
                self.dropped += 1
                return False
            self._queue.append(item)
            self._cv.notify()
            return True

    def _loop(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._queue or self._stop)
                if self._stop and not self._queue:
                    return
                item = self._queue.popleft()
                self._busy = True
            t = time.perf_counter()
            try:
                self._work(item)
            except Exception as e:  # a bad message must not kill the node
                self._on_error(e)
            self.busy_s += time.perf_counter() - t
            with self._cv:
                self._busy = False
                self.done += 1
                self._cv.notify_all()

    def drain(self, timeout: float = 10.0) -> None:
        """Waits until the queue is empty and the thread idle."""
        with self._cv:
            self._cv.wait_for(lambda: not self._queue and not self._busy, timeout)

    def stop(self) -> None:
        self.drain()
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self._thread.join(timeout=5.0)


class TfMessageFilter:
    """As tf2_ros's MessageFilter: messages wait here, in arrival order, until the TF edge
    of `frame` covers their stamp, or they have waited `tolerance` s of the node's clock
    (sim time under use_sim_time, so a simulator that lags behind the wall clock does not
    make them expire); then `ready(msg)` takes them. At most `depth` wait; the oldest gives
    way and is counted in `dropped`. Call `add` for each message and `release` when TF
    arrives, both from the executor thread."""

    def __init__(
        self, node: Node, tf, frame: str, tolerance: float, ready: Callable, depth: int = 10
    ):
        self._node, self._tf, self._frame = node, tf, frame
        self._tolerance, self._ready, self._depth = tolerance, ready, depth
        self._waiting: deque = deque()
        self.dropped = 0

    def add(self, msg) -> None:
        self._waiting.append(msg)
        if len(self._waiting) > self._depth:
            self.dropped += 1
            self._waiting.popleft()
        self.release()

    def release(self) -> None:
        if not self._waiting:
            return
        newest = self._tf.latest(self._frame)
        now = now_s(self._node)
        while self._waiting:
            t = to_sec(self._waiting[0].header.stamp)
            if (newest is None or newest < t) and now - t < self._tolerance:
                break
            self._ready(self._waiting.popleft())


def diagnostic(name: str, level: int, message: str, hardware_id: str = "", **values):
    s = DiagnosticStatus()
    s.level = level
    s.name = name
    s.message = message
    s.hardware_id = hardware_id
    s.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return s


def diagnostics(statuses, t: float) -> DiagnosticArray:
    a = DiagnosticArray()
    a.header.stamp = to_stamp(t)
    a.status = list(statuses)
    return a


OK, WARN, ERROR, STALE = (
    DiagnosticStatus.OK,
    DiagnosticStatus.WARN,
    DiagnosticStatus.ERROR,
    DiagnosticStatus.STALE,
)


def now_s(node: Node) -> float:
    """The node's clock (sim time under use_sim_time) in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class _DeferStop:
    """Signal handler while a node is being made: the first Ctrl-C / SIGTERM waits for the
    node to exist (its threads started, so its teardown can end them), a second one stops at
    once (a start-up that hangs)."""

    def __init__(self):
        self.asked = False

    def __call__(self, signum, frame):
        if self.asked:
            raise KeyboardInterrupt
        self.asked = True


def run_node(make: Callable[[], Node], argv: list[str] | None) -> int:
    """rclpy.init with `argv` (the --ros-args part), spins the node made by `make` until
    Ctrl-C / SIGTERM, then calls its `close()` (if any) and shuts down."""
    # Ctrl-C / SIGTERM end the spin with KeyboardInterrupt while the context is still valid,
    # so `close()` can still log and publish (rclpy's own handlers shut the context first).
    # egm's Fast DDS profile unless the user has one (read when the participant is made)
    os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(FASTDDS_PROFILE))
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    starting = _DeferStop()
    signal.signal(signal.SIGTERM, starting)
    signal.signal(signal.SIGINT, starting)
    node = ex = None
    try:
        # A stop asked for while the node is still starting (a slow host, a large map) is a
        # stop like any other, once the node exists: the teardown below, exit 0.
        node = make()
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, _interrupt)
        if starting.asked:
            raise KeyboardInterrupt
        # rclpy's EventsExecutor (C++ event queue) files several hundred messages a second
        # that the SingleThreadedExecutor, rebuilding its wait set per callback, cannot.
        ex = EventsExecutor() if EventsExecutor is not None else SingleThreadedExecutor()
        ex.add_node(node)
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)  # back in Python often: signals are handled
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # Teardown in order, every thread ended before the interpreter finalizes: a thread
        # still inside rclpy's C++ then is killed there and the process aborts.
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
        if ex is not None:
            ex.shutdown(timeout_sec=5.0)
            if node is not None:
                ex.remove_node(node)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        join = getattr(node, "join", None)
        if join is not None:
            join()
        del ex
    return 0
