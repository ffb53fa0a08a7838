"""Fixed-step simulation loop over a model, with the trajectory as arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["SimulationResult", "TrajectoryAccessors", "simulate"]


class TrajectoryAccessors:
    """Quantities of a run's recorded states, through the model's accessors.

    Shared by the run results (:class:`SimulationResult`,
    :class:`fish_sim.core.batch.BatchResult`): the class has ``states``, shape
    ``(T, ..., 21)`` with the T recorded times first, and the ``model`` that produced them.
    """

    @property
    def positions(self) -> np.ndarray:
        """Body-centre positions, world ENU, m, shape (T, ..., 3)."""
        return self.model.position(self.states)

    @property
    def rpy(self) -> np.ndarray:
        """Roll, pitch, yaw (ZYX), rad, with yaw unwrapped along time, shape (T, ..., 3)."""
        angles = np.array(self.model.rpy(self.states))
        angles[..., 2] = np.unwrap(angles[..., 2], axis=0)
        return angles

    @property
    def joint_angles(self) -> np.ndarray:
        """Actual servo angles, rad, shape (T, ..., 4)."""
        return self.model.joint_angles(self.states)

    @property
    def depth(self) -> np.ndarray:
        """Depth of the body centre below the surface, m (positive down, = -z), shape (T, ...)."""
        return -self.positions[..., 2]

    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Body twist (V m/s, Omega rad/s) in base_link at the records, each (T, ..., 3)."""
        return self.model.body_velocity(self.states)


@dataclass(frozen=True)
class SimulationResult(TrajectoryAccessors):
    """Trajectory of a run.

    The accessors of :class:`TrajectoryAccessors` (``positions``, ``rpy``,
    ``joint_angles``, ``depth``, ``body_velocity()``) have T = N + 1.

    Attributes
    ----------
    t : numpy.ndarray, shape (N + 1,)
        Times, s.
    states : numpy.ndarray, shape (N + 1, ..., 21)
        States at ``t`` (time first, then any batch shape of the initial state).
    model : object
        The model that produced the run (for its accessors).
    """

    t: np.ndarray
    states: np.ndarray
    model: Any


def simulate(model, state0, duration: float, command_fn: Callable[[float], Any],
             dt: float | None = None, thrust_fn: Callable[[float], Any] | None = None,
             zero_order_hold: bool = False) -> SimulationResult:
    """Integrate ``model`` from ``state0`` for ``duration`` seconds with fixed steps.

    Parameters
    ----------
    model : FullModel or SimplifiedModel
    state0 : array_like, shape (..., 21)
        Initial state(s); a leading batch shape integrates independent vehicles together.
    duration : float
        s; rounded to a whole number of steps.
    command_fn : callable
        ``command_fn(t) -> (..., 4)`` servo targets, rad, at time t (s).
    dt : float, optional
        Step, s; ``model.default_dt`` by default.
    thrust_fn : callable, optional
        Simplified model: ``thrust_fn(t) -> (magnitude N, direction (3,))``.
    zero_order_hold : bool
        False (default): the inputs are evaluated at the RK4 stage times (a continuous-time
        input, fourth-order accurate). True: sampled at the start of each step and held,
        as a digital controller running at the step rate would.

    Returns
    -------
    SimulationResult
    """
    dt = float(model.default_dt if dt is None else dt)
    steps = int(round(duration / dt))
    state = np.asarray(state0, dtype=float)
    states = np.empty((steps + 1,) + state.shape)
    states[0] = state
    times = np.arange(steps + 1) * dt
    for index in range(steps):
        t = times[index]
        if zero_order_hold:
            command = command_fn(t)
            thrust = None if thrust_fn is None else thrust_fn(t)
        else:
            command, thrust = command_fn, thrust_fn
        state = model.step(state, t, dt, command, thrust)
        states[index + 1] = state
    return SimulationResult(t=times, states=states, model=model)
