# Identification: the pectoral fins swept slowly at cruise. The forward gait (24/36 deg at
# 14 rad/s) holds a cruise speed; both fins follow 15 deg sin(0.8 t) (a 7.9 s period, slow
# against the 0.45 s tail cycle), so the robot dives and climbs.
# Identifies: pectoral_fins.lift_slope_per_deg (pitch and dive rate per fin angle, which
#   scales with the cruise speed squared), with body.buoyancy_center_height (the pitch the
#   fin moment reaches); the depth rate is the only view of the forward speed.
model: full
duration: 30.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
gait: {name: forward, amplitudes: [0.4188790204786391, 0.6283185307179586], frequency: 14.0}
joints:
  pectoral_right: {terms: [[0.2617993877991494, 0.8, 0.0]]}   # 15 deg sin 0.8t
  pectoral_left: {terms: [[0.2617993877991494, 0.8, 0.0]]}
sensors: {compass_rate: 8.0, pressure_rate: 20.0, command_rate: 50.0, model: emulated}
