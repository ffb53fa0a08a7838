"""What every driver node of the package shares: autostart, the transport's end, the clock.

:class:`LifecycleDriver` is the base of the sensor drivers (:mod:`fish_drivers.driver_node`)
and of the servo driver (:mod:`fish_drivers.servo_driver_node`). A subclass declares the
parameters ``reconnect_min_delay`` and ``reconnect_max_delay`` (s), sets
``self._configure_retryable`` in ``on_configure`` (true when it failed on the port only),
keeps its open transport in ``self._transport`` (and the serial transport's guard condition
in ``self._guard``), and defines ``_on_bytes(data, stamp)`` and ``_on_reconnect(stamp)``,
which :meth:`LifecycleDriver._drain` hands the serial transport. It ends its ``__init__``
with :meth:`LifecycleDriver._start_diagnostics_and_autostart`, having set
``self._autostart`` and defined ``_publish_diagnostics()``.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from fish_drivers.transports import SerialTransport, Transport, TransportError
from fish_graph import topics
from fish_graph.events import StackEvents
from fish_graph.node_main import ReleasedOnStop

__all__ = ["LifecycleDriver"]


class LifecycleDriver(ReleasedOnStop, StackEvents, LifecycleNode):
    """A lifecycle driver node that can configure and activate itself (``autostart``).

    Parameters
    ----------
    node_name : str
        Default node name.
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode`.
    """

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self._transport: Transport | None = None
        self._guard = None
        self._configured = False
        self._configure_retryable = False  # the last configure failed on the port only
        self._retry_timer = None
        self._retry_delay = None  # s until the next autostart attempt, while one is due
        self._configure_error = ""

    def _start_diagnostics_and_autostart(self) -> None:
        """Publish ``_publish_diagnostics()`` every second (steady clock); autostart if asked.

        The last step of a subclass's ``__init__``, once ``self._autostart`` is declared.
        """
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_timer(
            1.0, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        if self._autostart:
            self._autostart_now()

    def _autostart_now(self) -> None:
        """Configure and activate; a port that cannot be opened yet is tried again.

        The port may be plugged in after the node starts (a USB adapter, a robot powered
        later): the attempts back off from ``reconnect_min_delay`` to
        ``reconnect_max_delay``, as a lost port's reopening does. Bad parameters are not
        tried again.
        """
        if self._retry_timer is not None:
            self.destroy_timer(self._retry_timer)
            self._retry_timer = None
        if self._configured:  # configured meanwhile by a lifecycle request
            self._retry_delay = None
            return
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self._retry_delay = None
            self.trigger_activate()
            return
        if not self._configure_retryable:
            self._retry_delay = None
            self.get_logger().error(
                "autostart: configure failed, the driver stays unconfigured; fix the "
                "cause and request the configure transition again"
            )
            return
        low = self.get_parameter("reconnect_min_delay").value
        high = self.get_parameter("reconnect_max_delay").value
        self._retry_delay = low if self._retry_delay is None else min(high, 2 * self._retry_delay)
        self.get_logger().warning(
            f"autostart: trying to configure again in {self._retry_delay:g} s"
        )
        self._retry_timer = self.create_timer(
            self._retry_delay, self._autostart_now, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def open_device(self, prepare: Callable[[], None]) -> bool:
        """Run ``prepare`` (check the parameters, make and open the transport); say if it did.

        A ``ValueError`` (bad parameters) or :class:`TransportError` (the port) is logged
        and kept in ``_configure_error`` for the diagnostics, and only a port failure is
        retried by autostart; anything else is logged with its traceback, since rclpy would
        swallow it without a word. On failure the transport is closed again.
        """
        self._configure_retryable = False
        try:
            prepare()
        except (TransportError, ValueError) as error:
            self._configure_error = str(error)
            self._configure_retryable = isinstance(error, TransportError)
            self.get_logger().error(f"configure failed: {error}")
        except Exception as error:  # noqa: BLE001 - see the docstring
            self._configure_error = f"{type(error).__name__}: {error}"
            self.get_logger().error(f"configure failed unexpectedly:\n{traceback.format_exc()}")
        else:
            self._configure_error = ""
            return True
        self._close_transport()
        return False

    def retry_note(self) -> str:
        """``"; trying again in N s"`` while an autostart attempt is due, else ``""``."""
        return "" if self._retry_delay is None else f"; trying again in {self._retry_delay:g} s"

    @property
    def transport(self) -> Transport | None:
        """The open transport, or None."""
        return self._transport

    def now(self) -> float:
        """Node-clock time, s (ROS time, or simulated time with ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _close_transport(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        if self._guard is not None:
            self.destroy_guard_condition(self._guard)
            self._guard = None

    def serial_transport(self, values: Mapping[str, Any]) -> SerialTransport:
        """Return the transport of the port ``values`` name, its bytes drained in this node.

        ``values`` holds the ``port``, ``baud`` and ``reconnect_*_delay`` parameters; the
        reader thread wakes the executor through a guard condition, and chunks are stamped
        with the node clock.
        """
        self._guard = self.create_guard_condition(self._drain)
        return SerialTransport(
            values["port"],
            values["baud"],
            clock=self.now,
            notify=self._guard.trigger,
            logger=self.get_logger(),
            reconnect_min_delay=values["reconnect_min_delay"],
            reconnect_max_delay=values["reconnect_max_delay"],
        )

    def _drain(self) -> None:
        # Only the serial transport queues what it read (its guard condition calls this).
        if isinstance(self._transport, SerialTransport):
            self._transport.drain(self._on_bytes, self._on_reconnect)

    def release(self) -> None:
        """Close the port (and stop its reader thread): the node is stopping."""
        self._close_transport()

    def _teardown(self) -> None:
        """Close everything the configure transition made (a subclass extends it)."""
        self._configured = False
        self._close_transport()

    def on_error(self, state):
        """Close everything and go back to unconfigured."""
        self._teardown()
        return TransitionCallbackReturn.SUCCESS
