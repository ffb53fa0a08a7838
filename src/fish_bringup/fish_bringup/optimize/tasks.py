"""The starts of a ``fish optimize`` as tasks: run here one after another, or on Dask.

Each start is a :class:`StartJob` carrying everything it needs (the parsed scenario, the
keys, the objective and constraints as text, the bounds, the start), run by
:func:`run_start` in this process or as a Dask task on the workers of ``--scheduler``
(:func:`fish_bringup.sweep.cluster.run_tasks`), as ``fish sweep`` runs its chunks and
``fish fit`` its fits. A process keeps the problem it built (the traced, compiled step)
for the next start of the same problem.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from fish_bringup.scenario import Scenario

from .problem import Constraint, GaitProblem, Objective
from .search import StartResult, search

__all__ = ["StartJob", "run_start", "run_starts"]


@dataclass(frozen=True)
class StartJob:
    """One start of one design problem.

    Attributes
    ----------
    scenario : fish_bringup.scenario.Scenario
    keys : tuple of str
    objective : str
    constraints : tuple of str
        The user's (the servo limits are always added).
    cycles : int
    bounds : tuple of (float, float)
    start : tuple of float
    max_iterations : int
    """

    scenario: Scenario
    keys: tuple[str, ...]
    objective: str
    constraints: tuple[str, ...]
    cycles: int
    bounds: tuple[tuple[float, float], ...]
    start: tuple[float, ...]
    max_iterations: int

    def problem_key(self) -> tuple:
        """Return what makes two jobs' problems the same."""
        return (
            self.scenario.model_dump_json(),
            self.keys,
            self.objective,
            self.constraints,
            self.cycles,
        )


def build_problem(job: StartJob) -> GaitProblem:
    """Return the job's problem (ValueError for a bad key, objective or constraint)."""
    return GaitProblem(
        job.scenario,
        job.keys,
        Objective.parse(job.objective),
        [Constraint.parse(c) for c in job.constraints],
        job.cycles,
    )


_PROBLEMS: dict[tuple, GaitProblem] = {}


def run_start(job: StartJob) -> tuple[StartResult, float]:
    """Run one start; return its result and its wall time, s."""
    key = job.problem_key()
    if key not in _PROBLEMS:
        _PROBLEMS.clear()  # one problem per process at a time: its trace is large
        _PROBLEMS[key] = build_problem(job)
    began = time.perf_counter()
    result = search(_PROBLEMS[key], job.start, job.bounds, job.max_iterations)
    return result, time.perf_counter() - began


def run_starts(
    jobs: Sequence[StartJob], scheduler: str | None = None
) -> list[tuple[StartResult, float]]:
    """Run the starts here in order, or as Dask tasks on ``scheduler``; results in job order.

    Raises
    ------
    OSError
        When the scheduler cannot be reached.
    """
    from fish_bringup.sweep.cluster import run_jobs

    return run_jobs(run_start, jobs, scheduler)
