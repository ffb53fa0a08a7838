"""Entry-point helper: one way for every node of the stack to start and stop.

A node must stop with status 0 and no traceback on one or two stop signals at any moment
of its life: while Python imports, while the node is built (a lifecycle driver opening its
port, services being created), while it spins, and while it is being torn down. ``ros2
launch`` stopped with Ctrl-C in a terminal sends SIGINT twice (the terminal's to the whole
process group, then launch's own), and a supervisor may follow with SIGTERM.

rclpy's own handlers cannot promise that: they chain to Python's, which raises
``KeyboardInterrupt`` wherever the main thread happens to be (inside ``destroy_node``, say),
and a signal that lands after rclpy has uninstalled its handler at shutdown kills the
process (exit status -2). So :func:`run_node` installs no rclpy handler; the signals are
caught by :mod:`fish_graph.stop_signals` (installed by the node's executable before the
heavy imports, or here at the latest). A signal before rclpy is initialised ends the
process at once; the first signal after that shuts the ROS context down, which wakes the executor
and ends the spin; a signal during construction makes the next rclpy call fail on the
invalid context, which is then a clean stop too. A third signal ends a node that hangs in
its teardown at once (status 1), so a stop can always be forced.

A stopped node's teardown never holds the interpreter. The node closes its own files, ports
and servers (:class:`ReleasedOnStop`); then its rcl node is finalised from a thread of
its own, outside the interpreter (through ctypes), which destroys the node's DDS participant
and so tells its peers at once that it left; the process then ends (``os._exit``), waiting
for that teardown :data:`MIDDLEWARE_TEARDOWN_LIMIT` at most. Deleting a Fast DDS reader or
writer while a peer leaves can deadlock (eProsima/Fast-DDS#6193, #6502), and at a stop every
peer is leaving: 2 of 200 stops of the whole graph under two busy loops hung there, in
rclpy's ``Node.destroy_node``, holding the interpreter, until the watchdog of
:mod:`fish_graph.stop_signals` ended them (status 1). A teardown that hangs now is left
behind: the operating system takes the participant, its sockets and its shared memory with
the process (the next participant on the domain removes the stale segments), and peers see
it go when its lease runs out (20 s by Fast DDS's default). The one deletion still under the
interpreter is the ``/rosout`` writer's, in the context's shutdown.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from typing import Callable, NoReturn, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from fish_graph import stop_signals
from fish_graph.events import NodeMixinBase

# Set by a supervisor (``fish run --ros``, or ``ros2 launch`` through the project's launch
# files) to its process id: the node then stops when its parent dies, however it dies, so no
# node outlives the process that started it.
SUPERVISOR_ENV = "FISH_SUPERVISOR_PID"
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
#: s a stopped node's middleware teardown may take before its process ends without it
#: (idle here: 0.02 s); well inside stop_signals.TEARDOWN_LIMIT.
MIDDLEWARE_TEARDOWN_LIMIT = 2.0


class ReleasedOnStop(NodeMixinBase):
    """Node mixin (``class N(ReleasedOnStop, Node)``): what it holds besides ROS entities.

    A node with files, serial ports or servers to close defines :meth:`release`.
    :func:`run_node` calls it when the node stops, once the context is shut down, before
    the node leaves the graph (see the module docstring); a node used in-process is released
    by ``destroy_node``.
    """

    def release(self) -> None:
        """Close the node's files, ports and servers; may be called more than once."""

    def destroy_node(self) -> None:
        """Release the node, then destroy its ROS entities."""
        self.release()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy: unannotated


def supervised_by_this_process() -> dict[str, str]:
    """Return the environment that makes a node started by this process stop with it.

    For ``fish run --ros`` and for the launch files' nodes (a launch file runs in the
    ``ros2 launch`` process): a launcher killed by SIGKILL, or one that exits without
    stopping what it started, leaves no node running.
    """
    return {SUPERVISOR_ENV: str(os.getpid())}


def _is_running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _stop_with_supervisor() -> None:
    """Ask the kernel for SIGTERM when the parent dies, if a supervisor is named.

    The parent is the supervisor itself, or a wrapper it started the node through (a launch
    prefix such as ``xterm -e``), which ends with it.
    """
    supervisor = os.environ.get(SUPERVISOR_ENV, "")
    if not supervisor.isdigit() or not sys.platform.startswith("linux"):
        return
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != int(supervisor) and not _is_running(int(supervisor)):
        # The supervisor died before the request was made: stop as if signalled.
        os.kill(os.getpid(), signal.SIGTERM)


