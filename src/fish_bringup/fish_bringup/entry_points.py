"""Console entry points of the fish_bringup nodes (see :mod:`fish_graph.stop_signals`).

The stop signals are caught before a node module's heavy imports.
"""

from fish_graph import stop_signals

stop_signals.install()


def recorder() -> int:
    """``ros2 run fish_bringup recorder``."""
    from fish_bringup.recorder_node import main

    return main()


def live_view() -> int:
    """``ros2 run fish_bringup live_view``."""
    from fish_bringup.live_view_node import main

    return main()


def lockstep_release() -> int:
    """``ros2 run fish_bringup lockstep_release``."""
    from fish_bringup.lockstep_release import main

    return main()
