# Default parameters of the MCAP recorder (fish_bringup).
recorder:
  ros__parameters:
    output: run.mcap
    overwrite: false   # an existing output file is refused unless true
    topics: [""]
