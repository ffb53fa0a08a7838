"""Bring-up of the fish robot stack: launch, recording, scenarios, plots.

Modules import one way, bottom to top (none of them imports a module above it):

- :mod:`fish_bringup.scenario`: scenario files, their schema and validation;
- :mod:`fish_bringup.trajectory`: the time series of a run and its CSV;
- :mod:`fish_bringup.metrics`: the summary of a run (settling, overshoot, path);
- :mod:`fish_bringup.closed_loop`: the graph's closed loop in-process;
- :mod:`fish_bringup.runner`: headless runs on the fish_sim core;
- :mod:`fish_bringup.bag`, :mod:`fish_bringup.mission_bag`, :mod:`fish_bringup.plots`:
  recordings, their time series and the mission figure;
- :mod:`fish_bringup.graph_run`: a run through the multi-process ROS graph;
- the commands (:mod:`fish_bringup.run_cmd`, :mod:`fish_bringup.recording_cmds`,
  :mod:`fish_bringup.sweep`, :mod:`fish_bringup.brackets_cmd`) and, on top,
  :mod:`fish_bringup.cli`, the ``fish`` command.

This ``__init__`` imports nothing.
"""
