"""Console entry points of the fish_drivers nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()

hmr3300_driver = stop_signals.entry_point("fish_drivers.hmr3300_node")
pdcr4010_driver = stop_signals.entry_point("fish_drivers.pdcr4010_node")
