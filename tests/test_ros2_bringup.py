"""`egm ros2 bringup`: sim, fuse and slam as three processes map the moderate office over
DDS (setup AS: two LiDARs, four RGB-D cameras), and the map scores like the in-process
mission's on the same tour; then sim, fuse and localize drive the tour again and AMCL stays
on the true pose on that map. The tour is cut to the first WAYPOINTS legs to keep the test
short (`egm ros2 bringup --scenario moderate --setup AS` runs all of them)."""

from __future__ import annotations

import argparse

from ros2_support import ros2  # noqa: F401 - fixture

WAYPOINTS = 2


def test_bringup_maps_the_moderate_office_like_the_in_process_mission(ros2):  # noqa: F811
    from egm_py.ros2 import bringup

    env, domain, tmp = ros2
    p = argparse.ArgumentParser()
    bringup.register_args(p)
    args = p.parse_args(
        ["--scenario", "moderate", "--setup", "AS", "--waypoints", str(WAYPOINTS),
         "--out", str(tmp), "--domain", str(domain), "--timeout", "240", "--compare"]
    )  # fmt: skip
    r = bringup.run(args, log=print)
    ours, ref = r["map"], r["in_process_map"]
    print(r)
    assert r["maps_published"] >= 2
    assert (tmp / "map.yaml").exists() and (tmp / "trajectory.tum").exists()
    assert ours["occupied_cells"] > 200
    # the same quality as the in-process mission's map, within a few points
    assert ours["precision"] >= ref["precision"] - 0.05, (ours, ref)
    assert ours["recall"] >= ref["recall"] - 0.05, (ours, ref)
    assert ours["precision"] > 0.8 and ours["recall"] > 0.6, ours
    # phase 2: AMCL on the saved map, from where the map started, along the same tour
    loc = r["localization"]
    assert loc["updates"] >= 10, loc
    assert loc["error_median"] < 0.15 and loc["error_max"] < 0.5, loc
