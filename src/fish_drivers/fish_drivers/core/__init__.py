"""Pure protocol layer of the fish robot's sensor drivers (no ROS client library, no wall clock).

Modules
-------
framing
    Line framer shared by both serial devices (bytes in any split -> complete lines) and the
    rejection counters every stream parser keeps.
timing
    Fixed-rate sample clock used by the device emulators (time is always an argument).
orientation
    Compass heading <-> ENU yaw, HMR3300 tilt <-> REP-103 roll/pitch, ZYX quaternions.
hmr3300
    Honeywell HMR3300 compass: commands, stream parser, mode detection and mode-switch
    policy, byte-exact device emulator.
pdcr4010
    Druck PDCR4010 pressure transducer behind the ADC bridge: line protocol, calibration,
    stream parser (Pa, depth), byte-exact bridge emulator.

Nothing here raises on bad input bytes: malformed input is rejected and counted. Invalid
*configuration* (a negative span, an impossible field order) raises ``ValueError`` at
construction, before any byte is read.
"""
