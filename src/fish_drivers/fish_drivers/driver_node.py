"""Lifecycle machinery shared by the HMR3300 and PDCR4010 driver nodes.

:class:`SensorDriver` is the one place that owns the lifecycle, the transports, the byte
path, the parameters common to both drivers and the diagnostics. A device node subclasses it
and supplies only what is specific to its device: its framer and emulator (both from
:mod:`fish_drivers.core`), how a truth message drives the emulator, and how records become
messages.

Byte path (identical for both transports)::

    serial port --reader thread--> queue --guard condition--> executor --+
                                                                          +--> _on_bytes
    sim truth --> emulator.output(truth stamp), in the truth callback ---->+   framer.feed
                                                                               -> handle_records

Lifecycle
---------
- ``configure``: validate the parameters, build the framer, open the transport. If anything
  fails the transition returns FAILURE, the reason is logged at ERROR level and shown on
  ``/diagnostics``; the node stays unconfigured and can be configured again (e.g. once the
  device is plugged in).
- ``activate`` / ``deactivate``: start / stop publishing (the port stays open and is read, so
  its counters stay meaningful and no stale backlog builds up).
- ``cleanup`` / ``shutdown`` (and destroying the node): stop the reader thread, close the
  port, destroy the data publishers.
- ``autostart`` (default true): configure and activate from the constructor, so
  ``ros2 run`` alone brings the driver up; a serial port that cannot be opened yet is
  tried again, backing off from ``reconnect_min_delay`` to ``reconnect_max_delay``, until
  it opens (a device plugged in later); bad parameters are not tried again.

Parameters are of two kinds. *Configure-time* parameters (transport, port, baud, rate, seed,
noise, reconnection delays and a few device ones) are read by ``configure``; changing them
is refused with a reason while the node is configured (clean it up first). The others take
effect at once and are validated with a reason on rejection.

Time: a serial chunk is stamped with the node clock at its read (``use_sim_time`` works); a
sim sample with the header stamp of the truth it was rendered from, never the node clock, so
the simulated path is exact and repeatable whatever the arrival times (see
:class:`~fish_drivers.transports.SimTransport`). The diagnostics timer runs on the steady
clock so that reports continue while simulated time is paused, but the ages and rates it
reports are measured on the node clock (a sim sample counts at its truth's arrival).

Lockstep simulated time (``lockstep: true``, sim transport only): the whole path from the
truth callback to the publish of the data messages is synchronous, so once the callback has
published what a truth produced, the driver publishes ``fish_msgs/LockstepProgress`` on
``~/lockstep_progress`` (:func:`fish_graph.topics.lockstep_progress`) stamped with that
truth's stamp: a watermark,
no message stamped at or before it is still to come. It is sent in every configured state
(an inactive driver publishes nothing for those stamps: the watermark still holds).
``delay`` (wall s) makes the truth callback wait before each truth, a deliberately slow
node for the determinism tests.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.time import Time

from fish_drivers.lifecycle_driver import LifecycleDriver
from fish_drivers.transports import SensorTransport, SerialTransport, SimTransport
from fish_graph import topics
from fish_graph.lockstep_report import LockstepReporter
from fish_graph.params import accept, declare, reject
from fish_graph.qos import LOCKSTEP_QOS, PROGRESS_QOS, SENSOR_QOS
from fish_graph.stamps import NS_PER_S, stamp_text
from fish_msgs.msg import LockstepProgress

__all__ = ["SensorDriver", "stamp_to_msg"]

TRANSPORTS = ("serial", "sim")

COMMON_CONFIGURE_TIME = frozenset(
    {
        "transport",
        "port",
        "baud",
        "rate",
        "seed",
        "noise",
        "reconnect_min_delay",
        "reconnect_max_delay",
        "lockstep",
    }
)


def stamp_to_msg(stamp: float):
    """``builtin_interfaces/Time`` of a node-clock time in s (a framer stamp)."""
    return Time(nanoseconds=int(round(stamp * 1e9))).to_msg()


class SensorDriver(LifecycleDriver):
    """Base class of the sensor driver nodes (see the module docstring).

    Subclasses set the class attributes below and implement :meth:`declare_device_parameters`,
    :meth:`make_framer`, :meth:`make_emulator`, :meth:`apply_truth`,
    :meth:`create_outputs` and :meth:`handle_records`; they may extend
    :meth:`check_parameters`, :meth:`reload_parameters`, :meth:`after_feed`,
    :meth:`device_status` and :meth:`device_values`.

    Parameters
    ----------
    node_name : str
        Default node name.
    sleep : callable, optional
        ``sleep(seconds)`` with which the sim transport waits ``delay``; a test passes one
        that records the waits. Default: :class:`~fish_drivers.transports.SimTransport`'s.
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
        ``parameter_overrides``, ...).
    """

    DEVICE = "sensor"
    """Short device description for logs and the diagnostic status name."""
    DEFAULT_PORT = "/dev/ttyUSB0"
    DEFAULT_BAUD = 9600
    BAUD_RANGE = (1200, 921600)
    DEFAULT_RATE = 10.0
    """Device output rate, Hz (sim: the emulator's rate; serial: the expected rate)."""
    DEFAULT_FRAME_ID = "base_link"
    DEFAULT_STALE_WARN = 0.5
    DEFAULT_STALE_ERROR = 2.0
    """Defaults of ``stale_warn`` / ``stale_error``, s (a 1 Hz device needs longer ones)."""
    RATE_WINDOW = 0.0
    """Shortest span over which the sample rate is measured, s (0: each 1 s report). A slow
    device (one fix a second, some lost) measured per report would read 0 or 2 Hz."""
    SIM_TRUTH_TYPE = None
    SIM_TRUTH_TOPIC = ""
    REJECTION_REASONS: tuple[str, ...] = ()
    """Framer counter keys that are rejection reasons (reported one by one)."""
    CONFIGURE_TIME: frozenset[str] = frozenset()
    """Device parameters read only by ``configure`` (in addition to the common ones)."""

    _transport: SensorTransport | None  # serial or sim; samples are aged on received_at

    def __init__(self, node_name: str, *, sleep=None, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self._sleep = sleep
        self._declared: list[str] = []
        self._declare_transport()
        self._declare_reporting()
        self.declare_device_parameters()
        self._autostart = self._declare(
            "autostart", True, "Configure and activate on start", read_only=True
        )

        self._progress = None
        self._published_total = 0  # since start (the lockstep progress carries it)
        self._reporter = None
        self.framer = None
        self._outputs: list = []
        self._active = False
        self._reset_statistics()
        self.reload_parameters()

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._start_diagnostics_and_autostart()

    def _declare_transport(self) -> None:
        """Declare the byte source: transport, port, rate, the emulator's noise, reconnection."""
        self._declare(
            "transport",
            "sim",
            "Byte source: serial (a real port or pty) or sim "
            "(simulator truth rendered by the device emulator)",
        )
        self._declare("port", self.DEFAULT_PORT, "Serial device path (transport serial)")
        self._declare("baud", self.DEFAULT_BAUD, "Serial baud rate, 8N1", self.BAUD_RANGE)
        self._declare(
            "rate",
            self.DEFAULT_RATE,
            "Device output rate, Hz (sim: emulated rate; serial: expected rate, for diagnostics)",
            (0.1, 1000.0),
        )
        self._declare("seed", 0, "Seed of the emulator's noise (transport sim)", (0, 2**31 - 1))
        self._declare("noise", True, "Emulate the device's noise (transport sim)")
        self._declare(
            "reconnect_min_delay", 0.5, "First wait before reopening a lost port, s", (0.01, 60.0)
        )
        self._declare(
            "reconnect_max_delay",
            8.0,
            "Largest wait between reopen attempts, s (the wait doubles per failure)",
            (0.01, 600.0),
        )

    def _declare_reporting(self) -> None:
        """Declare the messages' frame, the staleness limits, lockstep and the test delay."""
        self._declare("frame_id", self.DEFAULT_FRAME_ID, "frame_id of the published messages")
        self._declare(
            "stale_warn",
            self.DEFAULT_STALE_WARN,
            "Diagnostics WARN after this long without a good sample, s",
            (0.01, 3600.0),
        )
        self._declare(
            "stale_error",
            self.DEFAULT_STALE_ERROR,
            "Diagnostics ERROR after this long without a good sample, s (> stale_warn)",
            (0.01, 3600.0),
        )
        self._declare(
            "lockstep",
            False,
            "Lockstep simulated time (transport sim): after "
            "publishing what each truth message produced, publish "
            "fish_msgs/LockstepProgress on ~/lockstep_progress stamped "
            "with the truth's stamp",
        )
        self._declare(
            "delay",
            0.0,
            "For tests: wall-clock wait before handling each truth "
            "message, s (transport sim; a deliberately slow node)",
            (0.0, 1.0),
        )

    # ------------------------------------------------------------------ hooks
    def declare_device_parameters(self) -> None:
        """Declare the device's own parameters (use :meth:`_declare`)."""

    def make_framer(self):
        """Return a new framer; raise ``ValueError`` for an invalid configuration."""
        raise NotImplementedError

    def make_emulator(self, start_time: float, seed: int, noise: bool):
        """Return the sim transport's device emulator, its schedule starting at ``start_time``."""
        raise NotImplementedError

    def apply_truth(self, emulator, message) -> None:
        """Set the emulator's truth from a message of :attr:`SIM_TRUTH_TYPE`."""
        raise NotImplementedError

    def create_outputs(self) -> list:
        """Create the data publishers (lifecycle publishers); return them."""
        raise NotImplementedError

    def handle_records(self, records, publish: bool) -> int:
        """Turn records into messages (publish only when ``publish``); return the samples."""
        raise NotImplementedError

    def after_feed(self, stamp: float) -> None:
        """Run after every chunk was parsed (e.g. the compass's mode-switch policy)."""

    def check_parameters(self, values: dict) -> list[tuple[tuple[str, ...], str]]:
        """Return every problem of ``values`` (all parameters, proposed) as (names, reason).

        ``names`` are the parameters the problem involves: a change is refused only for a
        problem that involves a changed parameter, so one bad value never blocks fixing
        another; ``configure`` refuses any problem.
        """
        problems = []
        if values["transport"] not in TRANSPORTS:
            problems.append(
                (
                    ("transport",),
                    f"transport must be one of {', '.join(TRANSPORTS)}"
                    f", got {values['transport']!r}",
                )
            )
        if values["transport"] == "serial" and not values["port"]:
            problems.append((("transport", "port"), "port must name a serial device"))
        if values["lockstep"] and values["transport"] != "sim":
            problems.append(
                (
                    ("transport", "lockstep"),
                    "lockstep needs transport sim (a "
                    "serial device does not wait for simulated time)",
                )
            )
        if values["reconnect_min_delay"] > values["reconnect_max_delay"]:
            problems.append(
                (
                    ("reconnect_min_delay", "reconnect_max_delay"),
                    f"reconnect_min_delay ({values['reconnect_min_delay']} s) must not "
                    f"exceed reconnect_max_delay ({values['reconnect_max_delay']} s)",
                )
            )
        if values["stale_error"] <= values["stale_warn"]:
            problems.append(
                (
                    ("stale_warn", "stale_error"),
                    f"stale_error ({values['stale_error']} s) must be greater than "
                    f"stale_warn ({values['stale_warn']} s)",
                )
            )
        if not values["frame_id"]:
            problems.append((("frame_id",), "frame_id must not be empty"))
        return problems

    def reload_parameters(self) -> None:
        """Re-read the parameters that take effect at once (after a successful change)."""
        self.frame_id = self._value("frame_id")
        self.stale_warn = self._value("stale_warn")
        self.stale_error = self._value("stale_error")
        self.delay = self._value("delay")
        if isinstance(self._transport, SimTransport):
            self._transport.delay = self.delay

    def device_status(self) -> tuple[int, str] | None:
        """Return a device-specific ``(level, message)`` that overrides OK, or None."""
        return None

    def device_values(self) -> list[tuple[str, object]]:
        """Return extra ``(key, value)`` pairs for the diagnostics."""
        return []

    # ------------------------------------------------------------------ parameters
    def _declare(self, name, default, description, value_range=None, read_only=False):
        if not read_only:
            self._declared.append(name)
        if name in COMMON_CONFIGURE_TIME | self.CONFIGURE_TIME:
            description += " [read at configure]"
        try:
            return declare(self, name, default, description, value_range, read_only)
        except InvalidParameterTypeException as error:
            # e.g. ``-p rate:=8`` for a double: say what to write instead of a traceback.
            raise ValueError(
                f"parameter {name!r} must be of type {type(default).__name__} "
                f"(e.g. {default!r}): {error}"
            ) from error
        except InvalidParameterValueException as error:  # outside the declared range
            raise ValueError(f"parameter {name!r}: {error}") from error

    def _value(self, name):
        return self.get_parameter(name).value

    def _values(self) -> dict:
        return {name: self._value(name) for name in self._declared}

    def _on_set_parameters(self, parameters):
        configure_time = COMMON_CONFIGURE_TIME | self.CONFIGURE_TIME
        values = self._values()
        for parameter in parameters:
            if parameter.name in configure_time and self._configured:
                return reject(
                    f"{parameter.name} is read at configure: deactivate and clean up the "
                    f"driver first, then configure it again"
                )
            values[parameter.name] = parameter.value
        changed = {parameter.name for parameter in parameters}
        reasons = [
            reason
            for names, reason in self.check_parameters(values)
            if changed.intersection(names)
        ]
        return reject("; ".join(reasons)) if reasons else accept()

    def _on_parameters_set(self, parameters):
        self.reload_parameters()

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state):
        """Validate the parameters, build the framer and open the transport."""
        if not self.open_device(self._prepare):
            self.framer = None
            return TransitionCallbackReturn.FAILURE
        self._reset_statistics()
        self._outputs = self.create_outputs()
        if self._value("lockstep"):
            self._progress = self.create_publisher(
                LockstepProgress, topics.lockstep_progress(self.get_name()), PROGRESS_QOS
            )
            self._progress_ns = None
            self._reporter = LockstepReporter(self, self._lockstep_awaited, self._diagnostics)
        self._configured = True
        self.get_logger().info(f"configured: {self.DEVICE} on {self._transport.description}")
        return super().on_configure(state)

    def _prepare(self) -> None:
        problems = self.check_parameters(self._values())
        if problems:
            raise ValueError("; ".join(reason for _, reason in problems))
        self.reload_parameters()
        self.framer = self.make_framer()
        self._transport = self._make_transport()
        self._transport.open()

    def on_activate(self, state):
        """Start publishing."""
        self._active = True
        self.get_logger().info("active: publishing")
        return super().on_activate(state)

    def on_deactivate(self, state):
        """Stop publishing (the transport stays open)."""
        self._active = False
        self.get_logger().info("inactive: not publishing")
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Close the transport and destroy the data publishers."""
        self._teardown()
        self.get_logger().info("cleaned up: transport closed")
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        """Close everything."""
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        self._active = False
        super()._teardown()
        self.framer = None
        for publisher in self._outputs:
            self.destroy_lifecycle_publisher(publisher)
        self._outputs = []
        if self._progress is not None:
            self.destroy_publisher(self._progress)
            self._progress = None
            self._reporter.destroy()
            self._reporter = None

    # ------------------------------------------------------------------ transport
    def _make_transport(self) -> SensorTransport:
        v = self._values()
        if v["transport"] == "serial":
            return self.serial_transport(v)
        seed, noise = int(v["seed"]), bool(v["noise"])
        return SimTransport(
            self,
            lambda t: self.make_emulator(t, seed, noise),
            self.SIM_TRUTH_TYPE,
            self.SIM_TRUTH_TOPIC,
            self.apply_truth,
            float(v["rate"]),
            self._on_bytes,
            # In lockstep a truth lost on the way would change the run: take it reliably.
            LOCKSTEP_QOS if v["lockstep"] else SENSOR_QOS,
            on_handled=self._on_truth_handled,
            delay=self.delay,
            sleep=self._sleep,
        )

    def _on_reconnect(self, stamp: float) -> None:
        # A partial line from before the loss must not be glued to the new bytes, and the
        # device on the port may have been swapped: forget what the stream showed.
        if self.framer is not None:
            self.framer.reset()

    def write(self, data: bytes) -> bool:
        """Write bytes to the device (serial port or emulator); return success."""
        return self._transport is not None and self._transport.write(data)

    def _on_bytes(self, data: bytes, stamp: float) -> None:
        if self.framer is None:
            return
        records = self.framer.feed(data, stamp)
        if records:
            samples = self.handle_records(records, self._active)
            if samples:
                self._samples += samples
                # Ages and rates are on the node clock; a sim stamp is its truth's.
                self._last_sample = self._transport.received_at(stamp)
                if self._first_sample is None:
                    self._first_sample = self._last_sample
        self.after_feed(stamp)

    def _on_truth_handled(self, stamp) -> None:
        """Publish the lockstep progress of a truth whose samples were all published."""
        if self._progress is None:
            return
        message = LockstepProgress(node=self.get_name(), published=self._published_total)
        message.header.stamp = stamp
        self._progress.publish(message)
        self._progress_ns = stamp.sec * NS_PER_S + stamp.nanosec

    def _lockstep_awaited(self):
        """Return the truth the next sample waits for, and the last truth's stamp."""
        last = self._progress_ns
        after = "" if last is None else f" after {stamp_text(last)} s"
        return f"{self.SIM_TRUTH_TOPIC}{after} (from the simulator)", last

    def count_published(self, n: int = 1) -> None:
        """Record that ``n`` messages were published (the diagnostics, the progress)."""
        self._published += n
        self._published_total += n

    # ------------------------------------------------------------------ diagnostics
    def _reset_statistics(self) -> None:
        self._samples = 0
        self._published = 0
        self._last_sample: float | None = None
        self._first_sample: float | None = None
        self._window_full = False
        self._configured_at = self.now()
        self._window = (self._configured_at, 0, 0)  # (node time, samples, rejected)
        self._rate = 0.0

    def rejected(self) -> int:
        """Total rejected lines so far."""
        return 0 if self.framer is None else int(self.framer.counters.rejected)

    def _status(self, now: float, new_rejections: int) -> tuple[int, str]:
        """Return the diagnostics level and message: the first problem found, else OK."""
        if not self._configured:
            if self._configure_error:
                return (
                    DiagnosticStatus.ERROR,
                    f"configure failed: {self._configure_error}{self.retry_note()}",
                )
            return DiagnosticStatus.OK, "unconfigured"
        problem = self._link_status(now) or self._sample_status(now)
        if problem is not None:
            return problem
        expected = self._value("rate")
        if self._window_full and self._rate < 0.5 * expected:
            return (
                DiagnosticStatus.WARN,
                f"low rate: {self._rate:.1f} Hz, {expected:g} Hz expected",
            )
        if new_rejections:
            last = self.framer.last_rejection
            why = f" (last: {last[0]} {last[1]!r})" if last else ""
            return (
                DiagnosticStatus.WARN,
                f"{new_rejections} lines rejected since the last report{why}",
            )
        return (
            DiagnosticStatus.OK,
            f"{'publishing' if self._active else 'inactive'} at {self._rate:.1f} Hz",
        )

    def _link_status(self, now: float) -> tuple[int, str] | None:
        """Return the status of a lost port or of a missing truth, or None if connected."""
        t = self._transport
        if t.connected:
            return None
        if isinstance(t, SerialTransport):
            return DiagnosticStatus.ERROR, f"disconnected: {t.last_error}; reconnecting"
        if self._last_sample is None and now - self._configured_at <= self.stale_error:
            return DiagnosticStatus.WARN, "waiting for the simulator's truth"
        return DiagnosticStatus.ERROR, f"no truth on {t.truth_topic}"

    def _sample_status(self, now: float) -> tuple[int, str] | None:
        """Return the status of samples missing or stale (or the device's), or None."""
        if self._last_sample is None:
            age = now - self._configured_at
            if age > self.stale_error:
                return DiagnosticStatus.ERROR, f"no valid sample in {age:.1f} s"
            if age > self.stale_warn:
                return DiagnosticStatus.WARN, "no valid sample yet"
            return DiagnosticStatus.OK, "waiting for data"
        age = now - self._last_sample
        if age > self.stale_error:
            return DiagnosticStatus.ERROR, f"stale: no valid sample for {age:.1f} s"
        device = self.device_status()
        if device is not None:
            return device
        if age > self.stale_warn:
            return DiagnosticStatus.WARN, f"stale: no valid sample for {age:.2f} s"
        return None

    def _advance_window(self) -> None:
        """Measure the sample rate over the node-clock time since the previous report."""
        now = self.now()
        t0, samples0, _ = self._window
        if 0.0 <= now - t0 < self.RATE_WINDOW:  # too short yet: keep the window's start
            self._window = (t0, samples0, self.rejected())
            return
        if now - t0 > 0.0:
            self._rate = (self._samples - samples0) / (now - t0)
            # A window that began before the first sample does not judge the rate.
            self._window_full = self._first_sample is not None and self._first_sample <= t0
        self._window = (now, self._samples, self.rejected())

    def diagnostic_status(self, new_rejections: int | None = None) -> DiagnosticStatus:
        """Build the current status: level, message and every counter.

        Parameters
        ----------
        new_rejections : int, optional
            Lines rejected in the reporting window (default: since the last report).
        """
        now = self.now()
        if new_rejections is None:
            new_rejections = self.rejected() - self._window[2]
        level, message = self._status(now, new_rejections)
        t = self._transport
        values: list[tuple[str, object]] = [
            (
                "state",
                "active" if self._active else ("inactive" if self._configured else "unconfigured"),
            ),
            ("transport", self._value("transport")),
            ("endpoint", t.description if t is not None else self._endpoint()),
            ("connected", bool(t is not None and t.connected)),
            ("rate", f"{self._rate:.2f}"),
            ("expected_rate", f"{self._value('rate'):g}"),
            ("samples", self._samples),
            ("published", self._published),
            (
                "time_since_last_sample",
                "never" if self._last_sample is None else f"{now - self._last_sample:.3f}",
            ),
        ]
        if self.framer is not None:
            counters = self.framer.counters
            values += [
                ("lines", counters["lines"]),
                ("accepted", counters["accepted"]),
                ("parse_errors", counters["parse_error"]),
            ]
            if "checksum_error" in counters:
                values.append(("checksum_errors", counters["checksum_error"]))
            values.append(("rejected_total", counters.rejected))
            values += [
                (f"rejected_{reason}", counters[reason]) for reason in self.REJECTION_REASONS
            ]
            last = self.framer.last_rejection
            values.append(("last_rejection", "" if last is None else f"{last[0]}: {last[1]!r}"))
        values += [
            (key, getattr(t, key, 0) if t is not None else 0)
            for key in (
                "reconnects",
                "disconnects",
                "read_errors",
                "write_errors",
                "dropped_chunks",
            )
        ]
        values += self.device_values()
        status = DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: {self.DEVICE}",
            message=message,
            hardware_id=self._endpoint(),
        )
        status.values = [KeyValue(key=k, value=_text(v)) for k, v in values]
        return status

    def _endpoint(self) -> str:
        return self._value("port") if self._value("transport") == "serial" else "sim"

    def _publish_diagnostics(self) -> None:
        new_rejections = self.rejected() - self._window[2]
        self._advance_window()
        message = DiagnosticArray(status=[self.diagnostic_status(new_rejections)])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)
