"""Fixed-step simulation loop over a model, with the trajectory as arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

__all__ = ["BACKENDS", "SimulationResult", "TrajectoryAccessors", "check_backend", "simulate",
           "trajectory_chunks"]

BACKENDS = ("numpy", "jax")


def check_backend(backend: str) -> None:
    """Raise ValueError unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")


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


def trajectory_chunks(model, flat, times, dt: float, command_fn: Callable[[float], Any],
                      thrust_fn: Callable[[float], Any] | None = None,
                      zero_order_hold: bool = False,
                      backend: str = "numpy") -> Iterator[np.ndarray]:
    """Integrate flat states open loop, yielding the states after each chunk of steps.

    The one integration loop of :func:`simulate` and
    :func:`fish_sim.core.batch.simulate_batch`.

    Parameters
    ----------
    model : FullModel or SimplifiedModel
    flat : numpy.ndarray, shape (B, 21)
        States at ``times[0]``.
    times : numpy.ndarray, shape (S,)
        Start time of every step, s.
    dt : float
        Step, s.
    command_fn, thrust_fn, zero_order_hold, backend
        As for :func:`simulate`.

    Yields
    ------
    numpy.ndarray, shape (s, B, 21)
        States at the ends of the next s steps: one step per chunk with numpy, up to
        :data:`fish_sim.core.compiled.CHUNK_STEPS` with JAX.
    """
    check_backend(backend)
    if backend == "jax":
        from .compiled import compiled_trajectory

        yield from compiled_trajectory(model, flat, times, dt, command_fn, thrust_fn,
                                       zero_order_hold)
        return
    state = flat
    for t in times:
        if zero_order_hold:
            command = np.asarray(command_fn(t), dtype=float)
            thrust = None if thrust_fn is None else thrust_fn(t)
        else:
            command, thrust = command_fn, thrust_fn
        state = model.step(state, t, dt, command, thrust)
        yield state[None]


def simulate(model, state0, duration: float, command_fn: Callable[[float], Any],
             dt: float | None = None, thrust_fn: Callable[[float], Any] | None = None,
             zero_order_hold: bool = False, backend: str = "numpy") -> SimulationResult:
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
    backend : {"numpy", "jax"}
        "numpy" (default) steps with :meth:`step`, no start-up cost. "jax" runs the same
        step compiled by XLA (:mod:`fish_sim.core.compiled`): a few seconds to compile,
        then several times faster, so it pays off for runs longer than about a minute
        of simulated time. The trajectories agree to 1e-12.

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
    lead = state.shape[:-1]
    if len(lead) > 1:
        # The integrators work on flat (B, 21) states: flatten the inputs the same way.
        command_fn = _flattened(command_fn, lead)
        if thrust_fn is not None:
            thrust_fn = _flattened_thrust(thrust_fn, lead)
    flat = state.reshape(-1, state.shape[-1])
    done = 0
    for chunk in trajectory_chunks(model, flat, times[:-1], dt, command_fn, thrust_fn,
                                   zero_order_hold, backend):
        states[done + 1:done + 1 + len(chunk)] = chunk.reshape((-1,) + state.shape)
        done += len(chunk)
    return SimulationResult(t=times, states=states, model=model)


def _flattened(command_fn, lead):
    def flat_command(t):
        return np.broadcast_to(np.asarray(command_fn(t), dtype=float), lead + (4,)).reshape(-1, 4)
    return flat_command


def _flattened_thrust(thrust_fn, lead):
    def flat_thrust(t):
        magnitude, direction = thrust_fn(t)
        return (np.broadcast_to(np.asarray(magnitude, dtype=float), lead).reshape(-1),
                np.broadcast_to(np.asarray(direction, dtype=float), lead + (3,)).reshape(-1, 3))
    return flat_thrust
