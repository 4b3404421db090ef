"""Table 3's "L" row: the time and distance AMCL needs to localize from an unknown start
on the map a mission built (the paper: 0 for its EGM, which starts from a known pose;
3–13 m for RTAB-Map, which had to recognise a place first)."""

from __future__ import annotations

import math

#: Localized: the estimate within this distance (m) and heading (rad) of the truth ...
LOCALIZED_XY = 0.5
LOCALIZED_THETA = 0.3
#: ... on this many consecutive filter updates (the first of them is the moment counted).
LOCALIZED_UPDATES = 3
#: AMCL's particle bounds for the global start (ROS amcl's default max_particles).
GLOBAL_MAX_PARTICLES = 5000


class _Localized(Exception):
    pass


def converged_at(errors: list[tuple[float, float, float, float]]) -> int | None:
    """Index of the first of `LOCALIZED_UPDATES` consecutive updates whose (t, distance,
    xy error, heading error) are within the bounds; None if there is none."""
    run = 0
    for i, (_t, _d, exy, eth) in enumerate(errors):
        run = run + 1 if exy <= LOCALIZED_XY and eth <= LOCALIZED_THETA else 0
        if run == LOCALIZED_UPDATES:
            return i - LOCALIZED_UPDATES + 1
    return None


def localize_from_unknown_start(mission) -> dict:
    """After `mission` has mapped: a new world (seed + 2), AMCL started with
    `global_localization()` (particles over the whole free map), the robot driven through
    the tour by its true pose until AMCL holds the truth (`converged_at`). Returns
    loc_time (s), loc_distance (m, true distance driven) and loc_found (1/0); NaN when it
    never localized within the tour."""
    from egm_py.geometry import wrap_angle
    from egm_py.mission.metrics import MODULES
    from egm_py.mission.runner import AMCL_CONFIG
    from egm_py.nav import Amcl

    cfg = mission.cfg
    if mission.slam_map is None:
        raise ValueError("localize_from_unknown_start: run the mission's mapping first")
    grid, res, origin = mission.slam_map
    world = mission.make_world(cfg.seed + 2)
    nav = mission.make_navigator(world, grid, res, origin, clear_static=False)
    amcl = Amcl(
        grid,
        res,
        origin,
        config=AMCL_CONFIG,  # the mission's (egm_py.mission.runner)
        min_particles=cfg.amcl_min_particles,
        max_particles=max(cfg.amcl_max_particles, GLOBAL_MAX_PARTICLES),
        seed=cfg.seed + 2,
    )
    amcl.global_localization()
    errors: list[tuple[float, float, float, float]] = []
    start_t, start_d = world.time, world.distance_driven

    def update(state, scan, seg, views):
        if amcl.update(state.odom_pose, scan):
            (x, y, th), _ = amcl.estimate()
            tx, ty, tth = state.true_pose
            errors.append(
                (
                    state.time - start_t,
                    world.distance_driven - start_d,
                    math.hypot(x - tx, y - ty),
                    abs(wrap_angle(th - tth)),
                )
            )
            if converged_at(errors) is not None:
                raise _Localized

    cpu = dict.fromkeys(MODULES, 0.0)
    try:
        mission.drive(
            world,
            "localize",
            lambda state: state.true_pose,
            update,
            nav,
            mission.goals(world),
            cpu,
        )
    except _Localized:
        pass
    k = converged_at(errors)
    if k is None:
        return {"loc_time": math.nan, "loc_distance": math.nan, "loc_found": 0}
    t, d, _, _ = errors[k]
    return {"loc_time": float(t), "loc_distance": float(d), "loc_found": 1}


__all__ = ["converged_at", "localize_from_unknown_start"]
