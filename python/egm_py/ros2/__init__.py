"""ROS 2 nodes of egm (issue 16): `slam` (a drop-in for slam_gmapping), `localize` (AMCL with
nav2_amcl's interface), `fuse` (pointcloud_to_laserscan + the scan merger), `sim` (the rapier
world as a simulator) and `bringup` (the three as separate processes).

Run them with `egm ros2 NODE --ros-args ...` (see docs/ros2.md). They need the optional ROS 2
part of the environment (`scripts/setup_ros2.sh`: Python 3.11, the ros-kilted-* wheels and a
locally built tf2_msgs); `available()` tells whether it is there and, if not, why.
"""

from __future__ import annotations

NODES = ("slam", "localize", "fuse", "sim")


def available() -> tuple[bool, str]:
    """(True, "") when rclpy and the message packages import, else (False, the reason)."""
    import sys

    if sys.version_info[:2] != (3, 11):
        return False, f"the ROS 2 kilted wheels are cp311 only; this is Python {sys.version[:4]}"
    try:
        import diagnostic_msgs.msg  # noqa: F401
        import geometry_msgs.msg  # noqa: F401
        import nav_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
        import rosgraph_msgs.msg  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
        import tf2_msgs.msg  # noqa: F401
    except ImportError as e:
        return False, f"the ROS 2 extra is not installed (scripts/setup_ros2.sh): {e}"
    return True, ""
