"""Entry-point helper: one way for every node of the stack to start and stop."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException


def run_node(node_factory, args=None):
    """Initialise rclpy, spin the node built by ``node_factory`` and shut down cleanly.

    rclpy's default signal handlers turn SIGINT and SIGTERM into a context shutdown, which
    ends the spin with ``ExternalShutdownException``; both count as a clean stop, and so does
    an error raised by a callback that the shutdown interrupted.

    Parameters
    ----------
    node_factory : callable
        Called with no arguments after ``rclpy.init``; returns the node to spin.
    args : list of str, optional
        Command-line arguments (``--ros-args`` included); ``sys.argv`` when None.

    Returns
    -------
    int
        Process exit status: 0 on a clean stop, 1 when the node could not be built.
    """
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    status = 0
    try:
        node = node_factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, RuntimeError, OSError) as error:
        if node is not None and not rclpy.ok():
            # A callback was cut off by the shutdown itself (SIGINT during a publish): the
            # stop is still clean.
            print(f"[shutdown] callback interrupted: {type(error).__name__}: {error}",
                  file=sys.stderr)
        else:
            # Configuration errors end the process with a readable reason, not a traceback.
            print(f"[fatal] {type(error).__name__}: {error}", file=sys.stderr)
            status = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
