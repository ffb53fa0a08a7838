# Rudder turn: net yaw rate over the common tail bias and the gait amplitude, planar model,
# a random sample (the grid form is in forward.yaml).
# Paper: section 5.2 (the tail as a rudder: the forward gait biased away from the body line);
#   section 6.2 uses the same form for heading control: u1 = a sin(w t) + gamma,
#   u2 = a cos(w t) + gamma. Positive gamma swings the tail to starboard, which turns the fish
#   clockwise seen from above (negative yaw rate) at forward speed.
scenario: ../scenarios/rudder_turn.yaml
sampling: random
samples: 60
seed: 0
parameters:
  bias:
    keys:
      - joints.peduncle.bias
      - joints.caudal.bias
    range: [-0.3, 0.3]
    unit: rad
  amplitude:
    keys:
      - joints.peduncle.terms[0][0]
      - joints.caudal.terms[0][0]
    range: [0.1, 0.6]
    unit: rad
metrics: [yaw_rate, yaw_change, forward_speed, net_speed, mean_speed, path_length]
heatmap: {x: bias, y: amplitude, metric: yaw_rate}
