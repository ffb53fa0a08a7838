"""Console entry points of the fish_drivers nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()


def hmr3300_driver() -> int:
    """``ros2 run fish_drivers hmr3300_driver``."""
    from fish_drivers.hmr3300_node import main

    return main()


def pdcr4010_driver() -> int:
    """``ros2 run fish_drivers pdcr4010_driver``."""
    from fish_drivers.pdcr4010_node import main

    return main()
