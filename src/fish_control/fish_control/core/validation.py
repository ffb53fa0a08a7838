"""Parameter validation for the gait generator and the controllers.

Every validator returns ``None`` when the value is acceptable and otherwise a reason
string meant for ``SetParametersResult(successful=False, reason=...)``. The ranges are
data (:data:`HEADING_RANGES`, :data:`DEPTH_RANGES`, :data:`GAIT_RANGES`) so the nodes can
also build their ``FloatingPointRange`` descriptors from them. Values are in SI units and
rad; :func:`deg_to_rad_parameters` converts the paper's degree-based gains at the edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from .gaits import GAIT_FACTORIES


@dataclass(frozen=True)
class ParameterRange:
    """Closed range ``[low, high]`` (open at an end when the flag says so), with unit.

    Attributes
    ----------
    low, high : float
        Bounds.
    unit : str
        Unit, for messages.
    low_open, high_open : bool
        Exclude the bound itself.
    integer : bool
        Value must be an integer.
    """

    low: float
    high: float
    unit: str
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def describe(self) -> str:
        """Human-readable interval, e.g. ``(0, 1] s``."""
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        return f"{lo}{self.low:g}, {self.high:g}{hi} {self.unit}".rstrip()


_DEG = math.pi / 180.0

HEADING_RANGES: Mapping[str, ParameterRange] = {
    "kp": ParameterRange(0.0, 10.0, "rad/rad"),
    "ki": ParameterRange(0.0, 10.0, "1/s"),
    "kd": ParameterRange(0.0, 10.0, "s"),
    "output_limit": ParameterRange(0.0, 90.0 * _DEG, "rad", low_open=True),
    "integral_limit": ParameterRange(0.0, 100.0, "rad s", low_open=True),
    "setpoint": ParameterRange(-2.0 * math.pi, 2.0 * math.pi, "rad"),
    "timeout": ParameterRange(0.0, 10.0, "s", low_open=True),
    "min_samples": ParameterRange(1, 1000, "", integer=True),
}
"""Heading controller parameters (rad, s)."""

DEPTH_RANGES: Mapping[str, ParameterRange] = {
    "kp": ParameterRange(0.0, 20.0, "rad/m"),
    "ki": ParameterRange(0.0, 20.0, "rad/(m s)"),
    "kd": ParameterRange(0.0, 20.0, "rad/(m/s)"),
    "output_limit": ParameterRange(0.0, 60.0 * _DEG, "rad", low_open=True),
    "integral_limit": ParameterRange(0.0, 10.0, "m s", low_open=True),
    "setpoint": ParameterRange(0.0, 20.0, "m"),
    "timeout": ParameterRange(0.0, 10.0, "s", low_open=True),
    "min_samples": ParameterRange(1, 1000, "", integer=True),
}
"""Depth controller parameters (rad, m, s). Depth setpoint positive down."""

GAIT_RANGES: Mapping[str, ParameterRange] = {
    "tail_amplitude": ParameterRange(-90.0 * _DEG, 90.0 * _DEG, "rad"),
    "fin_amplitude": ParameterRange(-60.0 * _DEG, 60.0 * _DEG, "rad"),
    "tail_bias": ParameterRange(-60.0 * _DEG, 60.0 * _DEG, "rad"),
    "fin_bias": ParameterRange(-60.0 * _DEG, 60.0 * _DEG, "rad"),
    "frequency": ParameterRange(0.0, 30.0, "rad/s", low_open=True),
    "thrust": ParameterRange(0.0, 20.0, "N"),
    "offset_ramp_fraction": ParameterRange(0.0, 1.0, "", low_open=True),
}
"""Gait parameters. Frequencies above 30 rad/s exceed what the servos can follow."""

GAIT_PARAMETER_KINDS: Mapping[str, str] = {
    "a1": "tail_amplitude", "a2": "tail_amplitude", "gamma": "tail_bias",
    "a": "fin_amplitude", "angle": "fin_bias", "w": "frequency", "thrust": "thrust",
    "base_frequency": "frequency",
}
"""Keyword of the gait factories -> entry of :data:`GAIT_RANGES`."""


def validate_value(name: str, value, rng: ParameterRange) -> str | None:
    """Check one value against a range; ``None`` if valid, else the reason.

    Parameters
    ----------
    name : str
        Parameter name, for the message.
    value : float or int
        Value.
    rng : ParameterRange
        Allowed range.

    Returns
    -------
    str or None
        Reason of rejection, or ``None``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{name} must be a number, got {type(value).__name__}"
    v = float(value)
    if not math.isfinite(v):
        return f"{name} must be finite, got {value}"
    if rng.integer and v != int(v):
        return f"{name} must be an integer, got {value}"
    below = v <= rng.low if rng.low_open else v < rng.low
    above = v >= rng.high if rng.high_open else v > rng.high
    if below or above:
        return f"{name} = {value:g} is outside {rng.describe()}"
    return None


