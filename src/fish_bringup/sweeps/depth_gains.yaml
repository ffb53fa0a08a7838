# Depth-hold gains: settling time over the depth controller's kp x kd, full model, closed loop.
# Paper: section 6.2 "Depth control", figure 13: fins u3 = u4 = PID(e), kp = 78.7 deg/m,
#   kd = 7.87 deg/(m/s), ki = 7.87 deg/(m s), fins limited to 40 deg; started at the surface
#   with a target of 38 cm, the robot settled within 2 cm. The grid brackets the paper's kp
#   and kd (both on it); ki, the limits, the tail gait and the emulated sensors are the base
#   scenario's. Gains in the depth_controller node's units (deg per m, deg per m/s).
# Each sample is one vehicle of a closed-loop batch with its own controller state; the
#   metrics are those of `fish run` (settling within 2 cm of the cycle-averaged depth).
# Run: fish sweep src/fish_bringup/sweeps/depth_gains.yaml -o runs/sweeps
scenario: ../scenarios/depth_hold.yaml
sampling: grid
parameters:
  kp:
    keys: [controllers.depth.kp]
    values: [20.0, 40.0, 60.0, 78.7, 100.0, 130.0, 160.0]
    unit: deg/m
  kd:
    keys: [controllers.depth.kd]
    values: [0.0, 3.94, 7.87, 15.0, 25.0]
    unit: deg/(m/s)
metrics: [settling_time, overshoot, depth_error, depth_mean_error, forward_speed]
heatmap: {x: kp, y: kd, metric: settling_time}
