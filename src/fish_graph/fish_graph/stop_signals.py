"""Stop signals, caught from the first line of a node's process: standard library only.

A node must stop with status 0 and no traceback on one or two stop signals at any moment
of its life, the half second of imports (rclpy, numpy, the models) included. Python's own
SIGINT handler raises ``KeyboardInterrupt`` wherever the main thread happens to be, so each
node's executable (``scripts/<node>`` of its package, installed in ``lib/<package>``) calls
:func:`run`, which calls :func:`install` before importing anything heavy. From then on
Python's handlers do nothing; the C-level part of Python's handling still writes the
signal's number to a wake-up pipe (``signal.set_wakeup_fd``) from whichever thread the
kernel chose, and a thread of ours reads it and acts: until
:func:`fish_graph.node_main.run_node` has a ROS context to shut down, a stop ends the
process at once (status 0, nothing to tear down); from then on it shuts the context down,
and a running node stops through it. The stopped process then ends without Python's
finalisation (:func:`fish_graph.node_main.run_node`), where a late signal would have its
default action again.

Before :func:`install` runs (the interpreter's start: 0.1 s idle, over a second with seven
nodes starting on two cores) the signals are blocked, so they wait: the executables start
Python through ``env --block-signal`` (GNU coreutils), blocked signals stay pending across
``exec``, and :func:`install` unblocks them once it handles them. What remains is the first
milliseconds of ``env`` itself, before it blocks them, where a signal has its default action
(the process ends with status -2, and prints nothing). A supervisor closes that too by
starting its nodes with the signals already blocked (:func:`blocked_in_children`), as
``fish run --ros`` does; ``ros2 launch`` cannot.
"""

from __future__ import annotations

import contextlib
import faulthandler
import importlib
import os
import signal
import socket
import sys
import threading
import time
from typing import Callable, Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# s after the first stop signal during which further ones are part of the same stop: a
# double Ctrl-C under ``ros2 launch`` brings three or four (the terminal's to the process
# group, and launch's own), and none of them may turn a clean stop into a failure. A signal
# that comes later while the node is still tearing down ends it without waiting (status 1).
FORCED_STOP_GRACE = 3.0
# s a stop may take, from the first signal, before the process ends itself: shorter than a
# supervisor waits before SIGTERM (5 s: fish run --ros, ros2 launch's sigterm_timeout). A
# node whose stop hangs in C code that holds the interpreter (the Fast DDS deletion deadlock
# that node_main's stop now avoids, or a device driver's close) cannot run Python any more,
# the reader thread of these signals included; faulthandler's watchdog is a C thread that
# needs no interpreter: it writes every thread's traceback to stderr (the node's log: where
# it hung) and ends the process with status 1.
TEARDOWN_LIMIT = 4.5
#: How faulthandler's watchdog opens its report, for a supervisor reading a node's log.
TEARDOWN_REPORT = "Timeout ("


class StopSignals:
    """The stop signals of this process, read off Python's wake-up pipe in a thread.

    Until :meth:`arm` is called a signal ends the process at once with status 0: it is
    still importing, with nothing to tear down, and under load the imports can outlast a
    launcher's patience (``ros2 launch`` escalates to SIGTERM after 5 s). Once armed, a
    signal calls the stop action, and :attr:`stopping` tells the process it came.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self._first_at = 0.0  # time.monotonic() of the first stop signal
        # Until a process has something to stop cleanly (a ROS context), a stop ends it.
        self._on_stop: Callable[[], None] = _exit_at_once
        self._lock = threading.Lock()
        reader, writer = socket.socketpair()
        writer.setblocking(False)
        self._pipe = (reader, writer)  # kept open for the life of the process
        signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
        for number in STOP_SIGNALS:
            # Python runs this later in the main thread; the pipe has already told us.
            signal.signal(number, lambda number, frame: None)
        threading.Thread(
            target=self._read, args=(reader,), name="stop-signals", daemon=True
        ).start()

    @property
    def stopping(self) -> bool:
        """Whether a stop signal has arrived."""
        with self._lock:
            return bool(self.received)

    def arm(self, on_stop: Callable[[], None]) -> None:
        """Call ``on_stop`` on the next signal, or now if one has arrived.

        ``on_stop`` runs in the reader thread and may be called more than once.
        """
        with self._lock:
            self._on_stop = on_stop
            pending = bool(self.received)
        if pending:
            on_stop()

    def _read(self, reader: socket.socket) -> None:
        while data := reader.recv(64):
            for number in data:
                if number in STOP_SIGNALS:
                    self._on_signal(number)

    def _on_signal(self, number: int) -> None:
        now = time.monotonic()
        with self._lock:
            if not self.received:
                self._first_at = now
            self.received.append(number)
            count = len(self.received)
            stopping_for = now - self._first_at
            on_stop = self._on_stop
        if count > 1 and stopping_for >= FORCED_STOP_GRACE:
            print(
                f"[shutdown] stop signal {count}, {stopping_for:.1f} s after the first: "
                "ending now",
                file=sys.stderr,
                flush=True,
            )
            os._exit(1)
        if count == 1 and on_stop is not _exit_at_once:
            faulthandler.dump_traceback_later(TEARDOWN_LIMIT, exit=True, file=sys.stderr)
        on_stop()


def _exit_at_once() -> None:
    print("[shutdown] stopped while starting", file=sys.stderr, flush=True)
    os._exit(0)


_installed: StopSignals | None = None


def install() -> StopSignals:
    """Catch the stop signals in this process (once; later calls return the same object).

    Call it from the main thread. The signals blocked since the process started (by its
    executable's ``env --block-signal``, or by a supervisor) are unblocked afterwards, so
    one that arrived while the process was starting is handled now.
    """
    global _installed
    if _installed is None:
        _installed = StopSignals()
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    return _installed


def run(module: str) -> int:
    """Catch the stop signals, then import ``module`` and return its ``main()``'s status.

    A node's executable calls this and nothing else, so nothing heavy is imported before
    the signals are caught. A node's ``main()`` (``fish_graph.node_main.run_node``) ends
    the process itself; the status is returned for a module whose ``main()`` returns.
    """
    install()
    status: int = importlib.import_module(module).main()
    return status


@contextlib.contextmanager
def blocked_in_children() -> Iterator[None]:
    """Block the stop signals in the calling thread for the block.

    Processes started in the block inherit the mask, so a signal to them waits until their
    :func:`install`. Signals sent to the calling process meanwhile stay pending and arrive
    at the end.
    """
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
