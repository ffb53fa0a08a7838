# Forward carangiform gait: mean forward speed over tail amplitude x frequency, planar model.
# Paper: section 5.2, figure 4: u1 = a sin(w t), u2 = a cos(w t), simulated at a = 0.4 rad,
#   w = 8 rad/s. Both tail joints take the same amplitude a (rad) and the same frequency w
#   (rad/s). 8 x 8 samples of 20 s (the base scenario's duration), each started from rest.
# Run: fish sweep src/fish_bringup/sweeps/forward.yaml -o runs/sweeps
# (keys with list indices go in block lists or quotes: a YAML flow list [a[0]] is invalid)
scenario: ../scenarios/forward.yaml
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
      - joints.caudal.terms[0][1]
    linspace: [2.0, 16.0, 8]
    unit: rad/s
metrics: [forward_speed, net_speed, mean_speed, path_length, yaw_rate, lateral_speed]
heatmap: {x: frequency, y: amplitude, metric: forward_speed}
