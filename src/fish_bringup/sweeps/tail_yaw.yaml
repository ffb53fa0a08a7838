# Tail yaw gait (bracket turn): net yaw rate over tail amplitude x base frequency, planar model.
# Paper: section 5.2 "Yaw actuation", figure 5: u1 = a cos(w t), u2 = a cos(2 w t), simulated
#   at a = 0.4 rad, w = 3.5 rad/s (experiment: 48 deg, 5 rad/s). Both joints take the
#   amplitude a (rad); the caudal joint runs at twice the base frequency w (scale 2).
scenario: ../scenarios/tail_yaw.yaml
sampling: grid
parameters:
  amplitude:
    keys:
      - joints.peduncle.terms[0][0]
      - joints.caudal.terms[0][0]
    linspace: [0.1, 0.8, 8]
    unit: rad
  frequency:
    keys:
      - joints.peduncle.terms[0][1]
      - key: joints.caudal.terms[0][1]
        scale: 2.0
    linspace: [1.0, 8.0, 8]
    unit: rad/s
metrics: [yaw_rate, yaw_change, forward_speed, lateral_speed, net_speed, path_length]
heatmap: {x: frequency, y: amplitude, metric: yaw_rate}
