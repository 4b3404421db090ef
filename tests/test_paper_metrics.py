"""The paper's metrics as it defines them (distance Σ|v_x|Δt, the battery rule, CPU usage,
the velocity-stability criterion), its printed numbers as data, and the knobs Table 5 and
the conditions sweep need (initial spread, one camera + one LiDAR, odometry noise,
kidnap, the graph mapper)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from egm_py.experiments import paper_data
from egm_py.experiments.localize import LOCALIZED_UPDATES, converged_at
from egm_py.mission import metrics as mm

DT = 0.1


def trace(v: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """A command log (t, cmd v, cmd ω, odom v, odom ω) whose odometry follows `v`, `w`."""
    w = np.zeros_like(v) if w is None else w
    t = np.arange(len(v)) * DT
    return np.column_stack([t, v, w, v, w])


def trapezoid() -> np.ndarray:
    """Ramp up to 0.5 m/s, cruise, ramp down, stop 2 s, again: an intended profile."""
    up = np.linspace(0.0, 0.5, 10)
    leg = np.concatenate([up, np.full(60, 0.5), up[::-1]])
    return np.concatenate([leg, np.zeros(20), leg])


def test_odometry_distance_is_the_sum_of_abs_speed_times_dt():
    v = np.full(101, 0.5)
    assert mm.odometry_distance(trace(v)) == pytest.approx(5.0)
    # Backing up counts as distance too (|v_x|).
    assert mm.odometry_distance(trace(-v)) == pytest.approx(5.0)
    # A gap in the stamps (the brake tick between legs) counts one period, not the gap.
    c = trace(v)
    c[50:, 0] += 3.0
    assert mm.odometry_distance(c) == pytest.approx(5.0)
    assert mm.odometry_distance(np.zeros((0, 5))) == 0.0


def test_battery_rule_and_cpu_usage():
    assert mm.battery_rule(51.8) == pytest.approx((0.518, 0.518))
    with pytest.raises(ValueError, match="distance"):
        mm.battery_rule(-1.0)
    with pytest.raises(ValueError, match="distance"):
        mm.battery_rule(math.nan)
    assert mm.cpu_usage_percent(3.0, 120.0) == pytest.approx(2.5)
    assert math.isnan(mm.cpu_usage_percent(3.0, 0.0))


def test_running_median_keeps_steps_and_drops_spikes():
    x = np.array([0.0] * 10 + [1.0] * 10)
    np.testing.assert_array_equal(mm.running_median(x, 5), x)
    spike = np.zeros(20)
    spike[7] = 5.0
    np.testing.assert_array_equal(mm.running_median(spike, 5), np.zeros(20))


def test_velocity_stability_tells_a_smooth_profile_from_a_dithering_one():
    v = trapezoid()
    smooth = mm.velocity_stability(trace(v), 0.5, 1.0)
    assert smooth["stable_v"] == 1.0 and smooth["unstable_v"] <= 0.05
    assert smooth["stable_w"] == 1.0
    # The same profile with a ±0.1 m/s dither at 2.5 Hz while driving (DWA switching).
    t = np.arange(len(v)) * DT
    dither = np.where(v > 0, 0.1 * np.sign(np.sin(2 * np.pi * 2.5 * t + 0.3)), 0.0)
    shaky = mm.velocity_stability(trace(v + dither), 0.5, 1.0)
    assert shaky["stable_v"] == 0.0 and shaky["unstable_v"] > 2 * mm.STABILITY_MAX_FRACTION
    # Turning: stop-and-go in ω (on 0.3 s, off 0.3 s) is not stable either.
    w = np.where((np.arange(len(v)) // 3) % 2 == 0, 0.8, 0.0)
    turn = mm.velocity_stability(trace(np.full(len(v), 0.2), w), 0.5, 1.0)
    assert turn["stable_w"] == 0.0 and turn["stable_v"] == 1.0
    # The threshold is relative to the limit: the dither is within 10 % of a 2 m/s limit.
    assert mm.velocity_stability(trace(v + dither), 2.0, 1.0)["stable_v"] == 1.0
    # Too short to judge.
    assert math.isnan(mm.velocity_stability(trace(np.ones(2)), 0.5, 1.0)["stable_v"])


def test_paper_tables_add_up_as_printed():
    # Per-segment sums give the printed totals (to rounding) ...
    for setup, segs in paper_data.TABLE1.items():
        d, t, g = paper_data.segment_totals(segs)
        pd_, pt, pg = paper_data.TABLE1_TOTALS[setup]
        assert t == pytest.approx(pt, abs=0.15) and g == pg
        # ... except the paper's FB_CL distance, 0.7 m short of its segments' sum.
        assert d == pytest.approx(pd_, abs=0.75 if setup == "FB_CL" else 0.1)
    for key, segs in paper_data.TABLE3.items():
        d, t, g = paper_data.segment_totals(segs)
        ld, lt = paper_data.TABLE3_L[key]
        pd_, pt, pg = paper_data.TABLE3_TOTALS[key]
        # RTAB-Map's totals include its L row (localizing first).
        assert d + ld == pytest.approx(pd_, abs=0.1) and t + lt == pytest.approx(pt, abs=0.1)
        assert g == pg
    for m, segs in paper_data.TABLE5.items():
        assert sum(s[0] for s in segs) == pytest.approx(paper_data.TABLE5_TOTALS[m][0])
    assert sum(paper_data.HEXAGON_PLANNED) == pytest.approx(14.0)


def test_localized_needs_consecutive_updates_within_bounds():
    far = (0.0, 0.0, 2.0, 0.1)
    near = (1.0, 0.5, 0.2, 0.1)
    assert converged_at([far, near, far, near, near]) is None
    errs = [far, far, *[near] * LOCALIZED_UPDATES, far]
    assert converged_at(errs) == 2
    assert converged_at([(0, 0, 0.2, 1.0)] * 5) is None  # right place, wrong heading


def test_hexagon_scenario_has_the_papers_segment_lengths():
    from egm_py.sim import World, scenario_path

    w = World.from_file(str(scenario_path("hexagon")), "F_CL", 0)
    pts = np.array([w.home[:2], *w.waypoints])
    lengths = np.hypot(*np.diff(pts, axis=0).T)
    np.testing.assert_allclose(lengths, paper_data.HEXAGON_PLANNED, atol=0.01)


def test_f_cl_is_one_camera_and_one_lidar():
    from egm_py.sim import SENSOR_SETUPS, World, scenario_path

    assert "F_CL" in SENSOR_SETUPS
    w = World.from_file(str(scenario_path("hexagon")), "F_CL", 0)
    for _ in range(10):
        w.step(0.0, 0.0, 0.1)
    kinds = {(r["type"], r["sensor"]) for r in w.read_sensors()}
    assert kinds == {("lidar", "lidar_front"), ("camera", "camera_front")}


def test_world_config_sets_the_odometry_noise_and_refuses_bad_values():
    from egm_py.sim import World, scenario_path

    path = str(scenario_path("hexagon"))
    perfect = {
        "odometry": {
            "alpha1": 0.0,
            "alpha2": 0.0,
            "alpha3": 0.0,
            "alpha4": 0.0,
            "scale_trans": 0.0,
            "scale_rot": 0.0,
        }
    }
    drift = {}
    for name, cfg in (("perfect", perfect), ("noisy", {"odometry": {"alpha3": 0.05}})):
        w = World.from_file(path, "none", 3, config=cfg)
        for _ in range(40):
            w.step(0.4, 0.2, 0.1)
        drift[name] = math.dist(w.true_pose[:2], w.odom_pose[:2])
    # Perfect wheels miss only the base's sideways slip in turns (millimetres); noisy ones
    # (σ ≈ 0.28 m over these 1.6 m) drift by decimetres.
    assert drift["perfect"] < 0.01 and drift["noisy"] > 0.05
    with pytest.raises(ValueError, match="odometry.alpha3"):
        World.from_file(path, "none", 0, config={"odometry": {"alpha3": -1.0}})
    with pytest.raises(ValueError, match="unknown field"):
        World.from_file(path, "none", 0, config={"odometri": {}})


def test_slam_initial_spread_spreads_the_particles():
    from egm_py import Slam

    s = Slam("egm", {"initial_spread": {"sigma_xy": 0.3, "sigma_theta": 0.1}}, particles=800)
    p = s.particles
    assert p[:, 0].std() == pytest.approx(0.3, rel=0.1)
    assert p[:, 2].std() == pytest.approx(0.1, rel=0.1)
    assert np.all(Slam("egm", particles=50).particles[:, :3] == 0.0)
    with pytest.raises(ValueError, match="initial_spread"):
        Slam("egm", {"initial_spread": {"sigma_xy": -1.0}})


def test_mission_config_takes_graph_kidnap_and_overlays():
    from egm_py.mission import MissionConfig

    MissionConfig(mapper="graph").validate()
    MissionConfig(kidnap=(20.0, 0.3, 0.2, 0.2), slam_config={}, world_config={}).validate()
    for bad, field in (
        ({"mapper": "rtabmap"}, "mapper"),
        ({"kidnap": (1.0, 0.3)}, "kidnap"),
        ({"kidnap": (-1.0, 0.0, 0.0, 0.0)}, "kidnap"),
        ({"slam_config": "x"}, "slam_config"),
    ):
        with pytest.raises(ValueError, match=field):
            MissionConfig(**bad).validate()


def test_kidnap_shifts_what_slam_sees_once_and_keeps_increments():
    from egm_py.geometry import Pose2
    from egm_py.mission import Mission, MissionConfig

    m = Mission(MissionConfig(scenario="hexagon", kidnap=(0.5, 0.3, 0.0, 0.2)))
    w = m.make_world(0)
    before = m._slam_odom(w)
    assert before == w.odom_pose
    for _ in range(10):
        w.step(0.3, 0.0, 0.1)
    a = Pose2(*m._slam_odom(w))
    # The jump: 0.3 m forward in the robot frame at the kidnap, heading +0.2 rad.
    odom = Pose2(*w.odom_pose)
    rel = odom.inverse() * a
    assert rel.x == pytest.approx(0.3, abs=1e-9) and rel.theta == pytest.approx(0.2)
    for _ in range(5):
        w.step(0.3, 0.0, 0.1)
    b = Pose2(*m._slam_odom(w))
    # After it, SLAM's odometry moves as the world's does.
    inc_slam = (a.inverse() * b).to_tuple()
    inc_world = (odom.inverse() * Pose2(*w.odom_pose)).to_tuple()
    np.testing.assert_allclose(inc_slam, inc_world, atol=1e-9)


def test_a_mission_maps_with_the_graph_back_end():
    from egm_py.mission import Mission, MissionConfig

    cfg = MissionConfig(scenario="hexagon", mapper="graph", waypoints=1, navigate=False)
    mission = Mission(cfg)
    mapping, nav = mission.run()
    assert nav is None and mapping.segments[0].reached
    grid, _res, _origin = mission.slam_map
    assert (grid > 0.5).sum() > 100  # walls and furniture mapped
    assert mapping.totals()["loc_error_mean"] < 0.2
