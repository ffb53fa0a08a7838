"""One gait design problem: a scenario, its design parameters, an objective and constraints.

Each evaluation plays the joints program with the parameters ``x`` as the graph plays it
(:mod:`.program`), integrates the scenario's model with the compiled, traced step
(:mod:`fish_sim.core.traced`, JAX), and differentiates the whole integration in forward mode
along the commands' exact tangents, one per parameter: the gradients are exact to rounding,
not finite differences. The figures of :mod:`.steady_state` and the servo limits are read
from that one integration.

Servo limits, always imposed (the vehicle file's servo groups: tail for the peduncle and
caudal joints, fins for the pectoral fins):

* ``travel_<joint>`` = |b| + sum |a| <= the servo's travel (rad): the command stays within
  reach (the scenario's own check, :func:`fish_bringup.headless.runner.check_travel`);
* ``command_rate_<joint>`` = sum |a w| <= the servo's rate limit (rad/s): the commanded speed
  never asks more than the servo's top speed;
* ``envelope_<joint>`` <= 1: the torque the motion needs stays within the servo's
  torque-speed envelope at every sample of the window (:mod:`.steady_state`).

Pure: no ROS client library, no clock.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fish_bringup.headless.runner import default_model_factory, initial_state
from fish_bringup.scenario import Scenario
from fish_graph.joints import JOINT_NAMES
from fish_sim.core.batch import step_count
from fish_sim.core.joint_torque import mechanical_power
from fish_sim.core.state_layout import JOINT_ANGLES, JOINT_RATES, POSITION, QUATERNION
from fish_sim.core.traced import model_signature, traced_model
from fish_sim.identification.measurements import rpy_from_quaternion_xp

from .program import AMPLITUDE, FREQUENCY, ProgramParameters
from .steady_state import OBSERVABLES, QUANTITIES, SENSES, Figure, Window, steady_state_figures

__all__ = ["Constraint", "GaitProblem", "Objective", "FIGURES"]

#: The program's own figures (no integration), with their units.
PROGRAM_FIGURES = {
    **{f"travel_{name}": "rad" for name in JOINT_NAMES},
    **{f"command_rate_{name}": "rad/s" for name in JOINT_NAMES},
}
#: Every figure an objective or a constraint may name, with its unit.
FIGURES = {**QUANTITIES, **PROGRAM_FIGURES}

_TERM = re.compile(r"\s*([+-]?)\s*(?:(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)\s*\*\s*)?([a-z_]+)\s*")


@dataclass(frozen=True)
class Objective:
    """A weighted sum of figures, maximised: ``sum_i w_i figure_i``.

    Attributes
    ----------
    terms : tuple of (float, str)
        Weight and figure name.
    text : str
        As the user wrote it.
    """

    terms: tuple[tuple[float, str], ...]
    text: str

    @classmethod
    def parse(cls, text: str) -> Objective:
        """Read ``speed``, ``cost_of_transport`` or a weighted sum ``speed-2*power``.

        A figure named alone is improved in its own sense (:data:`SENSES`: more speed,
        less cost of transport); a weighted sum is maximised as written.

        Raises ValueError naming the unknown figure or the bad term.
        """
        source = text.strip()
        if source in SENSES:
            return cls(((SENSES[source], source),), source)
        terms, position = [], 0
        while position < len(source):
            match = _TERM.match(source, position)
            if match is None or (terms and not match.group(1)):
                raise ValueError(
                    f"objective {source!r}: expected a figure or a weighted sum such as "
                    f"'speed-2*power' (figures: {', '.join(SENSES)})"
                )
            sign, weight, name = match.groups()
            if name not in SENSES:
                raise ValueError(f"objective {source!r}: no figure {name!r} ({', '.join(SENSES)})")
            value = float(weight) if weight else 1.0
            terms.append((-value if sign == "-" else value, name))
            position = match.end()
        if not terms:
            raise ValueError("the objective is empty")
        return cls(tuple(terms), source)

    def value(self, figures: dict[str, Figure]) -> Figure:
        """Return the objective and its gradient from the figures."""
        total = sum(w * figures[name][0] for w, name in self.terms)
        gradient = sum(w * figures[name][1] for w, name in self.terms)
        return float(total), np.asarray(gradient, dtype=float)


@dataclass(frozen=True)
class Constraint:
    """``figure <= bound`` or ``figure >= bound``.

    Attributes
    ----------
    figure : str
    upper : bool
        True for ``<=``.
    bound : float
        In the figure's unit (:data:`FIGURES`).
    """

    figure: str
    upper: bool
    bound: float

    @classmethod
    def parse(cls, text: str) -> Constraint:
        """Read ``NAME<=VALUE`` or ``NAME>=VALUE``; ValueError with the reason if not."""
        for operator, upper in (("<=", True), (">=", False)):
            if operator in text:
                name, _, bound = text.partition(operator)
                name = name.strip()
                if name not in FIGURES:
                    raise ValueError(
                        f"constraint {text!r}: no figure {name!r} ({', '.join(FIGURES)})"
                    )
                try:
                    value = float(bound)
                except ValueError:
                    raise ValueError(
                        f"constraint {text!r}: {bound.strip()!r} is not a number"
                    ) from None
                if not math.isfinite(value):
                    raise ValueError(f"constraint {text!r}: the bound must be finite")
                return cls(name, upper, value)
        raise ValueError(f"constraint {text!r}: expected NAME<=VALUE or NAME>=VALUE")

    def margin(self, figures: dict[str, Figure]) -> Figure:
        """Return how far inside the constraint the figures are (>= 0 holds) and its gradient."""
        value, gradient = figures[self.figure]
        if self.upper:
            return self.bound - value, -gradient
        return value - self.bound, gradient

    def __str__(self) -> str:
        """Return it as ``figure <= bound``."""
        return f"{self.figure} {'<=' if self.upper else '>='} {self.bound:g}"


class _Observer:
    """The traced step's ``observe``: :data:`OBSERVABLES` of one step of ``model``.

    The pose and the foils' angles of attack at the step's end. The servos' power, torques
    and envelope ratios are read at both ends of the step under the command held over it (a
    command changes at a tick and the servo's demanded acceleration with it, so the torque
    jumps there): the power is the two ends' mean (the trapezoidal rule of the step's work,
    the jumps between steps taken exactly), the torque the end of larger magnitude and the
    ratio the larger.

    Observers of models with one :func:`~fish_sim.core.traced.model_signature` are equal,
    so problems on equal models share one trace (and its compilation).
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        self._key = model_signature(model)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Observer) and other._key == self._key

    def __hash__(self) -> int:
        return hash(self._key)

    def _loads(self, states: Any, commands: Any, xp: Any) -> tuple[Any, Any, Any]:
        torque, needed, available = self.model.flat_joint_torques(states, commands, xp)
        power = mechanical_power(torque, states[:, JOINT_RATES], xp)
        return power, torque, xp.abs(needed) / available

    def __call__(self, start: Any, end: Any, commands: Any, xp: Any) -> Any:
        power_0, torque_0, ratio_0 = self._loads(start, commands, xp)
        power_1, torque_1, ratio_1 = self._loads(end, commands, xp)
        torque = xp.where(xp.abs(torque_0) > xp.abs(torque_1), torque_0, torque_1)
        rpy = rpy_from_quaternion_xp(end[:, QUATERNION], xp)
        flow = self.model.flat_foil_velocities(end, xp)
        attack = xp.arctan2(xp.abs(flow[..., 1]), xp.abs(flow[..., 0]))
        return xp.concatenate(
            [
                end[:, POSITION],
                rpy,
                0.5 * (power_0 + power_1)[:, None],
                torque,
                xp.maximum(ratio_0, ratio_1),
                attack,
                xp.sum(flow * flow, axis=-1),
            ],
            axis=1,
        )


