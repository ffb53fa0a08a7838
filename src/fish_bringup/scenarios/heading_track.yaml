# Heading tracking: cycle-averaged heading control with a tail bias (closed loop), full model.
# Paper: section 6.2 "Heading control", figure 12: u1 = 24 deg sin 14t + gamma,
#   u2 = 36 deg cos 14t + gamma, gamma = PID(theta3_d - theta3), kp = 0.32 deg/deg,
#   kd = 0.08 deg/(deg/s), ki = 0; the dashed target "changes over time". The paper does not
#   give the target's values: the schedule below (steps of 0.5 rad, held 25 s each) is ours.
#   Setpoint points are [t s, ENU yaw rad], held until the next point.
model: full
duration: 100.0
initial: {position: [0.0, 0.0, -0.5], rpy: [0.0, 0.0, 0.0]}
gait: {name: forward, amplitudes: [0.4188790204786391, 0.6283185307179586], frequency: 14.0}
controllers:
  heading:
    setpoint: [[0.0, 0.0], [25.0, 0.5], [50.0, 1.0], [75.0, 0.5]]
    kp: 0.32
    ki: 0.0
    kd: 0.08
sensors: {compass_rate: 8.0, pressure_rate: 20.0, command_rate: 50.0, model: emulated}
