"""Byte-exact model of the ADC bridge with a PDCR4010 on its input (simulation and tests).

It renders a true pressure into the bridge's own lines (the protocol and the calibration are
in :mod:`fish_drivers.core.pdcr4010`), so the simulated driver runs the same parser as the
real one; dropped and corrupted lines can be switched on to exercise the receiver.
"""

from __future__ import annotations

import math

import numpy as np

from fish_drivers.core.pdcr4010 import RATE_HZ, SEQ_MODULUS, PDCRCalibration, encode_line
from fish_drivers.core.timing import SampleClock

__all__ = ["PDCR4010Emulator"]


class PDCR4010Emulator:
    """Byte-exact model of the ADC bridge with a PDCR4010 on its input.

    Given the true absolute pressure and time it produces the bytes the bridge sends:
    ``rate_hz`` numbered lines, counts quantised to one ADC count (0.08 % of full scale by
    default), seeded Gaussian noise, saturation at the ADC rails, and optionally dropped or
    corrupted lines to exercise the receiver.

    Parameters
    ----------
    calibration : PDCRCalibration, optional
        The *device's* true calibration (the parser may be given a different one to model
        calibration error).
    rate_hz : float, optional
        Sample rate, Hz.
    noise_std_counts : float, optional
        Noise, counts RMS (default: ``calibration.noise_std_counts``).
    start_time : float, optional
        Time of sample 0, s.
    start_seq : int, optional
        Sequence number of the first sample.
    drop_probability : float, optional
        Probability that a sample's line is lost (its sequence number is still used).
    corrupt_probability : float, optional
        Probability that one payload byte of a line is altered (checksum error).
    seed : int, optional
        Seed of the generator, used when ``rng`` is None.
    rng : numpy.random.Generator, optional
        Noise generator.
    max_burst : int, optional
        See :class:`~fish_drivers.core.timing.SampleClock`.

    Notes
    -----
    A non-finite true pressure produces no line for that sample (its sequence number is
    consumed, so the receiver counts a dropped sample).
    """

    def __init__(
        self,
        calibration: PDCRCalibration | None = None,
        *,
        rate_hz: float = RATE_HZ,
        noise_std_counts: float | None = None,
        start_time: float = 0.0,
        start_seq: int = 0,
        drop_probability: float = 0.0,
        corrupt_probability: float = 0.0,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        max_burst: int = 64,
    ) -> None:
        self.calibration = calibration if calibration is not None else PDCRCalibration()
        noise = self.calibration.noise_std_counts if noise_std_counts is None else noise_std_counts
        if not (math.isfinite(noise) and noise >= 0.0):
            raise ValueError(f"noise_std_counts must be finite and >= 0, got {noise!r}")
        for name, p in (
            ("drop_probability", drop_probability),
            ("corrupt_probability", corrupt_probability),
        ):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {p!r}")
        self.noise_std_counts = float(noise)
        self.drop_probability = float(drop_probability)
        self.corrupt_probability = float(corrupt_probability)
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        self._clock = SampleClock(rate_hz, start_time, max_burst)
        self.seq = int(start_seq) % SEQ_MODULUS
        self._pressure = self.calibration.atmospheric_pa

    def set_pressure(self, absolute_pa: float) -> None:
        """Set the true absolute pressure at the transducer, Pa."""
        self._pressure = float(absolute_pa)

    def set_depth(self, depth_m: float) -> None:
        """Set the true depth, m positive down (hydrostatic, device calibration's water)."""
        self._pressure = self.calibration.absolute_from_depth(float(depth_m))

    @property
    def pressure(self) -> float:
        """True absolute pressure, Pa."""
        return self._pressure

    def sample_counts(self) -> int | None:
        """One ADC conversion of the current truth: noise, quantisation, saturation.

        Returns None for a non-finite truth.
        """
        cal = self.calibration
        ideal = cal.counts_from_absolute(self._pressure)
        if not math.isfinite(ideal):
            return None
        if self.noise_std_counts > 0.0:
            ideal += self.noise_std_counts * float(self._rng.standard_normal())
        return int(min(cal.adc_max, max(cal.adc_min, round(ideal))))

    def _corrupt(self, line: bytes) -> bytes:
        # Alter one byte of the payload (between '$' and '*') to another printable byte.
        star = line.index(b"*")
        i = 1 + int(self._rng.integers(0, star - 1))
        new = (line[i] - 32 + 1 + int(self._rng.integers(0, 94))) % 95 + 32
        return line[:i] + bytes([new]) + line[i + 1 :]

    def output(self, t: float) -> bytes:
        """Bytes the bridge sends up to time ``t``, s: one line per sample in (last, t]."""
        chunks = []
        for _ in self._clock.due(t):
            seq = self.seq
            self.seq = (seq + 1) % SEQ_MODULUS
            counts = self.sample_counts()
            if counts is None:
                continue
            if self.drop_probability > 0.0 and self._rng.random() < self.drop_probability:
                continue
            line = encode_line(seq, counts)
            if self.corrupt_probability > 0.0 and self._rng.random() < self.corrupt_probability:
                line = self._corrupt(line)
            chunks.append(line)
        return b"".join(chunks)

    def handle_command(self, data: bytes) -> bytes:
        """Bytes written to the bridge: it is transmit-only, so nothing is answered."""
        return b""
