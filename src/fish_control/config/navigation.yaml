# Default parameters of the navigation nodes (fish_control estimator and path_follower),
# equal to the nodes' built-in defaults (a test checks it); src/fish_control/CONTROL.md,
# "Where the fish is", gives the filter's equations and tuning advice. Frames are REP-105's,
# map ENU, z = -depth. Parameters marked "start" are read once, at start.
estimator:
  ros__parameters:
    cruise_speed: 0.0              # start: the gait's cycle-averaged speed, m/s (0: learnt)
    initial_position: [0.0, 0.0]   # start: first estimate of x, y, m
    initial_position_std: 5.0      # start: its standard deviation, m
    initial_speed_std: 0.3         # start: speed correction's standard deviation, m/s
    yaw_std_deg: 1.0               # start: compass yaw error, deg (HMR3300 heading accuracy)
    speed_noise: 0.02              # start: cycle-averaged speed error, m/s
    current_noise: 0.0001          # start: current random walk, m^2/s^3
    speed_bias_noise: 0.001        # start: speed correction random walk, m^2/s^3
    drift_std: 0.3                 # start: drift angle (course - heading) std, rad
    drift_time: 2.0                # start: its correlation time, s
    fix_gate: 13.815510557964274   # start: chi^2 (2 dof) gate of a fix, 99.9 %
    fix_history: 30.0              # start: fixes older than this are refused, s
    map_frame: map                 # start
    odom_frame: odom               # start
    body_frame: base_link          # start
    publish_tf: false              # start: map -> odom -> base_link on /tf (the robot: true)
    lockstep: false                # start: simulated time, behind the drivers' progress
    lockstep_compass_source: hmr3300_driver
    lockstep_depth_source: pdcr4010_driver
    lockstep_fix_source: usbl_driver
path_follower:
  ros__parameters:
    lookahead: 1.0                 # line-of-sight lookahead, m (about two body lengths)
    estimate_timeout: 5.0          # s of the node's clock: an older estimate aborts a goal
    mission_waypoints: []          # start: [x1, y1, z1, x2, ...] followed without a goal
    mission_acceptance_radius: 0.5 # start: m
    lockstep: false                # start: act behind the estimator's progress
    lockstep_source: estimator     # start
