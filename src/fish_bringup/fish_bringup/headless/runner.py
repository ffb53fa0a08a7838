"""Headless scenario runs: a scenario integrated in-process with the fish_sim core, no ROS.

Open loop, the joint command is the scenario's ``bias + sum a sin(w t + phi)`` as a function
of time (evaluated by the integrator at its stage times, for the whole run as arrays:
:func:`open_loop_input`), on the backend :func:`choose_backend` picks. Closed loop (``gait`` +
``controllers``) the servo command comes from
:class:`fish_bringup.headless.closed_loop.ClosedLoop`, as the ROS graph would produce it. The
result is a :class:`fish_bringup.results.trajectory.RunResult` (frames and units in
:mod:`fish_bringup.results.trajectory`), summarised by
:func:`fish_bringup.results.metrics.summarize`.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import importlib.util
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from fish_bringup.results.trajectory import RunResult, Trajectory, with_servo_loads
from fish_bringup.scenario import Scenario, ScenarioError
from fish_bringup.scenario.model import MAX_STEPS
from fish_graph.joint_programs import sine_sum
from fish_graph.joints import JOINT_NAMES
from fish_sim.core import ForceSwitches, Vehicle, make_model, xla_cache
from fish_sim.core.batch import step_count
from fish_sim.core.simulate import VectorisedInput, trajectory_chunks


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
        vehicle = scenario.load_vehicle()
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ScenarioError(
            [("vehicle", f"rejected by fish_sim: {error}")], scenario.source
        ) from None
    check_travel(scenario, vehicle)
    if scenario.dt is None and scenario.duration / vehicle.default_dt > MAX_STEPS:
        raise ScenarioError(
            [
                (
                    "dt",
                    f"the vehicle's integration.default_dt of "
                    f"{vehicle.default_dt:g} s makes {scenario.duration:g} s "
                    f"{scenario.duration / vehicle.default_dt:.3g} steps, more than "
                    f"the {MAX_STEPS} a run keeps in memory; give a longer dt",
                )
            ],
            scenario.source,
        )
    # Every switch fish_sim knows, read from the scenario's section of the same names.
    forces = ForceSwitches(
        **{
            switch.name: getattr(scenario.forces, switch.name)
            for switch in dataclasses.fields(ForceSwitches)
        }
    )
    try:
        return make_model(scenario.model, vehicle, forces)
    except (OverflowError, FloatingPointError, ZeroDivisionError) as error:
        raise ScenarioError(
            [
                (
                    "vehicle",
                    f"{scenario.vehicle}: the model cannot be built from its values: {error}",
                )
            ],
            scenario.source,
        ) from None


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
            problems.append(
                (
                    f"joints.{name}",
                    f"peak command {joint.peak:.4g} rad exceeds the "
                    f"vehicle's servo travel {limit:.4g} rad",
                )
            )
    if scenario.depth is not None:
        limit = travel.get(JOINT_NAMES[2])
        if limit is not None and math.radians(scenario.depth.fin_limit) > limit + 1e-12:
            problems.append(
                (
                    "controllers.depth.fin_limit",
                    f"{scenario.depth.fin_limit:g} deg exceeds the fin servo travel "
                    f"{math.degrees(limit):.4g} deg",
                )
            )
    if problems:
        raise ScenarioError(problems, scenario.source)


def _thrust_argument(scenario: Scenario) -> tuple[float, np.ndarray] | None:
    if scenario.thrust is None:
        return None
    return (scenario.thrust.magnitude, np.asarray(scenario.thrust.direction, dtype=float))


def open_loop_input(scenario: Scenario) -> VectorisedInput:
    """Return the scenario's open-loop joint command as a function of arrays of times.

    ``input(times)`` is ``bias + sum_k a_k sin(w_k t + phi_k)`` per joint, rad, shape
    ``times.shape + (4,)`` (paper joint order), with the same arithmetic in the same order as
    :meth:`fish_bringup.scenario.Scenario.joint_command` at each time, so the values are
    the same numbers (a joint with fewer terms adds exact zeros).
    """
    joints = [scenario.joints[name] for name in JOINT_NAMES]
    count = max((len(joint.terms) for joint in joints), default=0)
    bias = np.array([joint.bias for joint in joints], dtype=float)
    # terms[k, :, j]: (amplitude rad, frequency rad/s, phase rad) of term k of joint j.
    terms = np.zeros((count, 3, len(joints)))
    for j, joint in enumerate(joints):
        for k, term in enumerate(joint.terms):
            terms[k, :, j] = term

    def commands(times: np.ndarray) -> np.ndarray:
        return sine_sum(
            bias, terms[:, 0, :].T, terms[:, 1, :].T, terms[:, 2, :].T, times[..., None]
        )

    return VectorisedInput(commands)


#: Backends ``fish run --backend`` accepts: ``auto`` lets :func:`choose_backend` pick.
BACKEND_CHOICES = ("auto", "numpy", "jax")


@dataclasses.dataclass(frozen=True)
class BackendFacts:
    """What the backend choice of a headless run depends on (see :func:`choose_backend`).

    Attributes
    ----------
    steps : int
        Integration steps of the run.
    closed_loop : bool
        The gait generator's engine runs (a gait, with or without controllers).
    jax_available : bool
        JAX is installed.
    jax_warm : bool
        A run of this compiled configuration has finished with the current persistent
        compilation cache (:func:`fish_sim.core.xla_cache.is_warm`); False when the cache
        is disabled.
    """

    steps: int
    closed_loop: bool
    jax_available: bool
    jax_warm: bool


@dataclasses.dataclass(frozen=True)
class BackendCosts:
    """Time model of a run, CPU s (full model, 10 ms step, one process).

    Measured on the 2-core machine of the README's speed table; a machine twice as fast
    moves every figure alike, and the choice depends only on their ratios.

    Attributes
    ----------
    numpy_step : float
        One numpy step, open loop.
    numpy_closed_step : float
        One step of the numpy closed loop (:class:`fish_bringup.headless.closed_loop.ClosedLoop`:
        the step, the loop's sensors and the records).
    jax_start : float
        Importing JAX and tracing the step, paid by every compiled run (measured: 0.7-0.8
        s and 0.6-0.7 s).
    jax_compile : float
        XLA's compile of the step when it is not in the persistent cache.
    jax_step : float
        One compiled step (with the per-step input sampling and the copy out).
    jax_closed_step : float
        One step of the compiled closed loop (a gait cycle per compiled call,
        :func:`fish_bringup.headless.closed_loop_batch.run_closed_loop`), per step.
    cold_slack : float
        A run that JAX would win once its compile is cached compiles even when that makes
        this run up to ``cold_slack`` times slower than numpy (else the cache never fills
        for runs near the break-even and they never get faster).
    """

    numpy_step: float = 0.8e-3
    numpy_closed_step: float = 1.5e-3
    jax_start: float = 1.5
    jax_compile: float = 5.0
    jax_step: float = 0.1e-3
    jax_closed_step: float = 0.15e-3
    cold_slack: float = 1.5


def choose_backend(facts: BackendFacts, costs: BackendCosts = BackendCosts()) -> tuple[str, str]:
    """Pick the faster backend of a headless run; the one place ``--backend auto`` decides.

    The estimated times ``steps * numpy_step`` and ``jax_start (+ jax_compile when the
    compile is not cached) + steps * jax_step`` are compared (with the closed-loop step
    costs for a closed loop); a cold compile is also accepted when the run costs at most
    ``cold_slack`` times numpy's and JAX wins it once cached.

    Parameters
    ----------
    facts : BackendFacts
    costs : BackendCosts

    Returns
    -------
    tuple of (str, str)
        ``(backend, reason)``: "numpy" or "jax", and a short sentence saying why.
    """
    if not facts.jax_available:
        return "numpy", "JAX is not installed"
    if facts.closed_loop:
        numpy_step, jax_step, kind = (
            costs.numpy_closed_step,
            costs.jax_closed_step,
            "closed loop, ",
        )
    else:
        numpy_step, jax_step, kind = costs.numpy_step, costs.jax_step, ""
    numpy_time = facts.steps * numpy_step
    overhead = costs.jax_start + (0.0 if facts.jax_warm else costs.jax_compile)
    jax_time = overhead + facts.steps * jax_step
    cache = "compile cached" if facts.jax_warm else "compile not cached"
    estimate = (
        f"{kind}{facts.steps} steps: about {numpy_time:.1f} s with numpy, "
        f"{jax_time:.1f} s with jax ({cache})"
    )
    if jax_time < numpy_time:
        return "jax", estimate
    warm_time = costs.jax_start + facts.steps * jax_step
    if not facts.jax_warm and warm_time < numpy_time and jax_time <= costs.cold_slack * numpy_time:
        return "jax", f"{estimate}; compiling now makes the next runs faster"
    return "numpy", estimate


def compiled_key(scenario: Scenario, model: Any, dt: float, tick_steps: int | None = None) -> str:
    """Return the :func:`fish_sim.core.xla_cache.warm_key` of a run's compiled step.

    The compiled program depends on the model and its constants (the vehicle and force
    switches are compiled in), the step, the JAX version and, closed loop, the gait (its
    cycle is the length of a compiled call); a wrong hint (e.g. after the fish_sim source
    changed) costs one compile, nothing else. ``tick_steps``: the simulator node's compiled
    lockstep tick of that many steps (``fish run --ros``), not the headless run's program.
    """
    try:
        jax_version = importlib.metadata.version("jax")
    except importlib.metadata.PackageNotFoundError:
        jax_version = None
    facts = {
        "model": scenario.model,
        "vehicle": repr(getattr(model, "vehicle", model)),
        "forces": repr(getattr(model, "forces", None)),
        "dt": dt,
        "jax": jax_version,
        "gait": repr(scenario.gait) if scenario.gait_driven and tick_steps is None else None,
    }
    if tick_steps is not None:
        facts["tick_steps"] = tick_steps
    return xla_cache.warm_key(facts)


def resolve_backend(
    backend: str, scenario: Scenario, model: Any, steps: int, dt: float
) -> tuple[str, str]:
    """Return ``(backend, reason)`` of a run: ``auto`` resolved by :func:`choose_backend`.

    Raises
    ------
    ValueError
        ``jax`` asked for a navigation scenario (its loop runs with numpy only).
    """
    if scenario.navigation is not None:
        if backend == "jax":
            raise ValueError(
                "a navigation scenario runs on the numpy closed loop (the estimator and the "
                "guidance are not compiled); use --backend numpy or auto"
            )
        return "numpy", "navigation: the estimator and the guidance run with numpy"
    if backend != "auto":
        return backend, "chosen with --backend"
    available = importlib.util.find_spec("jax") is not None
    facts = BackendFacts(
        steps=steps,
        closed_loop=scenario.gait_driven,
        jax_available=available,
        jax_warm=available and xla_cache.is_warm(compiled_key(scenario, model, dt)),
    )
    return choose_backend(facts)


def run_scenario(
    scenario: Scenario,
    model_factory: Callable[[Scenario], Any] | None = None,
    duration: float | None = None,
    backend: str = "numpy",
) -> RunResult:
    """Integrate a scenario in-process.

    Open loop the joint command is passed to the integrator as a function of time (the
    fish_sim core evaluates it at the RK4 stage times, for blocks of steps at once);
    closed loop the loop's held servo command is passed as an array (zero-order hold, as
    the servo board receives it).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Validated scenario.
    model_factory : callable, optional
        ``scenario -> model``; default :func:`default_model_factory` (the fish_sim core).
    duration : float, optional
        Overrides the scenario's duration, s.
    backend : {"auto", "numpy", "jax"}
        Integrator: "jax" compiles the step first (seconds, once per machine with the
        persistent cache), then runs it several times faster (open loop
        :func:`fish_sim.core.simulate`; closed loop a gait cycle per compiled call,
        :func:`fish_bringup.headless.closed_loop_batch.run_closed_loop`); "auto" lets
        :func:`choose_backend` pick.

    Returns
    -------
    RunResult
        The integration step actually used is ``duration / ceil(duration / dt)``, so an
        integer number of steps ends exactly at ``duration``
        (:func:`fish_sim.core.batch.step_count`). ``backend`` and ``backend_reason`` say
        which integrator ran and why.
    """
    if backend not in BACKEND_CHOICES:
        raise ValueError(f"backend must be one of {BACKEND_CHOICES}, got {backend!r}")
    if duration is not None:
        scenario = scenario.with_duration(duration)
    factory = model_factory or default_model_factory
    model = factory(scenario)
    dt_requested = scenario.dt if scenario.dt is not None else float(model.default_dt)
    n, dt = step_count(scenario.duration, dt_requested)
    backend, reason = resolve_backend(backend, scenario, model, n, dt)
    if scenario.gait_driven:
        if backend != "numpy":  # a gait cycle per compiled call
            from fish_bringup.headless.closed_loop_batch import run_closed_loop

            result = run_closed_loop(scenario, model, backend)
            xla_cache.mark_warm(compiled_key(scenario, model, dt))
        else:
            result = _run_closed_loop(scenario, model, n, dt)
    else:
        result = _run_open_loop(scenario, model, n, dt, backend)
        if backend == "jax":
            from fish_sim.core.compiled import CHUNK_STEPS  # JAX is imported by now

            if n >= CHUNK_STEPS:  # the chunk shape that long runs compile
                xla_cache.mark_warm(compiled_key(scenario, model, dt))
    return dataclasses.replace(result, backend=backend, backend_reason=reason)


def initial_state(scenario: Scenario, model: Any, command) -> np.ndarray:
    """Return the scenario's initial state (21,), its joints at ``command`` unless it sets them."""
    initial = scenario.initial
    joints0 = initial.joints if initial.joints is not None else tuple(command)
    return model.initial_state(
        position=initial.position,
        rpy=initial.rpy,
        velocity=initial.velocity,
        angular_velocity=initial.angular_velocity,
        joints=joints0,
    )


