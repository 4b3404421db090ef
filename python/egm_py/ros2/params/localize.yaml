# egm ros2 localize — nav2_amcl's parameters (same names and defaults).
# egm ros2 localize --ros-args --params-file localize.yaml [-p yaml_filename:=map.yaml]
amcl:
  ros__parameters:
    use_sim_time: false
    alpha1: 0.2
    alpha2: 0.2
    alpha3: 0.2
    alpha4: 0.2
    base_frame_id: base_footprint
    global_frame_id: map
    odom_frame_id: odom
    laser_likelihood_max_dist: 2.0
    laser_max_range: 100.0          # -1: the scan's range_max
    laser_min_range: -1.0           # -1: the scan's range_min
    laser_model_type: likelihood_field
    max_beams: 60
    max_particles: 2000
    min_particles: 500
    pf_err: 0.05
    pf_z: 0.99
    recovery_alpha_fast: 0.0
    recovery_alpha_slow: 0.0
    resample_interval: 1
    sigma_hit: 0.2
    tf_broadcast: true
    transform_tolerance: 1.0
    update_min_a: 0.2
    update_min_d: 0.25
    z_hit: 0.5
    z_rand: 0.5
    set_initial_pose: false
    initial_pose.x: 0.0
    initial_pose.y: 0.0
    initial_pose.yaw: 0.0
    map_topic: map
    scan_topic: scan
    first_map_only: false
    yaml_filename: ""               # map_server's: load this map instead of the map topic
    seed: 0
    tf_wait: 0.2                    # s (node clock) a scan may wait for odometry TF at its stamp
