"""Cycle-averaged figures of a gait in its periodic steady state, with their gradients.

A gait is judged once the start-up has died out: the run's last ``cycles`` whole cycles
(the averaging window, of length ``T``) after a warm-up. Each figure is a function of the
observables the traced model reads at every step (:data:`OBSERVABLES`), so its gradient
with respect to the design parameters follows from theirs by the chain rule (the
tangents, forward mode, one per parameter):

* ``speed``: horizontal distance made good over the window / T, m/s (the cycle average of
  the forward speed; positive whatever the heading);
* ``turn_rate``: yaw change over the window / T, rad/s (ENU: positive counter-clockwise,
  a turn to the left);
* ``climb_rate``: z change / T, m/s (up positive), and ``dive_rate`` = -climb_rate;
* ``power``: mean mechanical power of the servos, W (positive work only,
  :func:`fish_sim.core.joint_torque.mechanical_power`);
* ``cost_of_transport``: power / (m g speed), dimensionless (m the vehicle's total mass);
* ``peak_torque_<joint>``: the largest |servo torque| of each joint in the window, N m;
* ``envelope_<joint>``: the largest ratio of the torque the servo's motion needs to what
  its torque-speed envelope gives at that speed (:meth:`FullModel.joint_torques`'
  ``needed`` / ``available``): above 1 the servo cannot follow its command;
* ``roll_excursion``, ``pitch_excursion``: the largest |roll|, |pitch| in the window, rad;
* ``angle_of_attack_<foil>``: the largest angle between a foil's chord line and its flow
  in the window, rad, 0 to pi/2 (``atan2(|v_n|, |v_c|)`` of the velocities its force law
  sees, :meth:`FullModel.flat_foil_velocities`; flow from behind counts by its angle to
  the chord line), over the samples whose flow speed is at least half the window's RMS
  (where the foil's force matters: a fin whose flow nearly stops turns through every
  angle at no force): the caudal fin and both pectoral fins. A law of attached flow holds
  below stall (``post_stall`` blends to the flat plate's above it, DYNAMICS.md).

The window's length is held fixed (from the starting gait's cycle) while a frequency
changes: a window that is not a whole number of the new cycles averages a fraction of a
cycle too many or too few, an error of at most one cycle's ripple over ``cycles`` cycles.
A maximum's gradient is that at its sample (the largest is a kink where two samples tie).

Pure: numpy only; no ROS client library, no clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fish_graph.joints import JOINT_NAMES

__all__ = ["FOILS", "OBSERVABLES", "QUANTITIES", "SENSES", "Window", "steady_state_figures"]

#: The foils, in the model's order.
FOILS = ("caudal", "pectoral_right", "pectoral_left")

#: Columns the traced model reads at each step: position (m, map ENU), attitude (rad), the
#: servos' mechanical power (W), torques (N m, joint order) and envelope ratios (1), the
#: foils' angles of attack (rad) and squared flow speeds (m^2/s^2).
OBSERVABLES = (
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "power",
    *(f"torque_{name}" for name in JOINT_NAMES),
    *(f"envelope_{name}" for name in JOINT_NAMES),
    *(f"angle_of_attack_{name}" for name in FOILS),
    *(f"flow_speed_sq_{name}" for name in FOILS),
)
X, Y, Z, ROLL, PITCH, YAW, POWER = range(7)
TORQUE = slice(7, 7 + len(JOINT_NAMES))
ENVELOPE = slice(TORQUE.stop, TORQUE.stop + len(JOINT_NAMES))
ATTACK = slice(ENVELOPE.stop, ENVELOPE.stop + len(FOILS))
FLOW = slice(ATTACK.stop, ATTACK.stop + len(FOILS))
#: A sample counts for a foil's angle of attack where its flow speed is at least this
#: fraction of the window's RMS flow speed.
FLOW_FRACTION = 0.5

#: Whether more of a figure is better (+1) or less (-1), for an objective that names it alone.
SENSES = {
    "speed": 1.0,
    "turn_rate": 1.0,
    "climb_rate": 1.0,
    "dive_rate": 1.0,
    "power": -1.0,
    "cost_of_transport": -1.0,
    "roll_excursion": -1.0,
    "pitch_excursion": -1.0,
    **{f"peak_torque_{name}": -1.0 for name in JOINT_NAMES},
    **{f"envelope_{name}": -1.0 for name in JOINT_NAMES},
    **{f"angle_of_attack_{name}": -1.0 for name in FOILS},
}
#: Every figure of :func:`steady_state_figures`, with its unit.
QUANTITIES = {
    "speed": "m/s",
    "turn_rate": "rad/s",
    "climb_rate": "m/s",
    "dive_rate": "m/s",
    "power": "W",
    "cost_of_transport": "1",
    "roll_excursion": "rad",
    "pitch_excursion": "rad",
    **{f"peak_torque_{name}": "N m" for name in JOINT_NAMES},
    **{f"envelope_{name}": "1" for name in JOINT_NAMES},
    **{f"angle_of_attack_{name}": "rad" for name in FOILS},
}

Figure = tuple[float, NDArray[np.float64]]


@dataclass(frozen=True)
class Window:
    """The averaging window: rows ``start`` to ``end`` of the observables (t = row dt).

    Attributes
    ----------
    start, end : int
        First and last row (the window spans ``end - start`` steps).
    dt : float
        Step, s.
    """

    start: int
    end: int
    dt: float

    @property
    def length(self) -> float:
        """T, s."""
        return (self.end - self.start) * self.dt

    @classmethod
    def last_cycles(cls, steps: int, dt: float, period: float, cycles: int) -> Window:
        """Return the last ``cycles`` whole cycles of ``period`` s of a run of ``steps`` steps.

        Raises ValueError if the run leaves less than one cycle of warm-up before them.
        """
        span = int(round(cycles * period / dt))
        if steps - span < round(period / dt):
            raise ValueError(
                f"{cycles} cycles of {period:.3g} s and one of warm-up need "
                f"{(cycles + 1) * period:.3g} s; the scenario's duration is {steps * dt:.3g} s"
            )
        return cls(steps - span, steps, dt)


def _peak(values: NDArray, tangents: NDArray) -> Figure:
    """Largest |value| of a series (n,) and its gradient from the tangents (P, n)."""
    k = int(np.argmax(np.abs(values)))
    return float(abs(values[k])), np.sign(values[k]) * tangents[:, k]


def steady_state_figures(
    seen: NDArray[np.float64], tangents: NDArray[np.float64], window: Window, weight: float
) -> dict[str, Figure]:
    """Return every figure of the module docstring as ``(value, gradient (P,))``.

    Parameters
    ----------
    seen : numpy.ndarray, shape (S + 1, n)
        :data:`OBSERVABLES` at t = 0, dt, ..., S dt (the power and torques of row k are
        those of the step ending there).
    tangents : numpy.ndarray, shape (P, S + 1, n)
        Their derivatives with respect to the P design parameters.
    window : Window
    weight : float
        m g of the vehicle, N (for the cost of transport).
    """
    a, b, length = window.start, window.end, window.length
    rows = slice(a + 1, b + 1)  # the steps that end inside the window
    out: dict[str, Figure] = {}
    moved = seen[b, X:Z] - seen[a, X:Z]
    d_moved = tangents[:, b, X:Z] - tangents[:, a, X:Z]
    distance = float(np.hypot(*moved))
    speed = distance / length
    d_speed = d_moved @ moved / (max(distance, 1e-300) * length)
    out["speed"] = (speed, d_speed)
    # Unwrapped: the sum of the wrapped steps (the tangents are unchanged by a 2 pi jump).
    yaw_steps = np.angle(np.exp(1j * np.diff(seen[a : b + 1, YAW])))
    out["turn_rate"] = (
        float(yaw_steps.sum()) / length,
        (tangents[:, b, YAW] - tangents[:, a, YAW]) / length,
    )
    climb = (
        float(seen[b, Z] - seen[a, Z]) / length,
        (tangents[:, b, Z] - tangents[:, a, Z]) / length,
    )
    out["climb_rate"] = climb
    out["dive_rate"] = (-climb[0], -climb[1])
    power = float(seen[rows, POWER].mean())
    d_power = tangents[:, rows, POWER].mean(axis=1)
    out["power"] = (power, d_power)
    scale = weight * max(speed, 1e-300)
    out["cost_of_transport"] = (
        power / scale,
        (d_power * speed - power * d_speed) / (scale * max(speed, 1e-300)),
    )
    out["roll_excursion"] = _peak(seen[rows, ROLL], tangents[:, rows, ROLL])
    out["pitch_excursion"] = _peak(seen[rows, PITCH], tangents[:, rows, PITCH])
    for j, name in enumerate(JOINT_NAMES):
        for figure, columns in (("peak_torque", TORQUE), ("envelope", ENVELOPE)):
            column = columns.start + j
            out[f"{figure}_{name}"] = _peak(seen[rows, column], tangents[:, rows, column])
    for f, name in enumerate(FOILS):
        column, flow = ATTACK.start + f, seen[rows, FLOW.start + f]
        counted = flow >= FLOW_FRACTION**2 * flow.mean()
        out[f"angle_of_attack_{name}"] = _peak(
            seen[rows, column][counted], tangents[:, rows, column][:, counted]
        )
    return out
