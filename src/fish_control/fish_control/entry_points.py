"""Console entry points of the fish_control nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()


def gait_generator() -> int:
    """``ros2 run fish_control gait_generator``."""
    from fish_control.gait_generator_node import main

    return main()


def heading_controller() -> int:
    """``ros2 run fish_control heading_controller``."""
    from fish_control.heading_controller_node import main

    return main()


def depth_controller() -> int:
    """``ros2 run fish_control depth_controller``."""
    from fish_control.depth_controller_node import main

    return main()
