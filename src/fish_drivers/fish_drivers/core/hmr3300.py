"""Honeywell HMR3300 digital compass: protocol, stream parser, mode policy, emulator.

Protocol (datasheet, HMR3200/3300 "Operational commands")
---------------------------------------------------------
RS-232, 19200 baud, 8N1, ASCII, lines end in ``<CR><LF>``.

- Heading mode (factory default): ``Heading, Pitch, Roll<CR><LF>`` at 8 Hz, decimal degrees
  with one decimal, e.g. ``123.4, 18.6, -0.5``. Heading 0-360 clockwise from magnetic north;
  pitch and roll saturate at +/-60 deg. One public driver reads the second field as roll,
  so the field order is a parameter (:data:`HEADING_PITCH_ROLL` by default).
- Magnetometer mode: ``MagX, MagY, MagZ<CR><LF>``, signed decimal integers (counts, user
  calibration offsets included), e.g. ``1256, -234, -1894``.
- Commands ``*X<CR><LF>``: ``*H`` heading mode, ``*M`` magnetometer mode (both **saved in
  non-volatile memory**, so they are sent only when the stream shows the wrong mode, see
  :class:`ModeSwitchPolicy`), ``*S`` toggles start/stop of streaming (factory default
  start; the first ``*S`` stops), ``*Q`` one reading (allowed only while stopped). An
  invalid command is answered ``#I<CR><LF>``.

Assumptions where the datasheet is silent (see also the package README)
-----------------------------------------------------------------------
- Heading-mode numbers always carry a decimal point and magnetometer counts never do; this
  is how the mode is told from the stream.
- Magnetometer scale: :data:`MAG_COUNTS_PER_TESLA` = 4000 counts per gauss (1 count =
  0.25 mG = 25 nT). Chosen so the datasheet example (|B| = 2285 counts) is an Earth-size
  field (0.57 G); the true scale is not published and must be calibrated if magnetometer
  mode is ever used quantitatively. Device magnetometer axes: x forward, y right, z down.
- Tilt signs: pitch positive nose up, roll positive right side down (see
  :mod:`fish_drivers.core.orientation`).
- ``*Q`` while streaming is ignored (no answer); ``*H``/``*M`` while streaming take effect
  at once in the emulator (the datasheet only says most commands execute immediately when
  stopped).
"""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass

import numpy as np

from fish_drivers.core.framing import DeviceFramer, LineFramer
from fish_drivers.core.orientation import (
    compass_to_quaternion,
    compass_to_rep103,
    rep103_to_compass,
    rotation_from_rpy,
    rpy_from_quaternion,
    wrap_360,
)
from fish_drivers.core.timing import SampleClock

__all__ = [
    "BAUD_RATE",
    "CMD_HEADING_MODE",
    "CMD_MAG_MODE",
    "CMD_QUERY",
    "CMD_START_STOP",
    "HEADING_PITCH_ROLL",
    "HEADING_ROLL_PITCH",
    "HMR3300Emulator",
    "HMR3300Framer",
    "HeadingRecord",
    "MAG_COUNTS_PER_TESLA",
    "MagRecord",
    "Mode",
    "ModeDetector",
    "ModeSwitchPolicy",
    "RATE_HZ",
    "ReplyRecord",
    "encode_command",
    "heading_from_magnetometer",
    "mode_switch_command",
    "parse_line",
]

BAUD_RATE = 19200
"""Serial speed, baud (8 data bits, no parity, 1 stop bit)."""
RATE_HZ = 8.0
"""Streaming rate in heading mode, Hz."""
RESOLUTION_DEG = 0.1
"""Output resolution of heading, pitch and roll, deg."""
TILT_LIMIT_DEG = 60.0
"""Pitch/roll range, deg; the output saturates here."""
MAG_COUNTS_PER_TESLA = 4000.0 / 1.0e-4
"""Assumed magnetometer scale, counts per tesla (4000 counts per gauss), see module notes."""
MAG_SATURATION_COUNTS = 8000
"""Emulated magnetometer saturation, counts (+/-2 gauss at the assumed scale)."""

