# Heading-tracking gains: settling time over the heading controller's kp x kd, full model.
# Paper: section 6.2 "Heading control", figure 12: tail bias gamma = PID(theta3_d - theta3),
#   kp = 0.32 deg/deg, kd = 0.08 deg/(deg/s), ki = 0, on the tail gait 24 deg sin 14t,
#   36 deg cos 14t. The grid brackets the paper's kp and kd (both on it); the target schedule
#   (steps of 0.5 rad every 25 s, ours: the paper gives none) and the emulated compass are
#   the base scenario's. Settling is timed from the last target change (75 s) within 2 deg
#   of the cycle-averaged yaw.
# Run: fish sweep src/fish_bringup/sweeps/heading_gains.yaml -o runs/sweeps
scenario: ../scenarios/heading_track.yaml
sampling: grid
parameters:
  kp:
    keys: [controllers.heading.kp]
    values: [0.1, 0.2, 0.32, 0.5, 0.8]
    unit: deg/deg
  kd:
    keys: [controllers.heading.kd]
    values: [0.0, 0.04, 0.08, 0.16, 0.3]
    unit: deg/(deg/s)
metrics: [settling_time, overshoot, heading_error, heading_mean_error, forward_speed]
heatmap: {x: kp, y: kd, metric: settling_time}
