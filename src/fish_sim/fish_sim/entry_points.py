"""Console entry points of the fish_sim nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()

simulator = stop_signals.entry_point("fish_sim.simulator_node")