HEADING_PITCH_ROLL = ("heading", "pitch", "roll")
"""Datasheet field order of heading-mode lines."""
HEADING_ROLL_PITCH = ("heading", "roll", "pitch")
"""Field order used by some public drivers (second field read as roll)."""


class Mode(enum.Enum):
    """Output mode of the compass as seen on the stream."""

    UNKNOWN = "unknown"
    HEADING = "heading"
    MAGNETOMETER = "magnetometer"


def encode_command(letter: str) -> bytes:
    r"""Encode an operational command ``*X<CR><LF>``.

    Parameters
    ----------
    letter : str
        One ASCII letter, e.g. ``"H"``.

    Returns
    -------
    bytes
        e.g. ``b"*H\r\n"``.
    """
    if len(letter) != 1 or not letter.isascii() or not letter.isalpha():
        raise ValueError(f"command must be one ASCII letter, got {letter!r}")
    return b"*" + letter.upper().encode("ascii") + b"\r\n"


CMD_HEADING_MODE = encode_command("H")
"""``*H``: heading mode (written to non-volatile memory)."""
CMD_MAG_MODE = encode_command("M")
"""``*M``: magnetometer mode (written to non-volatile memory)."""
CMD_START_STOP = encode_command("S")
"""``*S``: toggle start/stop of streaming."""
CMD_QUERY = encode_command("Q")
"""``*Q``: one reading, only while stopped."""


@dataclass(frozen=True, slots=True)
class HeadingRecord:
    """One heading-mode reading, compass conventions.

    Attributes
    ----------
    stamp : float
        Receive time, s (the ``stamp`` of the :meth:`HMR3300Framer.feed` call that completed
        the line).
    heading_deg : float
        Clockwise from magnetic north, [0, 360) deg (a device ``360.0`` is mapped to 0).
    pitch_deg : float
        Positive nose up, deg, within +/-60.
    roll_deg : float
        Positive right side down, deg, within +/-60.
    """

    stamp: float
    heading_deg: float
    pitch_deg: float
    roll_deg: float

    def rpy(self, declination_deg: float = 0.0) -> tuple[float, float, float]:
        """REP-103 ``(roll, pitch, yaw)`` in rad, see :func:`compass_to_rep103`."""
        return compass_to_rep103(self.heading_deg, self.pitch_deg, self.roll_deg, declination_deg)

    def quaternion(self, declination_deg: float = 0.0) -> np.ndarray:
        """REP-103 orientation ``(x, y, z, w)`` of body FLU in ENU."""
        return compass_to_quaternion(
            self.heading_deg, self.pitch_deg, self.roll_deg, declination_deg
        )


@dataclass(frozen=True, slots=True)
class MagRecord:
    """One magnetometer-mode reading.

    Attributes
    ----------
    stamp : float
        Receive time, s.
    x, y, z : int
        Field along the device x (forward), y (right), z (down) axes, counts.
    """

    stamp: float
    x: int
    y: int
    z: int

    def tesla(self) -> np.ndarray:
        """Field in tesla in the device frame (x fwd, y right, z down), assumed scale."""
        return np.array([self.x, self.y, self.z], dtype=float) / MAG_COUNTS_PER_TESLA

    def tesla_flu(self) -> np.ndarray:
        """Field in tesla in REP-103 body axes (x forward, y left, z up), assumed scale."""
        return np.array([self.x, -self.y, -self.z], dtype=float) / MAG_COUNTS_PER_TESLA


@dataclass(frozen=True, slots=True)
class ReplyRecord:
    """A device reply such as ``#I`` (invalid command).

    Attributes
    ----------
    stamp : float
        Receive time, s.
    text : str
        The reply without terminator, e.g. ``"#I"``.
    """

    stamp: float
    text: str


