# Default parameters of the MCAP recorder (fish_bringup).
recorder:
  ros__parameters:
    output: run.mcap
    overwrite: false   # an existing output file is refused unless true
    topics: [""]
    scene: false   # true: also the robot's 3-D scene for Foxglove (rosbag2 readers refuse it)
