"""The nodes' parameters: names and defaults of the packages they replace (slam_gmapping,
nav2_amcl, pointcloud_to_laserscan) and how they map onto egm's configs. No rclpy here,
so tests and tools can use the mapping without a ROS 2 environment."""

from __future__ import annotations

# ----- slam (slam_gmapping) -----
#: slam_gmapping's parameters with its defaults, plus egm's (preset, seed, trajectory_out).
SLAM = {
    "base_frame": "base_link",
    "odom_frame": "odom",
    "map_frame": "map",
    "map_update_interval": 5.0,
    "transform_publish_period": 0.05,
    "throttle_scans": 1,
    "maxUrange": 80.0,
    "maxRange": 0.0,  # 0: the scan's range_max
    "sigma": 0.05,
    "kernelSize": 1,
    "lstep": 0.05,
    "astep": 0.05,
    "iterations": 5,
    "lsigma": 0.075,
    "ogain": 3.0,
    "lskip": 0,
    "minimumScore": 0.0,
    "srr": 0.1,
    "srt": 0.2,
    "str": 0.1,
    "stt": 0.2,
    "linearUpdate": 1.0,
    "angularUpdate": 0.5,
    "temporalUpdate": -1.0,
    "resampleThreshold": 0.5,
    "particles": 30,
    "xmin": -100.0,
    "ymin": -100.0,
    "xmax": 100.0,
    "ymax": 100.0,
    "delta": 0.05,
    "occ_thresh": 0.25,
    "llsamplerange": 0.01,
    "llsamplestep": 0.01,
    "lasamplerange": 0.005,
    "lasamplestep": 0.005,
    # egm's own
    "preset": "egm",
    "seed": 0,
    "trajectory_out": "",
    "map_out": "",
    "scan_queue": 5,  # scans that may wait while the filter is busy (gmapping's filter: 5)
    "no_return_range": 8.0,
    # beams clear free space only from this far out (m): 0 for LiDARs; for a scan
    # projected from a tilted depth camera, where its view meets the floor band
    "clear_from": 0.0,
    "tf_wait": 0.2,
    # a scan's odometry (odom → base_frame): "latest" = the transform received last when
    # the scan arrives, as `egm slam` pairs a log's messages in acquisition order; "before"
    # = the latest at or before the scan's stamp; "interpolate" = tf2's lookup at the stamp.
    # On the Intel bag (whose stamps run backwards in places), "before" and "interpolate"
    # raise the relation error from 0.024 m to about 0.038 and 0.045-0.050 m.
    "odom_lookup": "latest",
    # s added to each scan's stamp before anything reads it (urg_node's time_offset): a
    # laser stamped when its scan arrives was read earlier (ACES -0.082 s, FR079 -0.126 s;
    # `egm slam --time-offset auto` measures it on a recorded log, run.json's
    # odometry.time_offset); within +-2 s
    "laser_time_offset": 0.0,
}

#: gmapping parameters egm accepts (so launch files carry over) but does not use: its map
#: grows by tiles (no fixed extent) and it does not sample the likelihood around the match.
SLAM_UNUSED = (
    "xmin",
    "ymin",
    "xmax",
    "ymax",
    "llsamplerange",
    "llsamplestep",
    "lasamplerange",
    "lasamplestep",
)


def slam_overlay(p: dict, preset_policy: str = "ess") -> dict:
    """The SlamConfig overlay (dict) of gmapping parameters `p` (missing ones default).
    `resampleThreshold` sets the ESS threshold when the preset resamples by ESS (egm); the
    gm preset resamples after every update, as the paper's GMapping does."""
    q = {**SLAM, **p}
    over = {
        "particles": int(q["particles"]),
        "resolution": float(q["delta"]),
        "usable_range": float(q["maxUrange"]),
        "no_return_range": float(q["no_return_range"]),
        "clear_from": float(q["clear_from"]),
        "beam_skip": int(q["lskip"]),
        "linear_update": float(q["linearUpdate"]),
        "angular_update": float(q["angularUpdate"]),
        "temporal_update": float(q["temporalUpdate"]),
        "minimum_score": float(q["minimumScore"]),
        "obs_gain": float(q["ogain"]),
        "map_occupied_threshold": float(q["occ_thresh"]),
        # GMapping's sampler applies `srt` as rotation noise from translation and `str` as
        # translation noise from rotation (the reverse of its documentation); egm's fields
        # mean what the names say (see MotionModel), so the two swap here: the same launch
        # parameters give the same noise as slam_gmapping.
        "motion": {
            "srr": float(q["srr"]),
            "srt": float(q["str"]),
            "str": float(q["srt"]),
            "stt": float(q["stt"]),
        },
        "matcher": {
            "kind": "hill_climb",
            "linear_step": float(q["lstep"]),
            "angular_step": float(q["astep"]),
            "iterations": int(q["iterations"]),
            "score": {
                "kernel": int(q["kernelSize"]),
                "score_sigma": float(q["sigma"]),
                "likelihood_sigma": float(q["lsigma"]),
            },
        },
        "seed": int(q["seed"]),
    }
    if preset_policy == "ess":
        over["resampling"] = {"policy": {"kind": "ess", "threshold": float(q["resampleThreshold"])}}
    return over