_WS = rb"[ \t]*"
_DEC = rb"([+-]?\d{1,5}\.\d{1,4})"
_INT = rb"([+-]?\d{1,6})"
_HEADING_RE = re.compile(_WS + _DEC + _WS + b"," + _WS + _DEC + _WS + b"," + _WS + _DEC + _WS)
_MAG_RE = re.compile(_WS + _INT + _WS + b"," + _WS + _INT + _WS + b"," + _WS + _INT + _WS)
_REPLY_RE = re.compile(_WS + rb"(#[A-Za-z])" + _WS)
_NON_FINITE_RE = re.compile(rb"nan|inf", re.IGNORECASE)

REJECTION_REASONS = ("non_ascii", "parse_error", "non_finite", "out_of_range")
"""Reasons an HMR3300 line is rejected (keys of :attr:`HMR3300Framer.counters`)."""


def _field_indices(field_order) -> tuple[int, int, int]:
    order = tuple(field_order)
    if sorted(order) != ["heading", "pitch", "roll"]:
        raise ValueError(
            f"field_order must be a permutation of ('heading', 'pitch', 'roll'), got {order!r}"
        )
    return order.index("heading"), order.index("pitch"), order.index("roll")


def parse_line(
    line: bytes,
    stamp: float,
    field_order=HEADING_PITCH_ROLL,
    tilt_limit_deg: float = TILT_LIMIT_DEG,
    mag_limit_counts: int = 32767,
):
    """Parse one terminator-free HMR3300 line.

    Parameters
    ----------
    line : bytes
        One line without ``CR``/``LF`` (surrounding spaces and tabs are allowed, and so are
        spaces after the commas).
    stamp : float
        Receive time, s, copied into the record.
    field_order : sequence of str, optional
        Order of heading-mode fields, a permutation of ``("heading", "pitch", "roll")``.
    tilt_limit_deg : float, optional
        Largest accepted |pitch| and |roll|, deg.
    mag_limit_counts : int, optional
        Largest accepted |magnetometer count|.

    Returns
    -------
    HeadingRecord or MagRecord or ReplyRecord or str
        A record, or the rejection reason (one of :data:`REJECTION_REASONS`). Never
        raises on any ``line`` content.
    """
    return _parse(line, stamp, _field_indices(field_order), tilt_limit_deg, mag_limit_counts)


def _parse(line: bytes, stamp: float, indices, tilt_limit_deg: float, mag_limit_counts: int):
    if not line.isascii():
        return "non_ascii"
    m = _HEADING_RE.fullmatch(line)
    if m is not None:
        ih, ip, ir = indices
        values = m.groups()
        heading = float(values[ih])
        pitch = float(values[ip])
        roll = float(values[ir])
        if (
            not (0.0 <= heading <= 360.0)
            or abs(pitch) > tilt_limit_deg
            or (abs(roll) > tilt_limit_deg)
        ):
            return "out_of_range"
        return HeadingRecord(stamp, wrap_360(heading), pitch + 0.0, roll + 0.0)
    m = _MAG_RE.fullmatch(line)
    if m is not None:
        x, y, z = (int(v) for v in m.groups())
        if max(abs(x), abs(y), abs(z)) > mag_limit_counts:
            return "out_of_range"
        return MagRecord(stamp, x, y, z)
    m = _REPLY_RE.fullmatch(line)
    if m is not None:
        return ReplyRecord(stamp, m.group(1).decode("ascii"))
    if _NON_FINITE_RE.search(line) is not None:
        return "non_finite"
    return "parse_error"


