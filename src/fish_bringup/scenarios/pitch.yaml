# Pitch turning, simplified body orientation model (tail replaced by a constant thrust).
# Paper: section 5.2 "Pitch and roll actuation", figure 6: u3 = u4 = 0.2 rad (the caption's
#   value; the text says 0.1 rad), thrust 1 N. Section 3.6 / 5 parameters (m = 2 kg,
#   h_b = 0.02 m, a = (0.15, 0.05, 0.075) m) come from the vehicle file's simplified block.
model: simplified
duration: 10.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
thrust: {magnitude: 1.0, direction: [1.0, 0.0, 0.0]}   # N, body frame, forward
joints:
  pectoral_right: {bias: 0.2}
  pectoral_left: {bias: 0.2}
