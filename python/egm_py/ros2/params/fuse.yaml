# egm ros2 fuse — pointcloud_to_laserscan's projection parameters plus the merger's inputs.
# egm ros2 fuse --ros-args --params-file fuse.yaml
egm_fuse:
  ros__parameters:
    use_sim_time: false
    laser_inputs: [/front_lidar/scan, /rear_lidar/scan]   # sensor_msgs/LaserScan topics
    cloud_inputs: [/camera_front/points]                  # sensor_msgs/PointCloud2 topics
    target_frame: base_link         # the merged scan's frame; inputs' mounts from TF
    odom_frame: odom                # odom -> target_frame on /tf: motion compensation
    # projection of clouds (pointcloud_to_laserscan)
    min_height: 0.05
    max_height: 1.0
    range_min: 0.05
    range_max: 10.0
    # the merged scan
    angle_min: -3.141592653589793
    angle_max: 3.141592653589793
    angle_increment: 0.008726646259971648
    output_range_max: 25.0
    use_inf: true
    inf_epsilon: 1.0
    scan_time: 0.1                  # s between merged scans
    timeout: 0.5                    # an input silent this long is stale (named on ~/status)
    filters: ""                     # JSON list of egm filters, e.g. '[{"type": "median", "half_window": 2}]'
    tf_wait: 2.0                    # s to wait for an input's mount before taking identity
