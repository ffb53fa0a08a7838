# Default parameters of the MCAP recorder (fish_bringup).
recorder:
  ros__parameters:
    output: run.mcap
    topics: [""]