def validate_output_sign(value) -> str | None:
    """``output_sign`` must be +1 or -1."""
    if isinstance(value, bool) or value not in (1, -1, 1.0, -1.0):
        return f"output_sign must be +1 or -1, got {value!r}"
    return None


def validate_parameters(ranges: Mapping[str, ParameterRange], params: Mapping) -> str | None:
    """Validate a batch of parameters (one set-parameters call).

    Parameters
    ----------
    ranges : mapping
        :data:`HEADING_RANGES`, :data:`DEPTH_RANGES` or :data:`GAIT_RANGES`.
    params : mapping
        Name -> value. ``output_sign`` is always accepted as a name.

    Returns
    -------
    str or None
        The first reason of rejection, or ``None``.
    """
    for name, value in params.items():
        if name == "output_sign":
            reason = validate_output_sign(value)
        elif name in ranges:
            reason = validate_value(name, value, ranges[name])
        else:
            return f"unknown parameter {name!r}; known: {sorted(ranges) + ['output_sign']}"
        if reason:
            return reason
    return None


def validate_heading_parameters(**params) -> str | None:
    """Validate heading controller parameters given as keywords (rad, s)."""
    return validate_parameters(HEADING_RANGES, params)


def validate_depth_parameters(**params) -> str | None:
    """Validate depth controller parameters given as keywords (rad, m, s)."""
    return validate_parameters(DEPTH_RANGES, params)


def validate_gait(name: str, **params) -> str | None:
    """Validate a gait name and its keyword overrides (rad, rad/s, N).

    Parameters
    ----------
    name : str
        Gait name of :data:`~fish_control.core.gaits.GAIT_FACTORIES`.
    **params
        Factory keywords, e.g. ``a1=0.4, w=8.0``.

    Returns
    -------
    str or None
        Reason of rejection, or ``None``.
    """
    if name not in GAIT_FACTORIES:
        return f"unknown gait {name!r}; known: {sorted(GAIT_FACTORIES)}"
    for key, value in params.items():
        kind = GAIT_PARAMETER_KINDS.get(key)
        if kind is None:
            return f"unknown gait parameter {key!r}; known: {sorted(GAIT_PARAMETER_KINDS)}"
        reason = validate_value(key, value, GAIT_RANGES[kind])
        if reason:
            return reason
    try:
        GAIT_FACTORIES[name](**params)
    except (TypeError, ValueError) as exc:
        return f"gait {name!r} rejects {params}: {exc}"
    return None


def deg_to_rad_parameters(params: Mapping[str, float], angular: tuple[str, ...]) -> dict:
    """Convert the named entries from degree units to rad (config edge helper).

    Parameters
    ----------
    params : mapping
        Parameter values, e.g. ``{"kp": 78.7, "integral_limit": 0.15}``.
    angular : tuple of str
        Names whose value is in degrees (or deg per unit) and must be scaled by pi/180.

    Returns
    -------
    dict
        Copy with the angular entries in rad.
    """
    return {k: (math.radians(v) if k in angular else v) for k, v in params.items()}