class GaitProblem:
    """The scenario's gait as a function of its design parameters (module docstring).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Open loop, full or planar model; its duration holds the warm-up and the window.
    keys : sequence of str
        The design parameters (:class:`.program.ProgramParameters`).
    objective : Objective
    constraints : sequence of Constraint
        The user's, beside the servo limits.
    cycles : int
        Whole cycles of the starting gait in the averaging window.

    Raises
    ------
    ValueError
        A bad key, a model without joint torques, a command rate the step does not
        divide, or a duration too short for the window.
    """

    def __init__(
        self,
        scenario: Scenario,
        keys: Sequence[str],
        objective: Objective,
        constraints: Sequence[Constraint] = (),
        cycles: int = 5,
    ) -> None:
        self.scenario = scenario
        self.parameters = ProgramParameters(scenario, keys)
        self.objective = objective
        self.model = default_model_factory(scenario)
        if not hasattr(self.model, "flat_joint_torques"):
            raise ValueError(
                f"the {scenario.model} model has no joint torques: optimise on the full or "
                "planar model"
            )
        vehicle = self.model.vehicle
        requested = scenario.dt if scenario.dt is not None else float(self.model.default_dt)
        self.steps, self.dt = step_count(scenario.duration, requested)
        tick = 1.0 / scenario.sensors.command_rate
        self.steps_per_tick = int(round(tick / self.dt))
        if self.steps_per_tick < 1 or abs(self.steps_per_tick * self.dt - tick) > 1e-9 * tick:
            raise ValueError(
                f"the servo command tick {tick:g} s is not a whole number of steps of "
                f"{self.dt:g} s (the graph holds each command over whole steps)"
            )
        self.window = Window.last_cycles(
            self.steps, self.dt, self.parameters.period(self.parameters.x0), cycles
        )
        self.weight = vehicle.total_mass * vehicle.gravity
        servos = (vehicle.tail_servo,) * 2 + (vehicle.fin_servo,) * 2
        self.constraints = [
            *(
                Constraint(f"travel_{n}", True, s.travel)
                for n, s in zip(JOINT_NAMES, servos, strict=True)
            ),
            *(
                Constraint(f"command_rate_{n}", True, s.rate_limit)
                for n, s in zip(JOINT_NAMES, servos, strict=True)
            ),
            *(Constraint(f"envelope_{n}", True, 1.0) for n in JOINT_NAMES),
            *constraints,
        ]
        self._observer = _Observer(self.model)
        self._traced = traced_model(self.model, (), self.dt, self._observer)
        self._cache: dict[bytes, dict[str, Figure]] = {}
        self.evaluations = 0

    # ------------------------------------------------------------------ the gait played
    def held_commands(self, x: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Return the commands held over each step (S, 4) and their tangents (P, S, 4)."""
        ticks = -(-self.steps // self.steps_per_tick)
        t = np.arange(ticks) * (self.steps_per_tick * self.dt)
        held = np.repeat(self.parameters.commands(x, t), self.steps_per_tick, axis=0)
        d_held = np.repeat(self.parameters.command_tangents(x, t), self.steps_per_tick, axis=1)
        return held[: self.steps], d_held[:, : self.steps]

    def _initial(self, command0: NDArray, d_command0: NDArray) -> tuple[NDArray, NDArray]:
        """Return the initial state (21,) and its tangents (P, 21) through its joint angles."""
        state0 = initial_state(self.scenario, self.model, command0)
        d_state0 = np.zeros((len(d_command0), state0.size))
        if self.scenario.initial.joints is not None:
            return state0, d_state0  # fixed by the scenario
        # The state is algebraic in the joint angles: central differences (no integration).
        h = 1e-6
        for j in range(len(JOINT_NAMES)):
            step = np.zeros(len(JOINT_NAMES))
            step[j] = h
            column = (
                initial_state(self.scenario, self.model, command0 + step)
                - initial_state(self.scenario, self.model, command0 - step)
            ) / (2 * h)
            d_state0 += np.outer(d_command0[:, j], column)
        d_state0[:, JOINT_ANGLES] = d_command0  # exactly
        return state0, d_state0

    def simulate(self, x: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Return :data:`OBSERVABLES` at every step (S + 1, n) and their tangents (P, S + 1, n)."""
        held, d_held = self.held_commands(x)
        state0, d_state0 = self._initial(held[0], d_held[:, 0])
        seen, d_seen = self._traced.run(
            [], state0[None], held[:, None], [], d_state0[:, None], d_held[:, :, None]
        )
        assert d_seen is not None
        first = self._observer(state0[None], state0[None], held[:1], np)
        # Row 0 is before the window: its tangents are not read.
        full = np.concatenate([first, seen[:, 0]])
        d_full = np.concatenate([np.zeros((len(x), 1, len(OBSERVABLES))), d_seen[:, :, 0]], axis=1)
        return full, d_full

    # ------------------------------------------------------------------ the figures
    def figures(self, x: NDArray[np.float64]) -> dict[str, Figure]:
        """Return every figure of :data:`FIGURES` at ``x`` as ``(value, gradient (P,))``."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if key not in self._cache:
            seen, d_seen = self.simulate(x)
            self.evaluations += 1
            figures = steady_state_figures(seen, d_seen, self.window, self.weight)
            figures.update(self._program_figures(x))
            self._cache = {key: figures}
        return self._cache[key]

    def _program_figures(self, x: NDArray[np.float64]) -> dict[str, Figure]:
        """Each joint's peak command and peak commanded rate, with their gradients."""
        bias, terms = self.parameters.program(x)
        a, w = terms[..., AMPLITUDE], terms[..., FREQUENCY]
        out: dict[str, Figure] = {}
        for j, name in enumerate(JOINT_NAMES):
            d_peak, d_rate = np.zeros(len(x)), np.zeros(len(x))
            for p, group in enumerate(self.parameters.groups):
                for entry in group:
                    if entry.joint != j:
                        continue
                    if entry.term is None:
                        d_peak[p] += np.sign(bias[j])
                    elif entry.field == AMPLITUDE:
                        d_peak[p] += np.sign(a[j, entry.term])
                        d_rate[p] += np.sign(a[j, entry.term]) * abs(w[j, entry.term])
                    elif entry.field == FREQUENCY:
                        d_rate[p] += abs(a[j, entry.term]) * np.sign(w[j, entry.term])
            out[f"travel_{name}"] = (float(abs(bias[j]) + np.abs(a[j]).sum()), d_peak)
            out[f"command_rate_{name}"] = (float(np.abs(a[j] * w[j]).sum()), d_rate)
        return out
