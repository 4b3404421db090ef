# egm ros2 slam — slam_gmapping's parameters (same names and defaults) plus egm's own.
# egm ros2 slam --ros-args --params-file slam.yaml [-r scan:=/base_scan]
slam_gmapping:
  ros__parameters:
    use_sim_time: false
    # frames (odometry: odom_frame -> base_frame from TF; laser mount: base_frame -> scan frame)
    base_frame: base_link
    odom_frame: odom
    map_frame: map
    map_update_interval: 5.0        # s of scan time between map publications
    transform_publish_period: 0.05  # s between map -> odom broadcasts (0: only after scans)
    throttle_scans: 1               # process every n-th scan
    # laser
    maxUrange: 80.0                 # beams are matched up to this range (m)
    maxRange: 0.0                   # clip ranges to this (m); 0: the scan's range_max
    # scan matcher
    sigma: 0.05
    kernelSize: 1
    lstep: 0.05
    astep: 0.05
    iterations: 5
    lsigma: 0.075
    ogain: 3.0
    lskip: 0
    minimumScore: 0.0
    # motion model
    srr: 0.1
    srt: 0.2
    str: 0.1
    stt: 0.2
    # filter
    linearUpdate: 1.0
    angularUpdate: 0.5
    temporalUpdate: -1.0
    resampleThreshold: 0.5          # ESS threshold (preset egm; gm resamples every update)
    particles: 30
    # map
    delta: 0.05
    occ_thresh: 0.25
    # accepted for launch-file compatibility, unused (egm's map grows by tiles; no
    # likelihood sampling around the match)
    xmin: -100.0
    ymin: -100.0
    xmax: 100.0
    ymax: 100.0
    llsamplerange: 0.01
    llsamplestep: 0.01
    lasamplerange: 0.005
    lasamplestep: 0.005
    # egm
    preset: egm                     # egm (ESS resampling + jitter) or gm (classic GMapping)
    seed: 0
    trajectory_out: ""              # TUM file written at shutdown ("" = none)
    scan_queue: 5                   # scans that may wait while the filter works; more are dropped
    map_out: ""                     # map_server YAML (+ PGM) written at shutdown ("" = none)
    no_return_range: 8.0            # no-return beams clear free space up to this (m)
    clear_from: 0.0                 # beams clear free space only from this far out (m; cameras-only: 1.3)
    tf_wait: 0.2                    # s a scan may wait for odometry TF to reach its stamp
    odom_lookup: latest             # a scan's odometry: latest received, before its stamp, interpolate
    laser_time_offset: 0.0          # s added to each scan's stamp (a laser stamped on arrival: < 0); within +-2
