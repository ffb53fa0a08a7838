# Default parameters of the simulator node (fish_sim).
simulator:
  ros__parameters:
    model: full
    vehicle: default
    step_rate: 500.0
    real_time_factor: 1.0
    imu_rate: 50.0
    pressure_rate: 50.0
    odom_rate: 50.0
    initial_position: [0.0, 0.0, 0.0]
    initial_rpy: [0.0, 0.0, 0.0]
