# Default parameters of the sensor drivers (fish_drivers). The real robot: transport serial.
hmr3300_driver:
  ros__parameters:
    transport: sim
    port: /dev/ttyUSB0
    baud: 19200
    frame_id: base_link
    field_order: heading,pitch,roll
    declination: 0.0
    autostart: true
pdcr4010_driver:
  ros__parameters:
    transport: sim
    port: /dev/ttyUSB1
    baud: 115200
    frame_id: pressure_link
    full_scale: 2.0
    water_density: 1000.0
    autostart: true
