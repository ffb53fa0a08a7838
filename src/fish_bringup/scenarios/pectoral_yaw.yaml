# Pectoral fin yaw gait (forward motion and a net yaw), full model.
# Paper: section 5.3 "Yaw control", figure 10: u3 = u31 sin(w t), u4 = u41 cos(w t)
#   (direction [[f3, f0], [f4, f0]]). The paper gives no values; 0.1 rad and 10 rad/s (those
#   of the dolphin gait) are our assumption.
model: full
duration: 20.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
joints:
  pectoral_right: {terms: [[0.1, 10.0, 0.0]]}                  # 0.1 sin 10t
  pectoral_left: {terms: [[0.1, 10.0, 1.5707963267948966]]}    # 0.1 cos 10t
