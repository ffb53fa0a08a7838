"""Console entry points of the fish_control nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()

gait_generator = stop_signals.entry_point("fish_control.gait_generator_node")
heading_controller = stop_signals.entry_point("fish_control.heading_controller_node")
depth_controller = stop_signals.entry_point("fish_control.depth_controller_node")
