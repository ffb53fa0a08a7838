# Dolphin gait of the pectoral fins: forward speed over fin amplitude x frequency, full model.
# Paper: section 5.3, figure 8: u3 = u4 = a sin(w t), simulated at a = 0.1 rad, w = 10 rad/s
#   (experiment: 10 deg sin 12t, about 1 m in 20 s). Tail at rest.
scenario: ../scenarios/dolphin.yaml
duration: 10.0
sampling: grid
parameters:
  amplitude:
    keys:
      - joints.pectoral_right.terms[0][0]
      - joints.pectoral_left.terms[0][0]
    linspace: [0.05, 0.3, 6]
    unit: rad
  frequency:
    keys:
      - joints.pectoral_right.terms[0][1]
      - joints.pectoral_left.terms[0][1]
    linspace: [4.0, 16.0, 7]
    unit: rad/s
metrics: [forward_speed, net_speed, depth_change, pitch_change, yaw_rate, path_length]
heatmap: {x: frequency, y: amplitude, metric: forward_speed}