def _diverged(t: float) -> FloatingPointError:
    return FloatingPointError(
        f"the simulation diverged at t = {t:.6g} s (non-finite position); try a smaller dt"
    )


def _trajectory(
    model: Any,
    t: np.ndarray,
    states: np.ndarray,
    commands: np.ndarray,
    extra: dict[str, np.ndarray],
) -> Trajectory:
    """Return the records of a run from its states (T, 21), by the accessors on whole arrays."""
    velocity, angular_velocity = model.body_velocity(states)
    rpy = np.array(model.rpy(states))
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    trajectory = Trajectory(
        t,
        np.array(model.position(states)),
        rpy,
        np.asarray(velocity),
        np.asarray(angular_velocity),
        np.asarray(commands, dtype=float),
        np.array(model.joint_angles(states)),
        extra,
    )
    return with_servo_loads(trajectory, model, states)


def _run_open_loop(scenario: Scenario, model: Any, n: int, dt: float, backend: str) -> RunResult:
    """Integrate an open-loop scenario, the command sampled for the whole run as arrays."""
    command_input = open_loop_input(scenario)
    t_out = np.arange(n + 1) * dt
    commands = command_input(t_out)
    state0 = initial_state(scenario, model, commands[0])
    states = np.empty((n + 1,) + state0.shape)
    states[0] = state0
    start = time.perf_counter()
    done = 0
    for chunk in trajectory_chunks(
        model,
        states[:1],
        t_out[:-1],
        dt,
        command_input,
        _thrust_argument(scenario),
        backend=backend,
    ):
        block = chunk[:, 0]
        finite = np.all(np.isfinite(model.position(block)), axis=-1)
        if not finite.all():
            raise _diverged(t_out[done + 1 + int(np.argmin(finite))])
        states[done + 1 : done + 1 + len(block)] = block
        done += len(block)
    wall = time.perf_counter() - start
    return RunResult(scenario, _trajectory(model, t_out, states, commands, {}), dt, n, wall)


