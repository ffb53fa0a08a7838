# Identification: the pectoral fins turned opposite ways at cruise. The forward gait at
# 14 rad/s with the right fin at +10 deg and the left at -10 deg (each leading edge down for
# a positive angle): the fins' lift makes a rolling moment and, through the heel, a turn,
# with the tail's recoil on top at 2.2 Hz (the compass's 8 Hz resolves it).
# Identifies: pectoral_fins.lift_slope_per_deg against body.buoyancy_center_height (the
#   steady heel), body.rotational_damping_* (roll and yaw rates), and the tail's
#   caudal_fin.lift_slope_per_deg and peduncle.mass through the recoil in yaw.
model: full
duration: 30.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
gait: {name: forward, amplitudes: [0.4188790204786391, 0.6283185307179586], frequency: 14.0}
joints:
  pectoral_right: {bias: 0.17453292519943295}    # +10 deg
  pectoral_left: {bias: -0.17453292519943295}    # -10 deg
sensors: {compass_rate: 8.0, pressure_rate: 20.0, command_rate: 50.0, model: emulated}
