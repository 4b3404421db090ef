"""`egm ros2 fuse` over real DDS: two LaserScan inputs, each published by a process of its
own (the Intel bag's scans, restamped); one is killed; the merged scan goes on and
~/status names the dead input."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from ros2_support import ros2  # noqa: F401 - fixture

BAG = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "intel" / "intel.bag"


def statuses(msg) -> dict:
    return {s.hardware_id: s for s in msg.status}


def test_fuse_keeps_publishing_when_an_input_dies_and_names_it(ros2):  # noqa: F811
    if not BAG.exists():
        pytest.skip(f"{BAG} not found (the Freiburg datasets live in ../shared/datasets)")
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from egm_py.ros2 import harness
    from egm_py.ros2.base import SENSOR
    from sensor_msgs.msg import LaserScan

    env, domain, tmp = ros2
    fuse = harness.spawn(
        "fuse",
        {"laser_inputs": ["/front/scan", "/rear/scan"], "timeout": 0.5, "tf_wait": 0.3},
        env,
        tmp / "fuse.log",
    )
    feeds = {
        name: harness.spawn(
            "replay",
            args=[str(BAG), "--restamp", "--duration", "120", "--topics", "/scan"],
            remap={"/scan": f"/{name}/scan"},
            env=env,
            log=tmp / f"{name}.log",
            name=f"feed_{name}",
        )
        for name in ("front", "rear")
    }
    logs = lambda: "\n".join(p.read_text() for p in tmp.glob("*.log"))  # noqa: E731
    try:
        with harness.Session("test_fuse", domain) as s:
            scans = s.listen(LaserScan, "/scan", SENSOR)
            status = s.listen(DiagnosticArray, "/egm_fuse/status", 10)

            def both_ok():
                if not status:
                    return False
                st = statuses(status[-1][1])
                return all(
                    st.get(t) is not None and st[t].level == DiagnosticStatus.OK
                    for t in ("/front/scan", "/rear/scan")
                )

            s.wait_until(both_ok, 40.0, "both inputs ok on ~/status\n" + logs())
            # (the status may say both are ok before the fourth merged scan has arrived)
            s.wait_until(lambda: len(scans) > 3, 10.0, "merged scans on /scan\n" + logs())
            beams = len(scans[-1][1].ranges)
            assert beams == 720  # 360° at 0.5°

            feeds["rear"].kill()  # SIGKILL: no goodbye
            feeds["rear"].wait(5)
            t_kill = time.monotonic()

            def rear_named():
                st = statuses(status[-1][1])
                return st["/rear/scan"].level == DiagnosticStatus.ERROR

            s.wait_until(rear_named, 5.0, "the dead input named on ~/status\n" + logs())
            n = len(scans)
            time.sleep(1.5)
            after = [m for t, m in scans if t > t_kill + 1.0]
            last = statuses(status[-1][1])
    finally:
        for p in (*feeds.values(), fuse):
            harness.stop(p)
    assert len(scans) - n >= 8, "the merged scan stopped after an input died"
    assert all(len(m.ranges) == beams for m in after)
    assert "stale" in last["/rear/scan"].message
    assert last["/front/scan"].level == DiagnosticStatus.OK
    summary = next(s for s in last.values() if s.hardware_id == "scan")
    assert "/rear/scan" in summary.message
