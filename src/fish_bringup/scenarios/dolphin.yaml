# Forward dolphin gait of the pectoral fins (tail at rest), full model.
# Paper: section 5.3 "Forward dolphin locomotion", figure 8: u3 = u4 = u31 sin(w t),
#   u31 = u41 = 0.1 rad, w = 10 rad/s (directions [f3, [f0, f3]] and [f4, [f0, f4]]).
#   Expected: forward motion with zero net change of orientation.
model: full
duration: 20.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
joints:
  pectoral_right: {terms: [[0.1, 10.0, 0.0]]}   # 0.1 sin 10t
  pectoral_left: {terms: [[0.1, 10.0, 0.0]]}    # 0.1 sin 10t
