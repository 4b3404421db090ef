"""`egm ros2 NODE [options] [--ros-args ...]`: egm's ROS 2 nodes (docs/ros2.md).

NODE is slam, localize, fuse or sim (ROS parameters after --ros-args, e.g. `-p seed:=1`
or `--params-file slam.yaml`), or replay / bringup (options of their own before it)."""

from __future__ import annotations

import argparse

NODES = ("slam", "localize", "fuse", "sim")
TOOLS = ("replay", "bringup")


def register(sub) -> None:
    p = sub.add_parser(
        "ros2",
        help="run an egm ROS 2 node (slam, localize, fuse, sim) or replay / bringup",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("node", choices=NODES + TOOLS)
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options, then --ros-args ...")
    p.set_defaults(func=run_ros2)


def split_ros_args(rest: list[str]) -> tuple[list[str], list[str]]:
    """(own options, rclpy argv) of the words after NODE: rclpy's start at --ros-args."""
    if "--ros-args" in rest:
        k = rest.index("--ros-args")
        return rest[:k], rest[k:]
    return rest, []


def run_ros2(args) -> int:
    from egm_py.ros2 import available

    ok, why = available()
    if not ok:
        raise OSError(f"the ROS 2 environment is missing: {why}")
    own, ros = split_ros_args(args.rest)
    argv = [f"egm-ros2-{args.node}", *ros]
    if args.node in NODES:
        if own:
            raise ValueError(
                f"egm ros2 {args.node}: unexpected {own!r} (ROS options go after"
                " --ros-args, e.g. --ros-args -p seed:=1)"
            )
        import importlib

        mod = importlib.import_module(f"egm_py.ros2.{args.node}")
        return mod.main(argv)
    import importlib

    mod = importlib.import_module(f"egm_py.ros2.{args.node}")
    parser = argparse.ArgumentParser(prog=f"egm ros2 {args.node}")
    mod.register_args(parser)
    return mod.main(parser.parse_args(own), argv)
