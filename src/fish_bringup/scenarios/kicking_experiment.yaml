# Kicking gait of the experiment, full model.
# Paper: section 6.1 "Oscillatory pectoral fin dolphin and kicking gaits":
#   u3 = 10 deg sin 12t, u4 = -10 deg sin 12t. The robot moved about 1 m in 20 s.
model: full
duration: 20.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
joints:
  pectoral_right: {terms: [[0.17453292519943295, 12.0, 0.0]]}    # 10 deg sin 12t
  pectoral_left: {terms: [[-0.17453292519943295, 12.0, 0.0]]}    # -10 deg sin 12t