def _run_closed_loop(scenario: Scenario, model: Any, n: int, dt: float) -> RunResult:
    """Step a closed-loop scenario with numpy, the loop's held command at every step.

    The records are taken state by state, as the loop's sensors read them.
    """
    # Imported here: the controllers pull in scipy, which an open-loop run never needs.
    from fish_bringup.headless.closed_loop import ClosedLoop

    loop = ClosedLoop(scenario, rows=n + 1)
    state = initial_state(scenario, model, loop.initial_command())
    thrust = _thrust_argument(scenario)
    rows = n + 1
    t_out = np.empty(rows)
    pos = np.empty((rows, 3))
    rpy = np.empty((rows, 3))
    vel = np.empty((rows, 3))
    omega = np.empty((rows, 3))
    cmd = np.empty((rows, 4))
    act = np.empty((rows, 4))
    states = np.empty((rows,) + state.shape)

    start = time.perf_counter()
    for k in range(rows):
        t = k * dt
        command = loop.command(k, t, state, model)
        t_out[k] = t
        pos[k] = model.position(state)
        rpy[k] = model.rpy(state)
        v, w = model.body_velocity(state)
        vel[k] = v
        omega[k] = w
        cmd[k] = command
        act[k] = model.joint_angles(state)
        states[k] = state
        if k < n:
            state = model.step(state, t, dt, np.asarray(command, dtype=float), thrust=thrust)
            if not np.all(np.isfinite(model.position(state))):
                raise _diverged(t + dt)
    wall = time.perf_counter() - start
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    trajectory = with_servo_loads(
        Trajectory(t_out, pos, rpy, vel, omega, cmd, act, loop.columns()), model, states
    )
    return RunResult(scenario, trajectory, dt, n, wall, loop)
