"""The search: SLSQP from one start, on exact gradients, within the bounds and constraints.

scipy's SLSQP (sequential least-squares quadratic programming; Kraft 1988, as
``scipy.optimize.minimize(method="SLSQP")``) takes the objective's and every constraint's
gradient from :class:`.problem.GaitProblem` (one traced integration per point). The
parameters are scaled to the unit box of their bounds, so that amplitudes (rad), phases
(rad) and frequencies (rad/s) weigh alike in its quasi-Newton steps.

Multi-start: :func:`starts` gives the scenario's own gait first, then uniform random points
of the box (seeded): each start is independent (:mod:`.tasks` runs them here or on Dask).

Pure: no ROS client library, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from .problem import GaitProblem
from .program import AMPLITUDE, FREQUENCY, PHASE

__all__ = ["StartResult", "default_bounds", "search", "starts"]

#: A constraint's margin may fall this far below 0 and still count as held (SLSQP's own
#: feasibility tolerance is of this order).
FEASIBLE_MARGIN = -1e-6


@dataclass
class StartResult:
    """What one start gave.

    Attributes
    ----------
    start, x : list of float
        The start and the end point, in the parameters' units.
    objective : float
        The objective at ``x`` (maximised).
    figures : dict
        Every figure's value at ``x``.
    margins : dict
        Each constraint (as text) -> its margin at ``x`` (>= 0: held).
    feasible : bool
        Every margin above :data:`FEASIBLE_MARGIN`.
    gradient_norm : float
        |d objective / dx| at ``x`` (in the scaled box: of the order of the objective).
    iterations, evaluations : int
        SLSQP's iterations and the integrations they took.
    converged : bool
        SLSQP reported convergence.
    message : str
        SLSQP's message.
    history : list of float
        The objective after each iteration (the start first).
    """

    start: list[float]
    x: list[float]
    objective: float
    figures: dict[str, float]
    margins: dict[str, float]
    feasible: bool
    gradient_norm: float
    iterations: int
    evaluations: int
    converged: bool
    message: str
    history: list[float] = field(default_factory=list)


def default_bounds(problem: GaitProblem) -> list[tuple[float, float]]:
    """Return each parameter's bounds from the servos and its start.

    A bias within the servo's travel; an amplitude from 0 to the travel (its sign is the
    phase's business); a frequency from a quarter to four times its start (the servo's
    rate limit is a constraint, not a bound); a phase within pi of its start.
    """
    vehicle = problem.model.vehicle
    servos = (vehicle.tail_servo,) * 2 + (vehicle.fin_servo,) * 2
    bounds = []
    for value, group in zip(problem.parameters.x0, problem.parameters.groups, strict=True):
        entry = group[0]
        travel = min(servos[e.joint].travel for e in group)
        if entry.term is None:
            bounds.append((-travel, travel))
        elif entry.field == AMPLITUDE:
            bounds.append((0.0, travel))
        elif entry.field == FREQUENCY:
            if value <= 0.0:
                raise ValueError(f"{entry.key()}: a frequency to optimise must start above 0")
            bounds.append((0.25 * value, 4.0 * value))
        else:
            assert entry.field == PHASE
            bounds.append((value - math.pi, value + math.pi))
    return bounds


def starts(
    problem: GaitProblem, bounds: Sequence[tuple[float, float]], count: int, seed: int
) -> list[NDArray[np.float64]]:
    """Return ``count`` starts: the scenario's gait (clipped to the bounds), then random ones."""
    low, high = np.array(bounds).T
    first = np.clip(problem.parameters.x0, low, high)
    rng = np.random.default_rng(seed)
    return [first] + [rng.uniform(low, high) for _ in range(count - 1)]


def search(
    problem: GaitProblem,
    start: NDArray[np.float64],
    bounds: Sequence[tuple[float, float]],
    max_iterations: int = 60,
    tolerance: float = 1e-7,
) -> StartResult:
    """Maximise the problem's objective from ``start`` with SLSQP; see the module docstring."""
    low, high = (np.asarray(v, dtype=float) for v in zip(*bounds, strict=True))
    span = np.where(high > low, high - low, 1.0)

    def point(z: NDArray) -> NDArray:
        return low + np.clip(z, 0.0, 1.0) * span

    def objective(z: NDArray) -> tuple[float, NDArray]:
        value, gradient = problem.objective.value(problem.figures(point(z)))
        return -value, -gradient * span

    def constraint(c):
        return {
            "type": "ineq",
            "fun": lambda z: c.margin(problem.figures(point(z)))[0],
            "jac": lambda z: c.margin(problem.figures(point(z)))[1] * span,
        }

    z0 = (np.clip(np.asarray(start, dtype=float), low, high) - low) / span
    history = [-objective(z0)[0]]
    before = problem.evaluations
    result = minimize(
        objective,
        z0,
        jac=True,
        method="SLSQP",
        bounds=[(0.0, 1.0)] * len(z0),
        constraints=[constraint(c) for c in problem.constraints],
        options={"maxiter": max_iterations, "ftol": tolerance},
        callback=lambda z: history.append(-objective(z)[0]),
    )
    x = point(result.x)
    figures = problem.figures(x)
    margins = {str(c): float(c.margin(figures)[0]) for c in problem.constraints}
    value, gradient = problem.objective.value(figures)
    return StartResult(
        start=[float(v) for v in start],
        x=[float(v) for v in x],
        objective=value,
        figures={name: float(v) for name, (v, _) in figures.items()},
        margins=margins,
        feasible=all(m >= FEASIBLE_MARGIN for m in margins.values()),
        gradient_norm=float(np.linalg.norm(gradient * span)),
        iterations=int(result.nit),
        evaluations=problem.evaluations - before,
        converged=bool(result.success),
        message=str(result.message),
        history=[float(v) for v in history],
    )
