# Pectoral yaw gait: net yaw rate over fin amplitude x the left fin's phase, full model.
# Paper: section 5.3 "Yaw control", figure 10: u3 = a sin(w t), u4 = a cos(w t) (left phase
#   pi/2); the paper gives no values, the base scenario uses 0.1 rad and 10 rad/s. Phase 0
#   is the dolphin gait, pi the kicking gait.
scenario: ../scenarios/pectoral_yaw.yaml
duration: 10.0
sampling: grid
parameters:
  amplitude:
    keys:
      - joints.pectoral_right.terms[0][0]
      - joints.pectoral_left.terms[0][0]
    linspace: [0.05, 0.3, 6]
    unit: rad
  phase:
    keys:
      - joints.pectoral_left.terms[0][2]
    linspace: [0.0, 5.497787143782138, 8]   # 0 ... 7 pi / 4
    unit: rad
metrics: [yaw_rate, yaw_change, forward_speed, roll_change, depth_change, path_length]
heatmap: {x: phase, y: amplitude, metric: yaw_rate}
