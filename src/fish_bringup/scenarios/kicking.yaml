# Forward kicking gait of the pectoral fins (tail at rest), full model.
# Paper: section 5.3 "Forward kicking locomotion", figure 9: u3 = -u4 = 0.1 sin 10t, rad.
#   Expected: forward motion with no net turn ("not quite as clean" as the dolphin gait).
model: full
duration: 20.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
joints:
  pectoral_right: {terms: [[0.1, 10.0, 0.0]]}    # 0.1 sin 10t
  pectoral_left: {terms: [[-0.1, 10.0, 0.0]]}    # -0.1 sin 10t
