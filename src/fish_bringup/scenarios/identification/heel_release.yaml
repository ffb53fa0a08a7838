# Identification: heel release. The robot is let go at rest, heeled 20 deg and nose up 10 deg,
# servos centred, and its roll and pitch decay are recorded (compass) with the depth.
# Identifies: body.buoyancy_center_height (the roll and pitch periods, through the metacentric
#   restoring moment m g h_b against inertia plus added inertia), body.rotational_damping_*
#   (the decay envelopes), body.buoyancy_excess (the depth drift). See fish_sim IDENTIFICATION.md.
model: full
duration: 20.0
initial: {position: [0.0, 0.0, -1.0], rpy: [0.349, 0.175, 0.0]}
joints:
  peduncle: {bias: 0.0}
  caudal: {bias: 0.0}
  pectoral_right: {bias: 0.0}
  pectoral_left: {bias: 0.0}
sensors: {compass_rate: 8.0, pressure_rate: 20.0, command_rate: 50.0, model: emulated}
