"""Fixed-rate sample clock for the device emulators (time is always an argument).

A device that samples at ``rate_hz`` produces samples at ``t_k = start_time + k / rate_hz``,
k = 0, 1, 2, ... . :meth:`SampleClock.due` returns the sample times that have become due
since the previous call; computing each ``t_k`` from the integer ``k`` (never by adding
periods) keeps the schedule free of accumulated rounding.
"""

from __future__ import annotations

import math

__all__ = ["SampleClock"]


class SampleClock:
    """Schedule of a device's sample instants.

    Parameters
    ----------
    rate_hz : float
        Sample rate in Hz, > 0.
    start_time : float, optional
        Time of sample k = 0 in s (same clock as the ``t`` passed to :meth:`due`).
    max_burst : int, optional
        Most samples returned by one call. When more are due (the caller stalled, or the
        simulation clock jumped), only the newest ``max_burst`` are returned and the older
        ones are skipped, as a device whose transmit buffer overflowed would lose them.
        The number skipped accumulates in :attr:`skipped`.

    Notes
    -----
    If ``t`` goes backwards by more than one period (simulation restarted, ``/clock``
    reset) the schedule restarts with its next sample at ``t``.
    """

    def __init__(self, rate_hz: float, start_time: float = 0.0, max_burst: int = 64) -> None:
        rate_hz = float(rate_hz)
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be finite and > 0, got {rate_hz!r}")
        if int(max_burst) < 1:
            raise ValueError(f"max_burst must be >= 1, got {max_burst!r}")
        self.rate_hz = rate_hz
        self.period = 1.0 / rate_hz
        self.max_burst = int(max_burst)
        self.skipped = 0
        self._origin = float(start_time)
        self._k = 0  # index of the next sample not yet returned

    def next_time(self) -> float:
        """Return the time in s of the next sample not yet returned."""
        return self._origin + self._k * self.period

    def due(self, t: float) -> list[float]:
        """Return the sample times in ``(previous call, t]`` in increasing order.

        Parameters
        ----------
        t : float
            Current time in s. Non-finite values return no samples.

        Returns
        -------
        list of float
            Sample instants t_k <= t not returned before (at most ``max_burst``).
        """
        t = float(t)
        if not math.isfinite(t):
            return []
        if t < self.next_time() - 2.0 * self.period:
            self._origin = t
            self._k = 0
        # Small tolerance so a t computed as k * period in floating point still counts.
        k_last = math.floor((t - self._origin) * self.rate_hz + 1e-9)
        n = k_last - self._k + 1
        if n <= 0:
            return []
        if n > self.max_burst:
            self.skipped += n - self.max_burst
            self._k = k_last - self.max_burst + 1
            n = self.max_burst
        times = [self._origin + (self._k + i) * self.period for i in range(n)]
        self._k = k_last + 1
        return times
