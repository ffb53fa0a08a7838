"""HMR3300 mode switching on the host: whether and when to send ``*H`` / ``*M``.

The pure decision behind the driver's ``mode`` parameter (time is an argument), separate from
the parser (:mod:`fish_drivers.core.hmr3300`), which only reports the mode the stream shows.
:class:`ModeSwitchPolicy` says why it is careful: both commands write non-volatile memory.
"""

from __future__ import annotations

from fish_drivers.core.hmr3300 import CMD_HEADING_MODE, CMD_MAG_MODE, Mode

__all__ = ["ModeSwitchPolicy", "mode_switch_command"]


def mode_switch_command(observed: Mode, wanted: Mode) -> bytes:
    """Command that moves the compass from the observed to the wanted mode.

    Parameters
    ----------
    observed : Mode
        Mode the stream shows
        (:attr:`fish_drivers.core.hmr3300.HMR3300Framer.mode`).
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
