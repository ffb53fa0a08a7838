# Pitch and roll actuation: body rotation over the two pectoral fin angles, simplified model.
# Paper: section 5.2 "Pitch and roll actuation", figures 6-7: tail replaced by a 1 N thrust,
#   u3 = u4 (pitch) or u3 = -u4 (roll), 0.1-0.2 rad. The grid's diagonal is the pitch gait,
#   its anti-diagonal the roll gait. The buoyancy torque (h_b = 0.02 m) keeps the pitch
#   small, so a common fin angle shows mostly as a depth change (the heat map; positive fin
#   angle = leading edge down = deeper); the CSV has the pitch and roll changes too.
scenario: ../scenarios/pitch.yaml
sampling: grid
parameters:
  right_fin:
    keys:
      - joints.pectoral_right.bias
    linspace: [-0.2, 0.2, 9]
    unit: rad
  left_fin:
    keys:
      - joints.pectoral_left.bias
    linspace: [-0.2, 0.2, 9]
    unit: rad
metrics: [depth_change, pitch_change, roll_change, yaw_rate, forward_speed, net_speed]
heatmap: {x: right_fin, y: left_fin, metric: depth_change}