# ----- localize (nav2_amcl) -----
AMCL = {
    "alpha1": 0.2,
    "alpha2": 0.2,
    "alpha3": 0.2,
    "alpha4": 0.2,
    "base_frame_id": "base_footprint",
    "global_frame_id": "map",
    "odom_frame_id": "odom",
    "laser_likelihood_max_dist": 2.0,
    "laser_max_range": 100.0,
    "laser_min_range": -1.0,
    "laser_model_type": "likelihood_field",
    "max_beams": 60,
    "max_particles": 2000,
    "min_particles": 500,
    "pf_err": 0.05,
    "pf_z": 0.99,
    "recovery_alpha_fast": 0.0,
    "recovery_alpha_slow": 0.0,
    "resample_interval": 1,
    "sigma_hit": 0.2,
    "tf_broadcast": True,
    "transform_tolerance": 1.0,
    "update_min_a": 0.2,
    "update_min_d": 0.25,
    "z_hit": 0.5,
    "z_rand": 0.5,
    "set_initial_pose": False,
    "initial_pose.x": 0.0,
    "initial_pose.y": 0.0,
    "initial_pose.yaw": 0.0,
    "yaml_filename": "",  # map_server's: a map YAML instead of the map topic
    "map_topic": "map",
    "scan_topic": "scan",
    "first_map_only": False,
    "seed": 0,
    "tf_wait": 0.2,
}


def amcl_overlay(p: dict) -> dict:
    """The AmclConfig overlay of nav2_amcl parameters `p` (missing ones default). A
    negative laser range means "the scan's own" (nav2_amcl's convention): it is left out."""
    q = {**AMCL, **p}
    if q["laser_model_type"] != "likelihood_field":
        raise ValueError(
            f"laser_model_type = {q['laser_model_type']!r}: egm's AMCL has the"
            " likelihood_field model only"
        )
    over = {
        "min_particles": int(q["min_particles"]),
        "max_particles": int(q["max_particles"]),
        "kld_err": float(q["pf_err"]),
        "kld_z": float(q["pf_z"]),
        "update_min_d": float(q["update_min_d"]),
        "update_min_a": float(q["update_min_a"]),
        "resample_interval": int(q["resample_interval"]),
        "recover_alpha_slow": float(q["recovery_alpha_slow"]),
        "recover_alpha_fast": float(q["recovery_alpha_fast"]),
        "laser_max_beams": int(q["max_beams"]),
        "laser_z_hit": float(q["z_hit"]),
        "laser_z_rand": float(q["z_rand"]),
        "laser_sigma_hit": float(q["sigma_hit"]),
        "laser_likelihood_max_dist": float(q["laser_likelihood_max_dist"]),
        "odom_alpha1": float(q["alpha1"]),
        "odom_alpha2": float(q["alpha2"]),
        "odom_alpha3": float(q["alpha3"]),
        "odom_alpha4": float(q["alpha4"]),
        "seed": int(q["seed"]),
    }
    if q["laser_min_range"] >= 0:
        over["laser_min_range"] = float(q["laser_min_range"])
    if q["laser_max_range"] > 0:
        over["laser_max_range"] = float(q["laser_max_range"])
    return over


# ----- fuse (pointcloud_to_laserscan + the merger) -----
#: Output and per-cloud projection defaults (pointcloud_to_laserscan's names).
FUSE = {
    "target_frame": "base_link",
    "odom_frame": "odom",
    "min_height": 0.05,
    "max_height": 1.0,
    "angle_min": -3.141592653589793,
    "angle_max": 3.141592653589793,
    "angle_increment": 0.008726646259971648,  # 0.5°
    "range_min": 0.05,
    "range_max": 10.0,  # of a cloud's projection
    "output_range_max": 25.0,  # of the merged scan
    "use_inf": True,
    "inf_epsilon": 1.0,
    "scan_time": 0.1,  # output period (s)
    "timeout": 0.5,  # a sensor silent this long is stale
    "laser_inputs": [""],  # topics of LaserScan inputs
    "cloud_inputs": [""],  # topics of PointCloud2 inputs
    "filters": "",  # JSON list of egm filter dicts for every input, e.g. [{"type": "median"}]
    "tf_wait": 2.0,  # how long to wait for an input's mount in TF before identity
}


# ----- sim -----
#: The simulator node's parameters (egm's own).
SIM = {
    "scenario": "moderate",
    "setup": "AS",
    "seed": 0,
    "step": 0.05,  # s of simulated time per step
    "real_time_factor": 1.0,  # 0: as fast as possible
    "cmd_vel_timeout": 0.5,
    "autopilot": False,
    "autopilot_speed": 0.4,
    "autopilot_waypoints": 0,  # 0: all
    "autopilot_delay": 0.0,  # s of simulated time standing still before the tour
    "odom_frame": "odom",
    "base_frame": "base_link",
    "map_frame": "map",
    "duration": 0.0,  # s of simulated time, then stop stepping (0: forever)
}
