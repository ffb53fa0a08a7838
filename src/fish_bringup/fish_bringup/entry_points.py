"""Console entry points of the fish_bringup nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()

recorder = stop_signals.entry_point("fish_bringup.recorder_node")
live_view = stop_signals.entry_point("fish_bringup.live_view_node")
lockstep_release = stop_signals.entry_point("fish_bringup.lockstep_release")