def run_node(node_factory: Callable[[], Node], args: Sequence[str] | None = None) -> NoReturn:
    """Initialise rclpy, spin the node built by ``node_factory``, stop it and end the process.

    SIGINT, SIGTERM and SIGHUP stop the node (see the module docstring); so does the
    context's shutdown from elsewhere (``ExternalShutdownException``). An error raised
    because the stop invalidated the context while the node was being built or a callback
    was running counts as a clean stop.

    Parameters
    ----------
    node_factory : callable
        Called with no arguments after ``rclpy.init``; returns the node to spin.
    args : sequence of str, optional
        Command-line arguments (``--ros-args`` included); ``sys.argv`` when None.

    The process ends here (see the module docstring) with status 0 on a clean stop, and
    1 when the node could not be built, failed while running or could not be released.
    """
    stop = stop_signals.install()
    _stop_with_supervisor()
    rclpy.init(
        args=list(sys.argv if args is None else args),
        signal_handler_options=SignalHandlerOptions.NO,
    )
    executor = SingleThreadedExecutor()
    stop.arm(rclpy.try_shutdown)
    node = None
    status = 0
    try:
        if not stop.stopping:
            node = node_factory()
            executor.add_node(node)
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as error:
        if stop.stopping or not rclpy.ok():
            # Cut off by the stop itself (a service created on the invalidated context, a
            # publish during the shutdown): the stop is still clean.
            print(
                f"[shutdown] stopped while {'running' if node else 'starting'} (a ROS "
                "call was cut short by the stop)",
                file=sys.stderr,
            )
        elif isinstance(error, (ValueError, RuntimeError, OSError)):
            # Configuration errors end the process with a readable reason, not a traceback.
            print(f"[fatal] {type(error).__name__}: {error}", file=sys.stderr)
            status = 1
        else:
            raise
    finally:
        # The context first: a stop signal's shutdown runs in the signal thread, and this
        # waits for it to finish (both hold the context's lock), so the executor and the
        # node are never torn down while the context's shutdown is still running.
        rclpy.try_shutdown()
        executor.shutdown()
    if isinstance(node, ReleasedOnStop):
        try:
            node.release()
        except Exception as error:
            print(f"[fatal] while stopping: {type(error).__name__}: {error}", file=sys.stderr)
            status = 1
    if node is not None:
        _leave_the_graph(node)
    _end_process(status)


def call_outside_the_interpreter(
    function: Callable[..., int], *args: object, limit: float
) -> int | None:
    """Call the C ``function`` from a thread of its own; wait ``limit`` s for it at most.

    A ctypes call releases the interpreter while it runs, so a call that never returns
    holds up nothing but its thread (a daemon: the process does not wait for it).

    Returns
    -------
    int or None
        What the function returned, or None if it had not returned in time.
    """
    returned: list[int] = []
    thread = threading.Thread(
        target=lambda: returned.append(function(*args)), name="teardown", daemon=True
    )
    thread.start()
    thread.join(limit)
    return returned[0] if returned else None


def _leave_the_graph(node: Node) -> None:
    """Finalise the rcl node outside the interpreter (see the module docstring)."""
    try:
        rcl = ctypes.CDLL("librcl.so")  # the library rclpy itself loaded
    except OSError as error:  # an rclpy built otherwise: the process ends without it
        print(f"[shutdown] middleware teardown skipped: {error}", file=sys.stderr)
        return
    rcl.rcl_node_fini.argtypes = [ctypes.c_void_p]
    rcl.rcl_node_fini.restype = ctypes.c_int
    # rclpy's own object still points at the finalised node: the process ends next.
    returned = call_outside_the_interpreter(
        rcl.rcl_node_fini, node.handle.pointer, limit=MIDDLEWARE_TEARDOWN_LIMIT
    )
    if returned is None:
        print(
            f"[shutdown] the middleware's teardown did not finish in "
            f"{MIDDLEWARE_TEARDOWN_LIMIT:g} s; ending without it",
            file=sys.stderr,
        )


def _end_process(status: int) -> NoReturn:
    """End the process with ``status``, its output flushed, and nothing more torn down."""
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)  # C stdio: the ROS console logger's lines
    os._exit(status)