class ModeDetector:
    """Infers the output mode from the records on the stream.

    The mode changes only after ``confirm_lines`` consecutive valid records of the other
    kind, so one corrupted line cannot flip it. Rejected lines and replies are ignored.

    Parameters
    ----------
    confirm_lines : int, optional
        Consecutive records needed to (re)establish a mode (default 3, i.e. 0.375 s at
        8 Hz).
    """

    def __init__(self, confirm_lines: int = 3) -> None:
        if int(confirm_lines) < 1:
            raise ValueError(f"confirm_lines must be >= 1, got {confirm_lines!r}")
        self.confirm_lines = int(confirm_lines)
        self.mode = Mode.UNKNOWN
        self._candidate = Mode.UNKNOWN
        self._run = 0

    def update(self, record) -> Mode:
        """Account for one record; return the current mode."""
        if isinstance(record, HeadingRecord):
            kind = Mode.HEADING
        elif isinstance(record, MagRecord):
            kind = Mode.MAGNETOMETER
        else:
            return self.mode
        if kind is self._candidate:
            self._run += 1
        else:
            self._candidate, self._run = kind, 1
        if self._run >= self.confirm_lines:
            self.mode = kind
        return self.mode

    def reset(self) -> None:
        """Forget the mode (e.g. after reopening the port)."""
        self.mode = self._candidate = Mode.UNKNOWN
        self._run = 0


class HMR3300Framer(DeviceFramer):
    """Incremental HMR3300 stream parser: bytes in any split -> records, counted rejections.

    :meth:`feed` returns :class:`HeadingRecord`, :class:`MagRecord` and
    :class:`ReplyRecord` objects in stream order.

    Parameters
    ----------
    field_order : sequence of str, optional
        Heading-mode field order (:data:`HEADING_PITCH_ROLL` per the datasheet, or
        :data:`HEADING_ROLL_PITCH`).
    tilt_limit_deg : float, optional
        Largest accepted |pitch|, |roll|, deg (device saturation, 60).
    mag_limit_counts : int, optional
        Largest accepted |magnetometer count|.
    max_line_length : int, optional
        Longer lines are discarded and counted as ``overlong``.
    mode_confirm_lines : int, optional
        See :class:`ModeDetector`.

    Attributes
    ----------
    counters : RejectionCounters
        ``lines``, ``accepted``, ``overlong``, ``non_ascii``, ``parse_error``,
        ``non_finite``, ``out_of_range``, ``replies`` (device replies, accepted) and
        ``invalid_command_replies`` (``#I``).
    last_rejection : tuple of (str, bytes) or None
        Reason and (first 40 bytes of) the last rejected line, for diagnostics.
    """

    def __init__(
        self,
        field_order=HEADING_PITCH_ROLL,
        tilt_limit_deg: float = TILT_LIMIT_DEG,
        mag_limit_counts: int = 32767,
        max_line_length: int = 82,
        mode_confirm_lines: int = 3,
    ) -> None:
        self._indices = _field_indices(field_order)  # validate now, not on the first line
        self.field_order = tuple(field_order)
        self.tilt_limit_deg = float(tilt_limit_deg)
        self.mag_limit_counts = int(mag_limit_counts)
        super().__init__(REJECTION_REASONS + ("replies", "invalid_command_replies"),
                         max_line_length)
        self._detector = ModeDetector(mode_confirm_lines)

    @property
    def mode(self) -> Mode:
        """Output mode the stream currently shows (:class:`Mode`)."""
        return self._detector.mode

    def _record_of(self, line: bytes, stamp: float):
        result = _parse(line, stamp, self._indices, self.tilt_limit_deg, self.mag_limit_counts)
        if isinstance(result, ReplyRecord):
            self.counters["replies"] += 1
            if result.text == "#I":
                self.counters["invalid_command_replies"] += 1
        elif not isinstance(result, str):
            self._detector.update(result)
        return result

    def reset(self) -> None:
        """Drop any partial line and forget the mode (counters are kept)."""
        super().reset()
        self._detector.reset()


