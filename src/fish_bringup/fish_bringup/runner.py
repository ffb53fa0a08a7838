"""Headless scenario runs: a scenario integrated in-process with the fish_sim core, no ROS.

Open loop, the joint command is the scenario's ``bias + sum a sin(w t + phi)`` as a function
of time (evaluated by the integrator at its stage times). Closed loop (``gait`` +
``controllers``) the servo command comes from :class:`fish_bringup.closed_loop.ClosedLoop`,
as the ROS graph would produce it. The result is a :class:`fish_bringup.trajectory.RunResult`
(frames and units in :mod:`fish_bringup.trajectory`), summarised by
:func:`fish_bringup.metrics.summarize`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from fish_bringup.closed_loop import ClosedLoop
from fish_bringup.scenario import Scenario, ScenarioError
from fish_bringup.trajectory import RunResult, Trajectory
from fish_graph.joints import JOINT_NAMES
from fish_sim.core import ForceSwitches, Vehicle, load_vehicle, make_model
from fish_sim.core.batch import step_count
from fish_sim.core.simulate import trajectory_chunks


def default_model_factory(scenario: Scenario) -> Any:
    """Build the fish_sim model of a scenario.

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Its ``vehicle`` file, ``model`` and ``forces`` switches; its joint commands are
        checked against the vehicle's servo travel (:func:`check_travel`).

    Returns
    -------
    model
        An object with the fish_sim core model interface (``initial_state``, ``step``,
        ``position``, ``rpy``, ``quaternion``, ``body_velocity``, ``joint_angles``,
        ``default_dt``, and ``vehicle`` with its ``water_density`` and ``gravity``).

    Raises
    ------
    ScenarioError
        If the vehicle file is rejected by the core (key ``vehicle``).
    """
    try:
        vehicle = load_vehicle(scenario.vehicle)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ScenarioError([("vehicle", f"rejected by fish_sim: {error}")],
                            scenario.source) from None
    check_travel(scenario, vehicle)
    # Every switch fish_sim knows, read from the scenario's section of the same names.
    forces = ForceSwitches(**{switch.name: getattr(scenario.forces, switch.name)
                              for switch in dataclasses.fields(ForceSwitches)})
    return make_model(scenario.model, vehicle, forces)


def check_travel(scenario: Scenario, vehicle: Vehicle) -> None:
    """Reject joint commands beyond the vehicle's servo travel (keys ``joints.<name>``).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
    vehicle : fish_sim.core.Vehicle
        Its ``tail_servo.travel`` and ``fin_servo.travel`` (rad) bound the commands.

    Raises
    ------
    ScenarioError
        Listing every joint whose peak command exceeds its servo's travel.
    """
    travel = {}
    for names, servo in ((JOINT_NAMES[:2], "tail_servo"), (JOINT_NAMES[2:], "fin_servo")):
        limit = getattr(getattr(vehicle, servo, None), "travel", None)
        for name in names:
            travel[name] = limit
    problems = []
    for name, joint in scenario.joints.items():
        limit = travel.get(name)
        if limit is not None and joint.peak > limit + 1e-12:
            problems.append((f"joints.{name}", f"peak command {joint.peak:.4g} rad exceeds the "
                             f"vehicle's servo travel {limit:.4g} rad"))
    if scenario.depth is not None:
        limit = travel.get(JOINT_NAMES[2])
        if limit is not None and math.radians(scenario.depth.fin_limit) > limit + 1e-12:
            problems.append(("controllers.depth.fin_limit",
                             f"{scenario.depth.fin_limit:g} deg exceeds the fin servo travel "
                             f"{math.degrees(limit):.4g} deg"))
    if problems:
        raise ScenarioError(problems, scenario.source)


def _thrust_argument(scenario: Scenario) -> tuple[float, np.ndarray] | None:
    if scenario.thrust is None:
        return None
    return (scenario.thrust.magnitude, np.asarray(scenario.thrust.direction, dtype=float))


def run_scenario(scenario: Scenario, model_factory: Callable[[Scenario], Any] | None = None,
                 duration: float | None = None, backend: str = "numpy") -> RunResult:
    """Integrate a scenario in-process.

    Open loop the joint command is passed to ``model.step`` as a function of time (the
    fish_sim core evaluates it at the RK4 stage times); closed loop the loop's held servo
    command is passed as an array (zero-order hold, as the servo board receives it).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Validated scenario.
    model_factory : callable, optional
        ``scenario -> model``; default :func:`default_model_factory` (the fish_sim core).
    duration : float, optional
        Overrides the scenario's duration, s.
    backend : {"numpy", "jax"}
        Integrator of an open-loop run (:func:`fish_sim.core.simulate`): "jax" compiles
        the step first (seconds), then runs it several times faster. A closed loop steps
        with numpy: its command depends on the state at every step.

    Returns
    -------
    RunResult
        The integration step actually used is ``duration / ceil(duration / dt)``, so an
        integer number of steps ends exactly at ``duration``
        (:func:`fish_sim.core.batch.step_count`).
    """
    if duration is not None:
        scenario = scenario.with_duration(duration)
    factory = model_factory or default_model_factory
    model = factory(scenario)
    dt_requested = scenario.dt if scenario.dt is not None else float(model.default_dt)
    n, dt = step_count(scenario.duration, dt_requested)

    loop = ClosedLoop(scenario, rows=n + 1) if scenario.closed_loop else None
    command = loop.initial_command() if loop is not None else scenario.joint_command(0.0)
    # Open loop the command is a function of time, evaluated by the integrator at its stage
    # times (continuous input); closed loop it is the held servo command of the loop.
    open_loop_input = scenario.joint_command
    initial = scenario.initial
    joints0 = initial.joints if initial.joints is not None else tuple(command)
    state = model.initial_state(position=initial.position, rpy=initial.rpy,
                                velocity=initial.velocity,
                                angular_velocity=initial.angular_velocity, joints=joints0)
    thrust = _thrust_argument(scenario)
    compiled = None
    if backend != "numpy":
        if loop is not None:
            raise ValueError(f"backend {backend!r} runs open-loop scenarios only; "
                             "a closed loop steps with numpy")
        # The whole open-loop trajectory comes from the compiled integrator, chunk by chunk.
        compiled = itertools.chain.from_iterable(trajectory_chunks(
            model, state[None], np.arange(n) * dt, dt, open_loop_input, thrust,
            backend=backend))

    rows = n + 1
    t_out = np.empty(rows)
    pos = np.empty((rows, 3))
    rpy = np.empty((rows, 3))
    vel = np.empty((rows, 3))
    omega = np.empty((rows, 3))
    cmd = np.empty((rows, 4))
    act = np.empty((rows, 4))

    start = time.perf_counter()
    for k in range(rows):
        t = k * dt
        if loop is not None:
            command = loop.command(k, t, state, model)
        elif k > 0:
            command = scenario.joint_command(t)
        t_out[k] = t
        pos[k] = model.position(state)
        rpy[k] = model.rpy(state)
        v, w = model.body_velocity(state)
        vel[k] = v
        omega[k] = w
        cmd[k] = command
        act[k] = model.joint_angles(state)
        if k < n:
            step_input = np.asarray(command, dtype=float) if loop is not None \
                else open_loop_input
            if compiled is not None:
                state = next(compiled)[0]
            else:
                state = model.step(state, t, dt, step_input, thrust=thrust)
            if not np.all(np.isfinite(model.position(state))):
                raise FloatingPointError(
                    f"the simulation diverged at t = {t + dt:.6g} s (non-finite position); "
                    "try a smaller dt")
    wall = time.perf_counter() - start
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    extra = loop.columns() if loop is not None else {}
    trajectory = Trajectory(t_out, pos, rpy, vel, omega, cmd, act, extra)
    return RunResult(scenario, trajectory, dt, n, wall, loop)

