"""Console entry points of the fish_sim nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()


def simulator() -> int:
    """``ros2 run fish_sim simulator``."""
    from fish_sim.simulator_node import main

    return main()
