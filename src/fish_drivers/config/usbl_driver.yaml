# Default parameters of the USBL acoustic positioning driver (fish_drivers usbl_driver); every
# declared parameter is here. In a navigation mission's graph (fish run --ros) and the
# robot's (hardware.launch.py navigation:=true). Default transport sim (the simulator's
# sim/odom rendered into $PSIMSSB sentences); the real system: transport serial, port the
# APOS output line.
# Parameters marked "configure" are read by the configure transition.
usbl_driver:
  ros__parameters:
    transport: sim                  # configure: serial | sim
    port: /dev/ttyUSB2              # configure: serial device (or pty / symlink)
    baud: 9600                      # configure: 8N1; match the positioning system's port
    rate: 1.0                       # configure: ping rate, Hz (sim: emulated)
    seed: 0                         # configure: emulator noise seed (sim)
    noise: true                     # configure: noise, outliers and dropouts (sim)
    reconnect_min_delay: 0.5        # configure: first reopen wait, s (doubles per failure)
    reconnect_max_delay: 8.0        # configure: largest reopen wait, s
    frame_id: map                   # world ENU, as the rest of the stack
    stale_warn: 3.0                 # s without a fix -> diagnostics WARN (3 pings)
    stale_error: 10.0               # s without a fix -> diagnostics ERROR
    lockstep: false                 # configure: lockstep progress per truth (sim only)
    delay: 0.0                      # wall s waited per truth message (sim; for tests)
    transponder: B01                # configure: the robot's transponder code ('' any)
    require_checksum: true          # configure: reject sentences without *hh
    transceiver_x: 0.0              # m, transceiver reference point in the map, east
    transceiver_y: 0.0              # m, north
    transceiver_depth: 0.5          # m, depth of the transceiver head (sim geometry)
    accuracy_scale: 1.0             # per-axis sigma / the sentence's expected accuracy
    default_accuracy: 1.0           # m, when the sentence's accuracy field is empty
    max_age: 10.0                   # s, largest receive - fix time (bad_time beyond)
    max_lead: 1.0                   # s, largest fix - receive time (clock offset)
    sound_speed: 1500.0             # configure (sim): m/s, nominal (fresh water 20 C: 1482)
    processing_delay: 0.1           # configure (sim): s, reply -> sentence
    turnaround: 0.0                 # configure (sim): s, transponder reply delay
    range_noise: 0.1                # configure (sim): m, slant-range sigma
    angle_noise: 0.5                # configure (sim): deg, bearing sigma per axis
    outlier_probability: 0.02       # configure (sim): multipath fixes
    outlier_max: 5.0                # configure (sim): m, longest extra path
    dropout_probability: 0.05       # configure (sim): pings without reply
    max_range: 500.0                # configure (sim): m, no reply beyond
    autostart: true                 # configure + activate at start (read-only)
