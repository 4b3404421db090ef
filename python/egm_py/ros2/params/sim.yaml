# egm ros2 sim — the rapier world as a simulator (publishes /clock: run the rest with
# use_sim_time: true).
egm_sim:
  ros__parameters:
    scenario: moderate              # simple, moderate, complex or a scenario TOML path
    setup: AS                       # sensor setup: AS, FB_CL, LRFB_C or FB_L
    seed: 0
    step: 0.05                      # s of simulated time per step
    real_time_factor: 1.0           # 0: as fast as possible
    cmd_vel_timeout: 0.5
    autopilot: false                # drive the reference tour through the waypoints
    autopilot_speed: 0.4
    autopilot_waypoints: 0          # 0: all
    autopilot_delay: 0.0            # s standing still before the tour
    odom_frame: odom
    base_frame: base_link
    map_frame: map
    duration: 0.0                   # s of simulated time (0: forever)
