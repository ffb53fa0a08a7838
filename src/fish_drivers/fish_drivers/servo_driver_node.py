"""Servo driver node: ``servo_command`` to a Pololu Maestro's pulses, with read-back and failsafe.

The Maestro's serial protocol, the joints' calibration and the reply pairing are in
:mod:`fish_drivers.core.maestro`; the emulated device of ``transport: sim`` in
:mod:`fish_drivers.core.maestro_emulator`.

Commands. Each ``fish_msgs/ServoCommand`` on ``servo_command`` (joint angles in rad, the
stack's signs; ``mask`` says which joints it commands) becomes one Set Target per commanded
joint: the angle is clipped to the joint's travel (``travel_deg``), turned into a pulse by
the joint's calibration (``neutral_us``, ``us_per_deg``, ``direction``) and clipped to the
pulses the servo accepts (``min_us``, ``max_us``). Both clippings are counted and reported;
a non-finite angle is refused and counted. What was sent, as angles, is published on
``~/targets`` (``fish_msgs/ServoCommand``). At configure each channel's Set Speed comes
from the joint's rate limit (``rate_limit_deg_s``, the vehicle file's servo limits; the
graph passes them) and its Set Acceleration from ``acceleration_limit_deg_s2`` (0: none,
as the vehicle file gives no acceleration limit); they are sent again after the port is
reopened (the device may have been power-cycled).

Read-back. Every ``1 / poll_rate`` s (node clock) the driver asks each channel's position
(Get Position) and, once a second, the error register (Get Errors). The reported pulses, as
joint angles, are published on ``joint_states`` (``sensor_msgs/JointState``, stamped when
read; a channel whose pulses are off, as at the Maestro's start, is left out), so a lag or a
stalled servo shows beside ``~/targets``; the error bits, by name, and every counter go to
``/diagnostics``. A lost port is reopened with back-off by the serial transport. A device
that stops answering while its port stays open (a hung controller, a cut supply behind a
live USB link) is reported (ERROR after ``stale_error`` s without a reply) and its port
reopened, again after twice the wait each time it stays silent, up to
``reconnect_max_delay``.

Hardware in the loop (``lockstep: true``, transport ``sim`` only; ``fish run --ros
--servo-driver``). The driver then stands between the gait generator and the simulator of a
lockstep graph and keeps the commands' time, not the node clock: each command stamped ``t``
is given to the emulated Maestro at ``t``, and the channels' positions are read one update
later (``t`` + 10 ms, the first output the Maestro makes of it). They go out at once on
``~/reported`` (``fish_msgs/ServoCommand`` stamped ``t``, every joint whose pulses are on),
which the simulator takes as its servo command, and on ``joint_states``. No position poll
runs: the read-back is one per command, so two runs exchange the same bytes.

Failsafe. While active, when no command has come for ``command_timeout`` s of the node clock
(simulated time under ``use_sim_time``), every servo is sent to ``safe_pose`` once and the
failsafe is reported; commands are taken again from the next one that arrives. Deactivating
the node, shutting it down or stopping its process sends the safe pose too (the Maestro
holds its last target for ever). The default pose holds the tail straight and the fins at
the depth controller's full-climb angle, 40 deg leading edge up (its ``fin_limit``, the
paper's; negative is leading edge up): the robot is positively buoyant, so with the tail
still it rises, and the fins pitch it up while it still moves.

Lifecycle as the sensor drivers: ``autostart`` configures and activates at start and tries a
port that cannot be opened again with back-off; every parameter but ``command_timeout`` is
read at configure (a change while configured is refused with the reason).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState

from fish_drivers.core.maestro import (
    UPDATE_PERIOD,
    MaestroCommands,
    MaestroReplies,
    PositionReply,
    acceleration_units,
    calibrations,
    error_names,
    speed_units,
)
from fish_drivers.core.maestro_emulator import MaestroEmulator
from fish_drivers.lifecycle_driver import LifecycleDriver
from fish_drivers.transports import EmulatorTransport, SerialTransport, Transport
from fish_graph import topics
from fish_graph.joints import JOINT_NAMES, NUM_JOINTS
from fish_graph.lockstep_report import LockstepReporter
from fish_graph.node_main import run_node
from fish_graph.params import accept, declare, reject
from fish_graph.qos import COMMAND_QOS, LOCKSTEP_QOS, OUTPUT_QOS, STATE_QOS
from fish_graph.stamps import header_stamp_ns, ns_to_seconds, sec_nanosec, stamp_text
from fish_msgs.msg import ServoCommand

__all__ = ["ServoDriver"]

TRANSPORTS = ("serial", "sim")
RUNTIME = frozenset({"command_timeout"})
"""The parameters that take effect at once; every other one is read at configure."""
ERRORS_PERIOD = 1.0
"""s between two Get Errors."""


class ServoDriver(LifecycleDriver):
    """Lifecycle driver of a Pololu Maestro driving the four joints' servos.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
        ``parameter_overrides``, ...).
    """

    DEVICE = "Pololu Maestro servo controller"

    def __init__(self, **kwargs) -> None:
        super().__init__("servo_driver", **kwargs)
        self._names: list[str] = []
        self._declare_device()
        self._declare_joints()
        self._declare_timing()
        self._autostart = declare(
            self, "autostart", True, "Configure and activate on start", read_only=True
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._active = False
        self._device_timers: list = []
        self._outputs: list = []
        self._reset_counters()
        self._start_diagnostics_and_autostart()

    # ------------------------------------------------------------------ parameters
    def _declare_device(self) -> None:
        """Declare the device: transport, port, baud rate, protocol and device number."""
        d = self._declare
        d(
            "transport",
            "sim",
            "Device: serial (a Maestro's command port, or a pty) or sim (the Maestro emulator)",
        )
        d("port", "/dev/ttyACM0", "Serial device path (the Maestro's USB command port)")
        d(
            "baud",
            115200,
            "Baud rate, 8N1 (the TTL port's; the USB port ignores it)",
            (1200, 921600),
        )
        d("protocol", "compact", "compact (one device on the line) or pololu (with device_number)")
        d(
            "device_number",
            12,
            "Pololu-protocol device number (the Maestro's default 12)",
            (0, 127),
        )

    def _declare_joints(self) -> None:
        """Declare each joint's channel, calibration, travel, limits and safe pose."""
        d = self._declare
        joints = ", ".join(JOINT_NAMES)
        d("channels", [0, 1, 2, 3], f"Maestro channel of each joint ({joints})")
        d("neutral_us", [1500.0] * NUM_JOINTS, "Pulse at joint angle 0, us, per joint")
        d(
            "us_per_deg",
            [500.0 / 60.0] * NUM_JOINTS,
            "Pulse change per degree of joint angle, us/deg, per joint (> 0)",
        )
        d("direction", [1] * NUM_JOINTS, "+1, or -1 for a servo mounted reversed, per joint")
        d("min_us", [1000.0] * NUM_JOINTS, "Shortest pulse the servo accepts, us, per joint")
        d("max_us", [2000.0] * NUM_JOINTS, "Longest pulse the servo accepts, us, per joint")
        d(
            "travel_deg",
            [60.0, 60.0, 60.0, 60.0],
            "Joint travel, +/- deg, per joint (the vehicle file's servos.*.travel_deg)",
        )
        d(
            "rate_limit_deg_s",
            [600.0, 600.0, 545.0, 545.0],
            "Joint rate limit, deg/s, per joint: the Maestro's Set Speed (the vehicle file's "
            "servos.*.rate_limit_deg_s)",
        )
        d(
            "acceleration_limit_deg_s2",
            [0.0] * NUM_JOINTS,
            "Joint acceleration limit, deg/s^2, per joint: Set Acceleration; 0: none",
        )
        d(
            "safe_pose",
            [0.0, 0.0, -0.6981317007977318, -0.6981317007977318],
            "Joint angles sent on a command timeout or deactivate, rad (tail straight, fins "
            "40 deg leading edge up)",
        )

    def _declare_timing(self) -> None:
        """Declare the failsafe, polling and reconnection times, the frame id and lockstep."""
        d = self._declare
        d(
            "command_timeout",
            0.2,
            "No servo_command for this long (node clock) sends the safe pose, s",
            (0.001, 3600.0),
        )
        d("poll_rate", 20.0, "Get Position of every channel this often, Hz", (0.1, 200.0))
        d("reply_timeout", 0.1, "A query unanswered this long is dropped, s", (0.001, 10.0))
        d(
            "stale_error",
            1.0,
            "Diagnostics ERROR after this long without a reply, s",
            (0.01, 3600.0),
        )
        d("reconnect_min_delay", 0.5, "First wait before reopening a lost port, s", (0.01, 60.0))
        d("reconnect_max_delay", 8.0, "Largest wait between reopen attempts, s", (0.01, 600.0))
        d("frame_id", "base_link", "frame_id of joint_states")
        d(
            "lockstep",
            False,
            "Hardware in the loop: each servo_command's stamp is the device's "
            "time and the positions read back go out on ~/reported at that stamp (transport "
            "sim only)",
        )

    def _declare(self, name, default, description, value_range=None):
        self._names.append(name)
        if name not in RUNTIME:
            description += " [read at configure]"
        try:
            return declare(self, name, default, description, value_range)
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise ValueError(f"parameter {name!r}: {error} (e.g. {default!r})") from error

    def _values(self) -> dict:
        return {name: self.get_parameter(name).value for name in self._names}

    @staticmethod
    def problems(values: dict) -> list[str]:
        """Return what is wrong with a full set of parameter values (empty: nothing)."""
        found = []
        if values["transport"] not in TRANSPORTS:
            found.append(
                f"transport must be one of {', '.join(TRANSPORTS)}, got {values['transport']!r}"
            )
        if values["lockstep"] and values["transport"] != "sim":
            found.append(
                "lockstep needs transport: sim (a real Maestro keeps its own time, "
                "not the commands' stamps)"
            )
        if values["transport"] == "serial" and not values["port"]:
            found.append("port must name a serial device")
        if values["protocol"] not in ("compact", "pololu"):
            found.append(f"protocol must be compact or pololu, got {values['protocol']!r}")
        lists = (
            "channels",
            "neutral_us",
            "us_per_deg",
            "direction",
            "min_us",
            "max_us",
            "travel_deg",
            "rate_limit_deg_s",
            "acceleration_limit_deg_s2",
            "safe_pose",
        )
        short = [name for name in lists if len(values[name]) != NUM_JOINTS]
        if short:
            return found + [
                f"{', '.join(short)} must have {NUM_JOINTS} entries (one per "
                f"joint: {', '.join(JOINT_NAMES)})"
            ]
        found += ServoDriver._joint_problems(values)
        if values["reconnect_min_delay"] > values["reconnect_max_delay"]:
            found.append("reconnect_min_delay must not exceed reconnect_max_delay")
        if not values["frame_id"]:
            found.append("frame_id must not be empty")
        return found

    @staticmethod
    def _joint_problems(values: dict) -> list[str]:
        """Return what is wrong with the per-joint lists (each of the right length)."""
        found = []
        channels = list(values["channels"])
        if len(set(channels)) != NUM_JOINTS or not all(0 <= c <= 23 for c in channels):
            found.append(
                f"channels must be {NUM_JOINTS} different Maestro channels 0-23, got {channels}"
            )
        try:
            calibrations(
                values["neutral_us"],
                values["us_per_deg"],
                values["direction"],
                values["min_us"],
                values["max_us"],
            )
        except ValueError as error:
            found.append(str(error))
        for name, low in (
            ("travel_deg", 0.0),
            ("rate_limit_deg_s", 0.0),
            ("acceleration_limit_deg_s2", -1.0),
        ):
            if not all(math.isfinite(v) and v > low for v in values[name]):
                bound = "positive" if low == 0.0 else "0 (none) or positive"
                found.append(f"{name} must be finite and {bound}, got {list(values[name])}")
        travel = [math.radians(t) for t in values["travel_deg"]]
        if not all(
            math.isfinite(a) and abs(a) <= limit
            for a, limit in zip(values["safe_pose"], travel, strict=True)
        ):
            found.append(f"safe_pose must lie within the travel, got {list(values['safe_pose'])}")
        return found

    def _on_set_parameters(self, parameters):
        values = self._values()
        for parameter in parameters:
            if parameter.name not in RUNTIME and self._configured:
                return reject(
                    f"{parameter.name} is read at configure: deactivate and clean "
                    "up the driver first, then configure it again"
                )
            values[parameter.name] = parameter.value
        found = self.problems(values)
        return reject("; ".join(found)) if found else accept()

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state):
        """Check the parameters, open the device, send the speed and acceleration limits."""
        values = self._values()
        if not self.open_device(lambda: self._prepare(values)):
            return TransitionCallbackReturn.FAILURE
        self._reset_counters()
        self._send_limits()
        self._joint_states = self.create_lifecycle_publisher(
            JointState, topics.JOINT_STATES, STATE_QOS
        )
        self._targets = self.create_lifecycle_publisher(ServoCommand, "~/targets", STATE_QOS)
        self._outputs = [self._joint_states, self._targets]
        # In lockstep a command sent before the two nodes matched must still arrive, and the
        # simulator reads ~/reported as it reads the gait generator's commands.
        self._commands_in = self.create_subscription(
            ServoCommand,
            topics.SERVO_COMMAND,
            self._on_command,
            LOCKSTEP_QOS if self._lockstep else COMMAND_QOS,
        )
        if self._lockstep:
            self._reported_out = self.create_lifecycle_publisher(
                ServoCommand, "~/reported", OUTPUT_QOS
            )
            self._outputs.append(self._reported_out)
            self._lockstep_report = LockstepReporter(self, self._awaited, self._diagnostics)
        self._device_timers = [self.create_timer(1.0 / values["poll_rate"], self._poll)]
        self._configured = True
        self.get_logger().info(f"configured: {self.DEVICE} on {self._transport.description}")
        return super().on_configure(state)

    def _prepare(self, values: dict) -> None:
        found = self.problems(values)
        if found:
            raise ValueError("; ".join(found))
        self._setup(values)
        self._transport = self._make_transport(values)
        self._transport.open()

    def _setup(self, values: dict) -> None:
        self._commands = MaestroCommands(values["protocol"], values["device_number"])
        self._calibrations = calibrations(
            values["neutral_us"],
            values["us_per_deg"],
            values["direction"],
            values["min_us"],
            values["max_us"],
        )
        self._channels = [int(c) for c in values["channels"]]
        self._travel = [math.radians(t) for t in values["travel_deg"]]
        self._speeds = [
            speed_units(math.radians(rate), c.us_per_rad)
            for rate, c in zip(values["rate_limit_deg_s"], self._calibrations, strict=True)
        ]
        self._accelerations = [
            0 if a == 0.0 else acceleration_units(math.radians(a), c.us_per_rad)
            for a, c in zip(values["acceleration_limit_deg_s2"], self._calibrations, strict=True)
        ]
        self._safe_pose = [float(a) for a in values["safe_pose"]]
        self._replies = MaestroReplies(timeout=values["reply_timeout"])
        self._stale_error = values["stale_error"]
        self._reopen_max_wait = max(values["reconnect_max_delay"], self._stale_error)
        self._silent_wait = self._stale_error  # s of silence before the next reopen
        self.frame_id = values["frame_id"]
        self._lockstep = bool(values["lockstep"])
        self._last_stamp_ns = None  # lockstep: the last command's stamp
        self._device_time = 0.0  # lockstep: the emulated device's time, s

    def _make_transport(self, values: dict) -> Transport:
        if values["transport"] == "serial":
            return self.serial_transport(values)
        # In lockstep the device's time is the commands' (from 0, the first tick's stamp).
        clock = (lambda: self._device_time) if self._lockstep else self.now
        emulator = MaestroEmulator(
            channels=max(12, max(self._channels) + 1),
            device_number=values["device_number"],
            min_us=min(values["min_us"]),
            max_us=max(values["max_us"]),
            start_time=clock(),
        )
        return EmulatorTransport(emulator, clock, self._on_bytes, "Maestro emulator")

    def on_activate(self, state):
        """Take commands; the command timeout counts from now."""
        self._active = True
        # The timeout counts from the first poll: under use_sim_time the clock may not have
        # started yet (0), and its first /clock would look like a long silence.
        self._last_command = None
        self.get_logger().info("active: driving the servos")
        return super().on_activate(state)

    def on_deactivate(self, state):
        """Send the safe pose and stop taking commands."""
        self._send_safe_pose("deactivated")
        self._active = False
        self.get_logger().info("inactive: servos at the safe pose")
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Close the device and destroy the publishers, subscription and timers."""
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        """Send the safe pose if driving, then close everything."""
        if self._active:
            self._send_safe_pose("shut down")
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def release(self) -> None:
        """Send the safe pose if driving, then close the port.

        A stopped driver must not leave the tail mid-stroke: the Maestro holds its last
        target.
        """
        if self._active:
            self._send_safe_pose("stopping")
        self._active = False
        super().release()

    def _teardown(self) -> None:
        self._active = False
        super()._teardown()
        for timer in self._device_timers:
            self.destroy_timer(timer)
        self._device_timers = []
        if getattr(self, "_lockstep_report", None) is not None:
            self._lockstep_report.destroy()
            self._lockstep_report = None
        for publisher in self._outputs:
            self.destroy_lifecycle_publisher(publisher)
        self._outputs = []
        if getattr(self, "_commands_in", None) is not None:
            self.destroy_subscription(self._commands_in)
            self._commands_in = None

    # ------------------------------------------------------------------ device
    def _write(self, data: bytes) -> None:
        if self._transport is not None and not self._transport.write(data):
            self._write_failures += 1

    def _on_reconnect(self, stamp: float) -> None:
        # Answers to queries sent before the loss will not come; the device may have been
        # power-cycled and lost its limits.
        self._replies.reset()
        self._send_limits()

    def _send_limits(self) -> None:
        for channel, speed, acceleration in zip(
            self._channels, self._speeds, self._accelerations, strict=True
        ):
            self._write(
                self._commands.set_speed(channel, speed)
                + self._commands.set_acceleration(channel, acceleration)
            )

    def _send(self, angles, mask) -> list[float]:
        """Send the masked joints' angles; return what was sent, as angles (NaN: not sent)."""
        sent = [math.nan] * NUM_JOINTS
        data = b""
        for joint, (angle, commanded) in enumerate(zip(angles, mask, strict=True)):
            if not commanded:
                continue
            limit = self._travel[joint]
            if abs(angle) > limit:
                self._clipped_travel += 1
                angle = math.copysign(limit, angle)
            target, clipped = self._calibrations[joint].target(angle)
            self._clipped_pulse += clipped
            data += self._commands.set_target(self._channels[joint], target)
            sent[joint] = self._calibrations[joint].angle(target)
        self._write(data)
        return sent

    def _publish_targets(self, sent, stamp=None) -> None:
        """Publish what was sent, at ``stamp`` (a command's, in lockstep) or the node clock's."""
        # Stopped by a signal, the context is down: the device still gets the bytes.
        if self._active and self.context.ok():
            message = ServoCommand(
                angle=[0.0 if math.isnan(a) else a for a in sent],
                mask=[not math.isnan(a) for a in sent],
            )
            message.header.stamp = self.get_clock().now().to_msg() if stamp is None else stamp
            message.header.frame_id = self.frame_id
            self._targets.publish(message)

    def _send_safe_pose(self, why: str) -> None:
        if self._transport is None:
            return
        self._publish_targets(self._send(self._safe_pose, [True] * NUM_JOINTS))
        self._failsafe_entries += 1
        self.get_logger().warning(f"{why}: servos sent to the safe pose {self._safe_pose}")

    def _on_command(self, message: ServoCommand) -> None:
        if not self._active:
            self._ignored += 1
            return
        angles, mask = list(message.angle), list(message.mask)
        if not all(math.isfinite(a) for a, m in zip(angles, mask, strict=True) if m):
            self._refused += 1
            self._last_refusal = f"non-finite angle in {angles}"
            return
        self._received += 1
        self._last_command = self.now()
        if self._failsafe:
            self._failsafe = False
            self.get_logger().info("commands resumed")
        if not self._lockstep:
            self._publish_targets(self._send(angles, mask))
            return
        stamp_ns = header_stamp_ns(message)
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            self._stale_commands += 1  # the device's time never runs back
            return
        self._last_stamp_ns = stamp_ns
        self._device_time = max(self._device_time, ns_to_seconds(stamp_ns))
        self._publish_targets(self._send(angles, mask), message.header.stamp)
        self._read_back(message.header.stamp)

    def _read_back(self, stamp) -> None:
        """Lockstep: read the positions one update after the command; publish them at ``stamp``."""
        self._device_time += UPDATE_PERIOD
        self._write(self._queries(self._device_time))
        reported = ServoCommand(
            angle=[0.0 if math.isnan(a) else a for a in self._reported],
            mask=[not math.isnan(a) for a in self._reported],
        )
        reported.header.stamp = stamp
        reported.header.frame_id = self.frame_id
        self._reported_out.publish(reported)

    def _awaited(self) -> tuple[str, int | None]:
        last = self._last_stamp_ns
        return (
            "servo_command" if last is None else f"servo_command after {stamp_text(last)} s"
        ), last

    def _poll(self) -> None:
        """Check the command timeout, expire old queries, ask the positions (and errors)."""
        now = self.now()
        if self._last_command is None:
            self._last_command = now
        if (
            self._active
            and not self._failsafe
            and now - self._last_command > self.get_parameter("command_timeout").value
        ):
            self._failsafe, self._failsafe_at = True, now
            self._send_safe_pose(f"no servo_command for {now - self._last_command:.3f} s")
        if self._lockstep:
            return  # read back once per command, at its stamp
        self._reopen_if_silent(now)
        self._write(self._queries(now))

    def _queries(self, now: float) -> bytes:
        """Return Get Position of every channel (and Get Errors if due), expecting the replies."""
        self._replies.expire(now)
        data = b""
        for channel in self._channels:
            self._replies.expect_position(channel, now)
            data += self._commands.get_position(channel)
        if self._last_errors_query is None or now - self._last_errors_query >= ERRORS_PERIOD:
            self._replies.expect_errors(now)
            data += self._commands.get_errors()
            self._last_errors_query = now
        return data

    def _reopen_if_silent(self, now: float) -> None:
        """Reopen a port whose device has not answered for the silence allowed, with back-off."""
        if not isinstance(self._transport, SerialTransport) or not self._transport.connected:
            return
        since = now - max(self._silent_since, self._last_reply or -math.inf)
        if since <= self._silent_wait:
            return
        self._silent_reopens += 1
        self.get_logger().error(
            f"the Maestro has not answered for {since:.1f} s: reopening {self._transport.port} "
            f"(silent reopen {self._silent_reopens}; next after {2 * self._silent_wait:.1f} s)"
        )
        self._transport.reopen(f"no reply for {since:.1f} s")
        self._silent_since = now
        self._silent_wait = min(2.0 * self._silent_wait, self._reopen_max_wait)

    def _on_bytes(self, data: bytes, stamp: float) -> None:
        for reply in self._replies.feed(data, stamp):
            self._last_reply = stamp
            self._silent_wait = self._stale_error
            if isinstance(reply, PositionReply):
                joint = self._channels.index(reply.channel)
                # Position 0: the channel's pulses are off (no angle to report).
                self._reported[joint] = (
                    math.nan
                    if reply.target == 0
                    else self._calibrations[joint].angle(reply.target)
                )
                if joint == NUM_JOINTS - 1:
                    self._publish_joint_states(stamp)
            else:
                self._error_register |= reply.register
                self._last_errors = reply.register
                if reply.register:
                    self.get_logger().warning(
                        f"Maestro errors: {', '.join(error_names(reply.register))}"
                    )

    def _publish_joint_states(self, stamp: float) -> None:
        on = [joint for joint, angle in enumerate(self._reported) if not math.isnan(angle)]
        if not self._active or not on:
            return
        message = JointState(
            name=[JOINT_NAMES[j] for j in on], position=[self._reported[j] for j in on]
        )
        message.header.stamp.sec, message.header.stamp.nanosec = sec_nanosec(round(stamp * 1e9))
        message.header.frame_id = self.frame_id
        self._joint_states.publish(message)

    # ------------------------------------------------------------------ diagnostics
    def _reset_counters(self) -> None:
        self._received = self._refused = self._ignored = 0
        self._clipped_travel = self._clipped_pulse = 0
        self._write_failures = self._failsafe_entries = 0
        self._silent_reopens = self._stale_commands = 0
        # Silence counts from here, from the last reply, or from the last silent reopen.
        self._silent_since = self.now()
        self._failsafe = False
        self._failsafe_at = None  # node-clock s of the last failsafe entry
        self._last_refusal = ""
        self._last_command = None
        self._last_reply = None
        self._last_errors_query = None
        self._error_register = self._last_errors = 0
        self._reported = [math.nan] * NUM_JOINTS
        self._configured_at = self.now()

    def diagnostic_status(self) -> DiagnosticStatus:
        """Build the current status: level, message and every counter."""
        now = self.now()
        level, message = self._status(now)
        replies = self._replies.counters if self._configured else {}
        values = [
            (
                "state",
                "active" if self._active else ("inactive" if self._configured else "unconfigured"),
            ),
            ("transport", self.get_parameter("transport").value),
            ("endpoint", self._transport.description if self._transport else ""),
            ("commands", self._received),
            ("refused_commands", self._refused),
            ("ignored_commands", self._ignored),
            ("clipped_travel", self._clipped_travel),
            ("clipped_pulse", self._clipped_pulse),
            ("failsafe", self._failsafe),
            ("failsafe_entries", self._failsafe_entries),
            ("write_failures", self._write_failures),
            ("silent_reopens", self._silent_reopens),
            ("stale_commands", self._stale_commands),
            ("replies", replies.get("replies", 0)),
            ("unanswered", replies.get("unanswered", 0)),
            ("unexpected_bytes", replies.get("unexpected_bytes", 0)),
            ("error_register", f"0x{self._error_register:04x}"),
            ("errors", ", ".join(error_names(self._error_register)) or "none"),
            (
                "time_since_last_reply",
                "never" if self._last_reply is None else f"{now - self._last_reply:.3f}",
            ),
        ]
        values += [
            (f"reported_{name}", f"{angle:.4f}")
            for name, angle in zip(JOINT_NAMES, self._reported, strict=True)
        ]
        status = DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: {self.DEVICE}",
            message=message,
            hardware_id=self.get_parameter("port").value,
        )
        status.values = [
            KeyValue(key=k, value=str(v).lower() if isinstance(v, bool) else str(v))
            for k, v in values
        ]
        return status

    def _status(self, now: float) -> tuple[int, str]:
        if not self._configured:
            if self._configure_error:
                return (
                    DiagnosticStatus.ERROR,
                    f"configure failed: {self._configure_error}{self.retry_note()}",
                )
            return DiagnosticStatus.OK, "unconfigured"
        if not self._transport.connected:
            return DiagnosticStatus.ERROR, f"disconnected: {self._transport.last_error}"
        since = now - (self._configured_at if self._last_reply is None else self._last_reply)
        if since > self._stale_error:
            return DiagnosticStatus.ERROR, f"the Maestro has not answered for {since:.1f} s"
        if self._failsafe:
            return DiagnosticStatus.WARN, "failsafe: no servo_command, servos at the safe pose"
        if self._last_errors:
            return (DiagnosticStatus.WARN, f"errors: {', '.join(error_names(self._last_errors))}")
        if self._refused:
            return (
                DiagnosticStatus.WARN,
                f"{self._refused} commands refused ({self._last_refusal})",
            )
        return DiagnosticStatus.OK, "driving" if self._active else "inactive"

    def _publish_diagnostics(self) -> None:
        message = DiagnosticArray(status=[self.diagnostic_status()])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)


def main(args=None):
    """Run the servo driver until SIGINT or SIGTERM."""
    return run_node(ServoDriver, args)
