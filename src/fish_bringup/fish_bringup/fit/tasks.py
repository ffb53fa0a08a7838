"""The independent pieces of a fit, as tasks: run here one after another, or on Dask.

A ``fish fit`` is several fits and predictions that do not depend on each other: the fit
itself with its held-out prediction, the base vehicle's held-out prediction, and with
``--variants`` one fit and prediction per combination of the discrete model choices.
Each is a :class:`FitJob`, run by :func:`run_fit_job` in this process or as a Dask task
on the workers of ``--scheduler`` (:func:`fish_bringup.sweep.cluster.run_tasks`). A job
carries everything it needs (the parsed recordings and the vehicle tree, not paths), so a
worker on another machine needs neither the bags nor the base vehicle file. A worker
keeps what it traced for one job (the step of the same model and keys) for the next.

No ROS, no wall clock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fish_sim.identification.fit import FitResult, fit_parameters
from fish_sim.identification.measurements import Recording, SensorNoise

from .vehicle_keys import VehicleKeys


@dataclass(frozen=True)
class FitJob:
    """One fit and/or held-out prediction.

    Attributes
    ----------
    keys : VehicleKeys
        Base vehicle (its tree, with the job's model options set) and the fitted keys.
    fit_on : sequence of Recording
        Recordings to fit the parameters to; empty: no fit, ``predict`` is predicted with
        the base values.
    predict : sequence of Recording
        Held-out recordings predicted with the fitted (or base) parameters, their initial
        conditions fitted; may be empty.
    noise : SensorNoise
    dt : float
        Integration step, s.
    max_evaluations : int
        Most model evaluations of the fit's optimiser.
    """

    keys: VehicleKeys
    fit_on: Sequence[Recording]
    predict: Sequence[Recording]
    noise: SensorNoise
    dt: float
    max_evaluations: int


@dataclass(frozen=True)
class FitJobResult:
    """What a :class:`FitJob` gave.

    Attributes
    ----------
    fit : FitResult or None
        The fit, if the job had recordings to fit.
    held_out_rms : dict or None
        The held-out recordings' residual RMS per channel (rad, m), if it had any.
    error : str or None
        Why the job failed (the model diverged or left the vehicle file's ranges): a
        failure of the data, not of the worker, so a task that returns it is not retried.
    """

    fit: FitResult | None = None
    held_out_rms: dict | None = None
    error: str | None = None


def fit(
    recordings, keys: VehicleKeys, noise: SensorNoise, dt: float, max_evaluations: int
) -> FitResult:
    """Fit ``keys`` to ``recordings`` from the base values, in the vehicle file's ranges."""
    return fit_parameters(
        recordings,
        keys.build_model,
        keys.initial,
        noise,
        dt,
        max_evaluations=max_evaluations,
        bounds=keys.bounds,
    )


def held_out(recordings, keys: VehicleKeys, theta, noise: SensorNoise, dt: float) -> dict:
    """Residual RMS of recordings predicted at ``theta``, their initial conditions fitted."""
    return fit_parameters(
        recordings, keys.build_model, theta, noise, dt, fit_global=False
    ).rms_after


def run_fit_job(job: FitJob) -> FitJobResult:
    """Run one job: the fit (if any), then the held-out prediction (if any)."""
    try:
        result = (
            fit(job.fit_on, job.keys, job.noise, job.dt, job.max_evaluations)
            if job.fit_on
            else None
        )
        theta = result.value if result is not None else np.array(job.keys.initial)
        rms = held_out(job.predict, job.keys, theta, job.noise, job.dt) if job.predict else None
    except (ValueError, FloatingPointError) as error:
        return FitJobResult(error=str(error))
    return FitJobResult(fit=result, held_out_rms=rms)


def run_fit_jobs(jobs: Sequence[FitJob], scheduler: str | None = None) -> list[FitJobResult]:
    """Run the jobs here in order, or as Dask tasks on ``scheduler``; results in job order.

    Parameters
    ----------
    jobs : sequence of FitJob
    scheduler : str, optional
        ``tcp://host:port`` of a running Dask scheduler, or ``local:N``
        (:func:`fish_bringup.sweep.cluster.parse_scheduler`).

    Raises
    ------
    OSError
        When the scheduler cannot be reached.
    """
    from fish_bringup.sweep.cluster import run_jobs

    return run_jobs(run_fit_job, jobs, scheduler)
