# Default parameters of the control nodes (fish_control); gains are the paper's (section 6.2).
gait_generator:
  ros__parameters:
    gait: forward
    amplitudes: [0.4, 0.4]
    frequency: 8.0
    rate: 50.0
heading_controller:
  ros__parameters:
    setpoint: 0.0
    kp: 0.32
    ki: 0.0
    kd: 0.08
depth_controller:
  ros__parameters:
    setpoint: 0.38
    kp: 78.7
    ki: 7.87
    kd: 7.87
    fin_limit: 40.0
    integral_limit: 0.15
