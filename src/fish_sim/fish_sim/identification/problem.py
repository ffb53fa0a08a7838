"""One fit as a least-squares problem: weighted residuals and their exact Jacobian.

The unknowns are the vehicle parameters (scaled by their starting values) and each
recording's initial conditions (:data:`~fish_sim.identification.measurements.INITIAL_NAMES`).
The prediction replays the commands through the model (:func:`fish_sim.core.make_model`,
the one every other path runs) exactly as the lockstep simulator applies them (each command
held over the steps that start at or after its stamp, until the next one) and reads the
attitude and depth at the measurements' own stamps; each residual is divided by its
channel's standard deviation.

Jacobians are exact through the dynamics: the model's step is traced by JAX with the
model's numeric constants as *inputs* (:mod:`fish_sim.core.traced`) instead of compiled-in
literals, and differentiated in forward mode (one tangent per fitted quantity). The
constants and the initial state are algebraic functions of the vehicle parameters, built by
the models' own numpy constructors; their derivatives are central differences of those
constructors (no integration is involved, so they are accurate to about 1e-9 relative).
The method is described in ``IDENTIFICATION.md``.

No ROS, no wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Sequence, overload

import numpy as np
from numpy.typing import ArrayLike

from fish_sim.core.state_layout import STATE_SIZE
from fish_sim.core.traced import ConstantPath, ModelConstants, TracedModel, traced_model

from .measurements import (
    CHANNELS,
    INITIAL_NAMES,
    Recording,
    SensorNoise,
    held_commands,
    observables,
)

__all__ = ["FitProblem"]


def _observe(start: Any, end: Any, commands: Any, xp: Any) -> Any:
    """Return what the fit reads of each step: the measured channels at its end."""
    return observables(end, xp)


@dataclass
class FitProblem:
    """Recordings, model factory and parameterisation of one fit."""

    recordings: Sequence[Recording]
    build_model: Callable[[np.ndarray], Any]
    theta0: np.ndarray
    scale: np.ndarray
    noise: SensorNoise
    dt: float
    traced: TracedModel | None = None
    # {x.tobytes(): (observables, their tangents or None)} of the last evaluation.
    cache: dict[bytes, tuple[np.ndarray, np.ndarray | None]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Hold the commands on the step grid; start each recording from its first readings."""
        self.steps = int(math.ceil(max(r.duration for r in self.recordings) / self.dt)) + 1
        self.commands = np.stack(
            [held_commands(r, self.dt, self.steps) for r in self.recordings], axis=1
        )
        self.n_global = len(self.theta0)
        self.n_local = len(INITIAL_NAMES)
        self.initial0 = np.stack([r.initial_guess() for r in self.recordings])
        self.initial_scale = np.array([0.05, 0.05, 0.05, 0.05, 0.05, 0.05])

    # parameter vector x: global parameters / scale, then each bag's initial conditions
    # The model is whatever build_model returns (a fish_sim model): typed Any.
    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the parameters (P,) and each recording's initial conditions (B, 6) of x."""
        theta = self.theta0 + x[: self.n_global] * self.scale
        local = self.initial0 + x[self.n_global :].reshape(-1, self.n_local) * self.initial_scale
        return theta, local

    def initial_states(self, model: Any, local: np.ndarray) -> np.ndarray:
        """Return each recording's initial state (B, 21) from its initial conditions."""
        states = []
        for recording, (depth, roll, pitch, yaw, surge, heave) in zip(
            self.recordings, local, strict=True
        ):
            states.append(
                model.initial_state(
                    position=(0.0, 0.0, -depth),
                    rpy=(roll, pitch, yaw),
                    velocity=(surge, 0.0, heave),
                    joints=recording.commands[0],
                )
            )
        return np.stack(states)

    def _model_and_state(
        self, theta: np.ndarray, local: np.ndarray
    ) -> tuple[Any, dict[ConstantPath, Any], np.ndarray]:
        model = self.build_model(theta)
        return model, ModelConstants.collect(model), self.initial_states(model, local)

    def evaluate(self, x: np.ndarray, tangents: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Observables (S+1, B, 4) at t = k dt, and d/dx (n, S+1, B, 4) when ``tangents``."""
        key = x.tobytes()
        cached = self.cache.get(key)
        if cached is not None and (cached[1] is not None or not tangents):
            return cached
        theta, local = self.split(x)
        model, constants, state0 = self._model_and_state(theta, local)
        if self.traced is None:
            self.traced = traced_model(
                model, self._varying_paths(theta, constants), self.dt, _observe
            )
        values = [np.asarray(constants[p], dtype=float) for p in self.traced.paths]
        if not tangents:
            seen, _ = self.traced.run(values, state0, self.commands)
            d_full = None
        else:
            d_values, d_state = self._tangent_directions(theta, local, model)
            seen, d_seen = self.traced.run(values, state0, self.commands, d_values, d_state)
            d0 = self._d_observables0(theta, local, d_state)
            d_full = np.concatenate([d0[:, None], d_seen], axis=1)
        full = np.concatenate([observables(state0, np)[None], seen])
        self.cache = {key: (full, d_full)}
        return full, d_full

    def _varying_paths(
        self, theta: np.ndarray, constants: dict[ConstantPath, Any]
    ) -> list[ConstantPath]:
        """Constants that change with any fitted parameter (the rest stay literals)."""
        paths: set[ConstantPath] = set()
        for i in range(self.n_global):
            other = ModelConstants.collect(
                self._bumped(theta, i, 1e-3 * self.scale[i], self.build_model)[1]
            )
            for path, value in constants.items():
                if not np.array_equal(np.asarray(value), np.asarray(other[path])):
                    paths.add(path)
        return sorted(paths)

    def _bumped(
        self, theta: np.ndarray, i: int, step: float, build: Callable[[np.ndarray], Any]
    ) -> tuple[np.ndarray, Any]:
        """``(theta', build(theta'))`` with parameter i moved by ``step``, or back if refused.

        A base value on its own bound (a range's end, inclusive) can move one way only.
        """
        for signed in (step, -step):
            bumped = theta.copy()
            bumped[i] += signed
            try:
                return bumped, build(bumped)
            except ValueError:
                continue
        raise ValueError(f"parameter {i} cannot move by {step:g} either way")

    def _tangent_directions(
        self, theta: np.ndarray, local: np.ndarray, model: Any
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """Tangents of (constants, initial states) along each global x and each local slot.

        A global parameter moves the constants and every bag's initial state; local slot j
        moves initial condition j of every bag at once (each bag its own row, so one tangent
        gives column (bag, j) of every bag).
        """
        assert self.traced is not None  # evaluate() traces the step before asking this
        paths = self.traced.paths
        n_t = self.n_global + self.n_local
        constants = ModelConstants.collect(model)
        d_values = [np.zeros((n_t,) + np.shape(constants[p])) for p in paths]
        d_state = np.zeros((n_t, len(self.recordings), STATE_SIZE))
        centre = None
        for i in range(self.n_global):
            h = 1e-6 * self.scale[i]
            ends: dict[float, tuple[Any, dict[ConstantPath, Any], np.ndarray]] = {}
            for sign in (1.0, -1.0):
                bumped = theta.copy()
                bumped[i] += sign * h
                try:
                    ends[sign] = self._model_and_state(bumped, local)
                except ValueError:
                    pass  # past the vehicle file's range: a one-sided difference
            width = 2 * h
            if len(ends) < 2:
                if not ends:
                    raise ValueError(f"parameter {i} cannot move by {h:g} either way")
                if centre is None:
                    centre = self._model_and_state(theta, local)
                ends.setdefault(1.0, centre)
                ends.setdefault(-1.0, centre)
                width = h
            (_, c_plus, s_plus), (_, c_minus, s_minus) = ends[1.0], ends[-1.0]
            for k, path in enumerate(paths):
                d_values[k][i] = (
                    (np.asarray(c_plus[path]) - np.asarray(c_minus[path])) / width * self.scale[i]
                )
            d_state[i] = (s_plus - s_minus) / width * self.scale[i]
        for j in range(self.n_local):
            h = 1e-6 * self.initial_scale[j]
            plus, minus = local.copy(), local.copy()
            plus[:, j] += h
            minus[:, j] -= h
            d_state[self.n_global + j] = (
                (self.initial_states(model, plus) - self.initial_states(model, minus))
                / (2 * h)
                * self.initial_scale[j]
            )
        return d_values, d_state

    def _d_observables0(
        self, theta: np.ndarray, local: np.ndarray, d_state: np.ndarray
    ) -> np.ndarray:
        """Tangents of the observables at t = 0 (an algebraic function of the state)."""
        h = 1e-7
        model = self.build_model(theta)
        state0 = self.initial_states(model, local)
        return np.stack(
            [
                (observables(state0 + h * d, np) - observables(state0 - h * d, np)) / (2 * h)
                for d in d_state
            ]
        )

    # ------------------------------------------------------------------ residuals
    def sample(
        self, full: np.ndarray, recording_index: int, channel_index: int, t: ArrayLike
    ) -> np.ndarray:
        """Linear interpolation of observable series at stamps ``t`` (exact on the grid)."""
        position = np.clip(np.asarray(t) / self.dt, 0, full.shape[-3] - 1)
        low = np.minimum(np.floor(position + 1e-9).astype(int), full.shape[-3] - 2)
        weight = np.clip(position - low, 0.0, 1.0)
        series = full[..., recording_index, channel_index]
        sampled: np.ndarray = series[..., low] * (1 - weight) + series[..., low + 1] * weight
        return sampled

    @overload
    def residuals(self, x: np.ndarray, tangents: Literal[False] = False) -> np.ndarray: ...

    @overload
    def residuals(
        self, x: np.ndarray, tangents: Literal[True]
    ) -> tuple[np.ndarray, np.ndarray]: ...

    def residuals(
        self, x: np.ndarray, tangents: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Weighted residuals (measured - predicted) / sigma and, when asked, d/dx."""
        full, d_full = self.evaluate(x, tangents)
        parts: list[np.ndarray] = []
        jac_parts: list[np.ndarray] = []
        n_x = len(x)
        for b, recording in enumerate(self.recordings):
            for c, channel in enumerate(CHANNELS):
                t, measured = recording.channel(channel)
                predicted = self.sample(full, b, c, t)
                error = measured - predicted
                if channel == "yaw":
                    error = (error + np.pi) % (2 * np.pi) - np.pi
                sigma = self.noise.of(channel)
                parts.append(error / sigma)
                if tangents:
                    assert d_full is not None  # evaluate() returns them when asked
                    d_pred = self.sample(d_full, b, c, t)  # (tangents, m)
                    block = np.zeros((len(t), n_x))
                    block[:, : self.n_global] = -d_pred[: self.n_global].T / sigma
                    start = self.n_global + b * self.n_local
                    block[:, start : start + self.n_local] = -d_pred[self.n_global :].T / sigma
                    jac_parts.append(block)
        r = np.concatenate(parts)
        return (r, np.concatenate(jac_parts)) if tangents else r
