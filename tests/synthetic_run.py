"""A small recorded run for the recording, view and export tests: the built-in synthetic
drive mapped by SLAM, split into a "mapping" and a "navigation" phase (whose clock starts
again at 0, as the mission's second world does)."""

from __future__ import annotations

from egm_py import Slam, synthetic_drive
from egm_py.geometry import Pose2, compose_array
from egm_py.recording import Recorder, Recording

#: Ticks of each phase (the synthetic drive has 1233 scans at 10 Hz).
MAPPING, NAVIGATION = 300, 120


def record_synthetic(map_period: float = 5.0, particles_every: int = 10) -> Recorder:
    log, truth = synthetic_drive(0)
    slam = Slam("egm", particles=8, seed=0)
    rec = Recorder(map_period=map_period)
    rec.meta(robot_radius=0.3, scenario="synthetic", setup="one lidar", mapper="egm", seed=0)
    # SLAM's frame starts at its first pose; the world's at the truth's start (as a mission
    # anchors the map at home).
    home = Pose2(*truth[0, 1:])
    t0 = {"mapping": 0.0, "navigation": float(log.stamps[MAPPING])}
    for i in range(MAPPING + NAVIGATION):
        phase = "mapping" if i < MAPPING else "navigation"
        s, odom = log.scan(i), log.odom[i]
        t = s.stamp - t0[phase]
        slam.update(odom, s)
        rec.tick(phase, t, truth[i, 1:], home * slam.best_pose, odom, s)
        if i % particles_every == 0:
            rec.particles(phase, t, compose_array(home, slam.particles))
        if rec.wants_map(phase, t):
            grid, res, origin = slam.map()
            rec.map(phase, t, grid, res, home * origin)
    return rec


def expected_counts(rec: Recording) -> dict[str, int]:
    """Messages per topic that an export of `rec` must hold."""
    phases = rec.phases.values()
    ticks = sum(len(p) for p in phases)
    return {
        "/scan": ticks,
        "/odom": ticks,
        "/ground_truth": ticks,
        "/estimate": ticks,
        "/tf": ticks,
        "/map": sum(len(p.map_t) for p in phases),
        "/particlecloud": sum(len(p.particle_t) for p in phases),
    }