def mode_switch_command(observed: Mode, wanted: Mode) -> bytes:
    """Command that moves the compass from the observed to the wanted mode.

    Parameters
    ----------
    observed : Mode
        Mode the stream shows (:attr:`HMR3300Framer.mode`).
    wanted : Mode
        ``Mode.HEADING`` or ``Mode.MAGNETOMETER``.

    Returns
    -------
    bytes
        ``b""`` when nothing must be sent (already in the wanted mode, or the mode is not
        known yet: never write the non-volatile memory on a guess), else ``*H`` or ``*M``.
    """
    if observed is Mode.UNKNOWN or wanted is Mode.UNKNOWN or observed is wanted:
        return b""
    return CMD_HEADING_MODE if wanted is Mode.HEADING else CMD_MAG_MODE


class ModeSwitchPolicy:
    r"""Decides when to send a mode-switch command, at most once per retry interval.

    ``*H``/``*M`` write the compass's non-volatile memory, so a driver must not send them
    on every start. This policy sends one only when the stream *shows* the wrong mode,
    then waits ``retry_interval_s`` (lines already in flight still show the old mode) and
    gives up after ``max_attempts``.

    Parameters
    ----------
    wanted : Mode, optional
        Target mode (default heading).
    retry_interval_s : float, optional
        Minimum time between two commands, s.
    max_attempts : int, optional
        Commands sent before giving up while the wrong mode persists; the count resets
        once the wanted mode is observed.

    Examples
    --------
    >>> p = ModeSwitchPolicy(Mode.HEADING)
    >>> p.update(Mode.HEADING, 0.0)
    b''
    >>> p.update(Mode.MAGNETOMETER, 0.1)
    b'*H\r\n'
    >>> p.update(Mode.MAGNETOMETER, 0.2)
    b''
    """

    def __init__(
        self, wanted: Mode = Mode.HEADING, retry_interval_s: float = 3.0, max_attempts: int = 3
    ) -> None:
        if wanted is Mode.UNKNOWN:
            raise ValueError("wanted mode must be HEADING or MAGNETOMETER")
        self.wanted = wanted
        self.retry_interval_s = float(retry_interval_s)
        self.max_attempts = int(max_attempts)
        self.attempts = 0
        self.commands_sent = 0
        self._last_sent: float | None = None

    @property
    def gave_up(self) -> bool:
        """True once ``max_attempts`` commands did not bring the wanted mode."""
        return self.attempts >= self.max_attempts

    def update(self, observed: Mode, stamp: float) -> bytes:
        """Return the bytes to write now (``b""`` for nothing).

        Parameters
        ----------
        observed : Mode
            Mode the stream currently shows.
        stamp : float
            Current time, s.
        """
        if observed is self.wanted:
            self.attempts = 0
            self._last_sent = None
            return b""
        command = mode_switch_command(observed, self.wanted)
        if not command or self.gave_up:
            return b""
        if self._last_sent is not None and stamp - self._last_sent < self.retry_interval_s:
            return b""
        self.attempts += 1
        self.commands_sent += 1
        self._last_sent = float(stamp)
        return command


def heading_from_magnetometer(mag_frd, pitch_deg: float, roll_deg: float) -> float:
    """Tilt-compensated magnetic heading from a magnetometer vector.

    Parameters
    ----------
    mag_frd : array_like, shape (3,)
        Field in the device frame (x forward, y right, z down), any unit.
    pitch_deg, roll_deg : float
        Compass tilt (pitch nose up, roll right side down), deg.

    Returns
    -------
    float
        Heading, deg clockwise from magnetic north, [0, 360).
    """
    level = rotation_from_rpy(math.radians(roll_deg), math.radians(pitch_deg), 0.0) @ np.asarray(
        mag_frd, dtype=float
    )
    return wrap_360(math.degrees(math.atan2(-level[1], level[0])))


def _quantise(value: float) -> float:
    return round(value / RESOLUTION_DEG) * RESOLUTION_DEG + 0.0


