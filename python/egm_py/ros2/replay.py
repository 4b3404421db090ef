"""`egm ros2 replay BAG`: plays a ROS 1/2 bag (read with rosbags) onto DDS with /clock, at
`rate` × real time, from `start` s for `duration` s — rosbag2 has no wheel. Scans, TF and
odometry are converted to rclpy messages before playback starts, so the timing holds."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from egm_py.logs import write_order
from egm_py.ros2 import base, msgs

#: Message types the player converts (bag type name → rclpy class importer).
TYPES = {
    "sensor_msgs/msg/LaserScan": ("sensor_msgs.msg", "LaserScan"),
    "sensor_msgs/msg/PointCloud2": ("sensor_msgs.msg", "PointCloud2"),
    "nav_msgs/msg/Odometry": ("nav_msgs.msg", "Odometry"),
    "tf2_msgs/msg/TFMessage": ("tf2_msgs.msg", "TFMessage"),
}


def _cls(msgtype: str):
    import importlib

    mod, name = TYPES[msgtype]
    return getattr(importlib.import_module(mod), name)


def convert(cls, src):
    """An rclpy message of class `cls` with the fields of a rosbags message `src` (fields
    the rclpy type lacks, like ROS 1's header.seq, are left out)."""
    out = cls()
    for name, typ in cls.get_fields_and_field_types().items():
        v = getattr(src, name)
        if "/" in typ and not typ.startswith("sequence<") and "[" not in typ:
            setattr(out, name, convert(type(getattr(out, name)), v))
        elif typ.startswith("sequence<") and "/" in typ:
            inner = typ[len("sequence<") : -1].split(",")[0]
            pkg, msg = inner.split("/")
            import importlib

            c = getattr(importlib.import_module(f"{pkg}.msg"), msg)
            setattr(out, name, [convert(c, x) for x in v])
        elif isinstance(v, np.ndarray):
            setattr(out, name, v.tolist() if v.dtype == np.uint8 and name != "data" else v)
        else:
            setattr(out, name, v)
    return out


def load(path: str | Path, topics: list[str], start: float = 0.0, duration: float | None = None):
    """[(bag time s, topic, rclpy message)] of `topics` in write order, those from `start`
    s after the bag's first message for `duration` s, and the static transforms (all)."""
    from rosbags.highlevel import AnyReader

    out, static = [], []
    with AnyReader([Path(path)]) as reader:
        t0 = reader.start_time * 1e-9
        conns = [c for c in reader.connections if c.topic in topics or c.topic == "/tf_static"]
        missing = set(topics) - {c.topic for c in conns}
        if missing:
            raise ValueError(f"{path}: topics {sorted(missing)} not in the bag")
        ordered = list(reader.messages(connections=conns))
        for k in write_order(reader, conns, len(ordered)):
            conn, t, raw = ordered[k]
            ts = t * 1e-9
            if conn.topic == "/tf_static":
                static.append(convert(_cls(conn.msgtype), reader.deserialize(raw, conn.msgtype)))
                continue
            if ts < t0 + start:
                continue
            if duration is not None and ts > t0 + start + duration:
                continue
            msg = convert(_cls(conn.msgtype), reader.deserialize(raw, conn.msgtype))
            out.append((ts, conn.topic, msg))
    return out, static


#: The most /clock messages the player sends per wall second.
CLOCK_WALL_HZ = 250.0


def _restamp(msg, stamp) -> None:
    if hasattr(msg, "header"):
        msg.header.stamp = stamp
    for tr in getattr(msg, "transforms", ()):
        tr.header.stamp = stamp


class Player:
    """Publishes loaded messages in bag-time order at `rate` × real time, /clock before
    each, after waiting until every topic has a subscriber (or `match_timeout` passed).
    `sent[topic]` lists (wall time of publishing, bag stamp) per message."""

    def __init__(
        self,
        node: Node,
        messages,
        static,
        rate: float = 1.0,
        restamp: bool = False,
        clock_hz: float = 100.0,
    ):
        if rate <= 0:
            raise ValueError(f"rate = {rate}: must be > 0")
        self.node, self.messages, self.rate = node, messages, rate
        self.restamp = restamp
        self.clock_hz = clock_hz
        self.clock = node.create_publisher(Clock, "/clock", 10)
        self.static_pub = node.create_publisher(
            type(static[0]) if static else Clock, "/tf_static", base.LATCHED
        )
        self.static = static
        self.pubs = {}
        for _t, topic, msg in messages:
            if topic not in self.pubs:
                qos = base.TF if topic == "/tf" else 10
                self.pubs[topic] = node.create_publisher(type(msg), topic, qos)
        self.sent: dict[str, list[tuple[float, float]]] = {k: [] for k in self.pubs}

    def wait_for_subscribers(self, topics, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(self.pubs[t].get_subscription_count() > 0 for t in topics if t in self.pubs):
                return True
            time.sleep(0.02)
        return False

    def play(self) -> None:
        for m in self.static:
            self.static_pub.publish(m)
        if not self.messages:
            return
        t_bag0 = self.messages[0][0]
        t_wall0 = time.monotonic()
        # /clock also ticks between messages (as `ros2 bag play --clock`), every `tick` s of
        # bag time, at most CLOCK_WALL_HZ a wall second: sim-time timers keep their rate.
        tick = max(1.0 / self.clock_hz, self.rate / CLOCK_WALL_HZ)
        next_tick = t_bag0 + tick
        clock_t = -math.inf

        def sleep_until(t_bag):
            wait = t_wall0 + (t_bag - t_bag0) / self.rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)

        for ts, topic, msg in self.messages:
            while not self.restamp and next_tick < ts:
                sleep_until(next_tick)
                if next_tick > clock_t:
                    clock_t = next_tick
                    self.clock.publish(Clock(clock=msgs.to_stamp(next_tick)))
                next_tick += tick
            sleep_until(ts)
            if self.restamp:
                _restamp(msg, msgs.to_stamp(time.time()))
            elif ts >= clock_t:  # /clock never runs backwards, even where the stamps do
                clock_t = ts
                self.clock.publish(Clock(clock=msgs.to_stamp(ts)))
            self.pubs[topic].publish(msg)
            self.sent[topic].append((time.monotonic(), ts))


def register_args(p: argparse.ArgumentParser) -> None:
    p.description = "Plays a ROS bag onto DDS with /clock."
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="× real time")
    p.add_argument("--start", type=float, default=0.0, help="s after the bag's start")
    p.add_argument("--duration", type=float, default=None, help="s to play")
    p.add_argument("--topics", nargs="+", default=["/scan", "/tf"])
    p.add_argument("--wait", default="/scan", help="wait for a subscriber on this topic")
    p.add_argument(
        "--restamp", action="store_true", help="stamp with the wall clock, publish no /clock"
    )


def main(args: argparse.Namespace, ros_args: list[str] | None) -> int:
    import rclpy

    messages, static = load(args.bag, args.topics, args.start, args.duration)
    rclpy.init(args=ros_args)
    try:
        node = Node("egm_replay")
        player = Player(node, messages, static, args.rate, args.restamp)
        if args.wait and not player.wait_for_subscribers([args.wait], 30.0):
            node.get_logger().warning(f"no subscriber on {args.wait}; playing anyway")
        player.play()
        node.get_logger().info(f"{len(messages)} messages played at {args.rate}×")
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0