class HMR3300Emulator:
    """Byte-exact model of an HMR3300 on its serial port.

    Given the true orientation and time it produces the bytes the device sends: 8 Hz
    lines, 0.1 deg resolution, +/-60 deg tilt saturation, Gaussian noise with the
    datasheet's RMS accuracy (seeded), and it answers commands like the device.

    Parameters
    ----------
    rate_hz : float, optional
        Streaming rate, Hz (8).
    heading_noise_deg : float, optional
        Heading noise standard deviation, deg (datasheet 1.0 deg RMS level).
    tilt_noise_deg : float, optional
        Pitch/roll noise standard deviation, deg (datasheet 0.4 deg).
    mag_noise_counts : float, optional
        Magnetometer noise standard deviation, counts.
    field_order : sequence of str, optional
        Heading-mode field order to emit.
    mode : Mode, optional
        Initial output mode (as stored in the device's non-volatile memory).
    streaming : bool, optional
        Initial streaming state (factory default: streaming).
    field_total_t : float, optional
        Earth field magnitude, T (Seattle ~53 uT).
    inclination_deg : float, optional
        Field inclination below horizontal, deg (Seattle ~68.5).
    start_time : float, optional
        Time of the first sample, s.
    seed : int, optional
        Seed of the noise generator, used when ``rng`` is None.
    rng : numpy.random.Generator, optional
        Noise generator (overrides ``seed``).
    max_burst : int, optional
        See :class:`~fish_drivers.core.timing.SampleClock`.

    Attributes
    ----------
    mode : Mode
        Current output mode.
    streaming : bool
        Whether lines are streamed.
    nvm_writes : int
        Number of commands that wrote non-volatile memory (``*H``, ``*M``).
    commands : list of bytes
        Every command line received, in order.
    """

    def __init__(
        self,
        *,
        rate_hz: float = RATE_HZ,
        heading_noise_deg: float = 1.0,
        tilt_noise_deg: float = 0.4,
        mag_noise_counts: float = 2.0,
        field_order=HEADING_PITCH_ROLL,
        mode: Mode = Mode.HEADING,
        streaming: bool = True,
        field_total_t: float = 53.0e-6,
        inclination_deg: float = 68.5,
        start_time: float = 0.0,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        max_burst: int = 64,
    ) -> None:
        if mode is Mode.UNKNOWN:
            raise ValueError("mode must be HEADING or MAGNETOMETER")
        self._indices = _field_indices(field_order)
        for name, value in (
            ("heading_noise_deg", heading_noise_deg),
            ("tilt_noise_deg", tilt_noise_deg),
            ("mag_noise_counts", mag_noise_counts),
        ):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        self.heading_noise_deg = float(heading_noise_deg)
        self.tilt_noise_deg = float(tilt_noise_deg)
        self.mag_noise_counts = float(mag_noise_counts)
        self.mode = mode
        self.streaming = bool(streaming)
        incl = math.radians(inclination_deg)
        # Magnetic NED frame: horizontal component points to magnetic north (+x).
        self._field_ned = float(field_total_t) * np.array([math.cos(incl), 0.0, math.sin(incl)])
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        self._clock = SampleClock(rate_hz, start_time, max_burst)
        self._commands = LineFramer(max_line_length=32)
        self.nvm_writes = 0
        self.commands: list[bytes] = []
        self._truth = (0.0, 0.0, 0.0)

    # -- truth ---------------------------------------------------------------------------
    def set_orientation(self, heading_deg: float, pitch_deg: float, roll_deg: float) -> None:
        """Set the true attitude in compass conventions.

        Parameters
        ----------
        heading_deg : float
            Magnetic heading, deg clockwise from magnetic north (any value; wrapped).
        pitch_deg : float
            Pitch, deg, nose up positive (any value; the output saturates at +/-60).
        roll_deg : float
            Roll, deg, right side down positive.
        """
        self._truth = (float(heading_deg), float(pitch_deg), float(roll_deg))

    def set_orientation_rpy(
        self, roll_rad: float, pitch_rad: float, yaw_rad: float, declination_deg: float = 0.0
    ) -> None:
        """Set the true attitude as REP-103 ZYX angles of body FLU in ENU, rad.

        ``declination_deg`` (positive east) converts true ENU yaw to magnetic heading.
        """
        self._truth = rep103_to_compass(roll_rad, pitch_rad, yaw_rad, declination_deg)

    def set_orientation_quaternion(self, q_xyzw, declination_deg: float = 0.0) -> None:
        """Set the true attitude from a REP-103 quaternion ``(x, y, z, w)`` (body FLU in ENU)."""
        self.set_orientation_rpy(*rpy_from_quaternion(q_xyzw), declination_deg)

    @property
    def truth(self) -> tuple[float, float, float]:
        """True ``(heading_deg, pitch_deg, roll_deg)`` in compass conventions."""
        return self._truth

    # -- bytes out -----------------------------------------------------------------------
    def render_reading(self) -> bytes:
        """One reading in the current mode, as the device formats it (noise included).

        A non-finite truth (diverged simulation) yields ``b""``: no line for that sample.
        """
        heading, pitch, roll = self._truth
        if not (math.isfinite(heading) and math.isfinite(pitch) and math.isfinite(roll)):
            return b""
        if self.mode is Mode.MAGNETOMETER:
            rot = rotation_from_rpy(math.radians(roll), math.radians(pitch), math.radians(heading))
            counts = rot.T @ self._field_ned * MAG_COUNTS_PER_TESLA
            if self.mag_noise_counts > 0.0:
                counts = counts + self._rng.normal(0.0, self.mag_noise_counts, 3)
            x, y, z = (
                int(v)
                for v in np.clip(np.rint(counts), -MAG_SATURATION_COUNTS, MAG_SATURATION_COUNTS)
            )
            return f"{x}, {y}, {z}\r\n".encode("ascii")
        if self.heading_noise_deg > 0.0 or self.tilt_noise_deg > 0.0:
            n = self._rng.normal(0.0, 1.0, 3)
            heading += self.heading_noise_deg * n[0]
            pitch += self.tilt_noise_deg * n[1]
            roll += self.tilt_noise_deg * n[2]
        lim = TILT_LIMIT_DEG
        values = [0.0, 0.0, 0.0]
        ih, ip, ir = self._indices
        values[ih] = wrap_360(_quantise(wrap_360(heading)))
        values[ip] = _quantise(min(lim, max(-lim, pitch)))
        values[ir] = _quantise(min(lim, max(-lim, roll)))
        return ("{:.1f}, {:.1f}, {:.1f}\r\n".format(*values)).encode("ascii")

    def output(self, t: float) -> bytes:
        """Bytes the device sends up to time ``t``.

        Parameters
        ----------
        t : float
            Current time, s (monotonic; see :class:`SampleClock` for jumps).

        Returns
        -------
        bytes
            One line per sample instant in (previous call, t] while streaming (possibly
            ``b""``). While stopped, sample instants pass without output.
        """
        due = self._clock.due(t)
        if not self.streaming or not due:
            return b""
        return b"".join(self.render_reading() for _ in due)

    def handle_command(self, data: bytes) -> bytes:
        r"""Receive bytes written to the device; return its immediate answer.

        Parameters
        ----------
        data : bytes
            Any chunk of what the host writes (commands may be split across calls).

        Returns
        -------
        bytes
            ``b"#I\r\n"`` per invalid command, a reading per ``*Q`` while stopped,
            else ``b""``.
        """
        reply = []
        for line in self._commands.feed(data):
            command = line.strip(b" \t")
            self.commands.append(command)
            if command == b"*S":
                self.streaming = not self.streaming
            elif command == b"*Q":
                if not self.streaming:
                    reply.append(self.render_reading())
            elif command in (b"*H", b"*M"):
                self.mode = Mode.HEADING if command == b"*H" else Mode.MAGNETOMETER
                self.nvm_writes += 1
            else:
                reply.append(b"#I\r\n")
        return b"".join(reply)
