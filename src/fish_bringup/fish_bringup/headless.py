"""Headless scenario runs: the ``fish run`` subcommand, its summary and its CSV.

A scenario (:mod:`fish_bringup.scenario`) is integrated in-process with the fish_sim core,
without ROS. Open loop, the joint command is the scenario's ``bias + sum a sin(w t + phi)``
as a function of time (evaluated by the integrator at its stage times). Closed loop
(``gait`` + ``controllers``, see :class:`ClosedLoop`) the gait scheduler of fish_control
produces the servo command at ``sensors.command_rate``, the sensors are sampled at their
device rates through the fish_drivers emulators and parsers, and the cycle-averaged
controllers are updated once per gait cycle, as the ROS graph does.

Frames and units of every output: position world ENU, m (z = 0 at the surface, negative
below); roll, pitch, yaw ZYX Euler angles of the body in the world, rad, yaw unwrapped
(continuous across +/-pi); body velocities in the body frame (x forward, y left, z up), m/s
and rad/s; joint angles rad in the paper's order.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fish_bringup.scenario import (
    JOINT_NAMES,
    ScenarioError,
    load_scenario,
)
from fish_sim.core.simulate import BACKENDS, trajectory_chunks

#: Tolerances of the settling time: depth m, heading rad.
DEPTH_TOLERANCE = 0.02
HEADING_TOLERANCE = math.radians(2.0)

#: First columns of the CSV, in order.
CSV_POSE_COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
#: Body-frame velocity columns of the CSV (linear m/s, angular rad/s).
CSV_VELOCITY_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")


@dataclass
class Trajectory:
    """Time series of a run, one row per integration step (plus the initial state).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time, s.
    position : ndarray, shape (n, 3)
        World ENU, m.
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw, rad; yaw unwrapped.
    velocity, angular_velocity : ndarray, shape (n, 3)
        Body frame, m/s and rad/s.
    command, joints : ndarray, shape (n, 4)
        Commanded and actual joint angles, rad, paper order.
    extra : dict of str to ndarray, shape (n,)
        Closed-loop signals (measurements, setpoints, controller outputs), in CSV order.
    """

    t: np.ndarray
    position: np.ndarray
    rpy: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    command: np.ndarray
    joints: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def depth(self):
        """Depth below the surface, m (positive down): ``-z``."""
        return -self.position[:, 2]

    def columns(self):
        """Return ``(header, table)`` of the CSV: names and an (n, k) array."""
        header = list(CSV_POSE_COLUMNS) + list(CSV_VELOCITY_COLUMNS)
        header += [f"cmd_{name}" for name in JOINT_NAMES]
        header += [f"act_{name}" for name in JOINT_NAMES]
        header += list(self.extra)
        parts = [self.t[:, None], self.position, self.rpy, self.velocity,
                 self.angular_velocity, self.command, self.joints]
        parts += [np.asarray(v, dtype=float)[:, None] for v in self.extra.values()]
        return header, np.hstack(parts)


@dataclass
class RunResult:
    """Outcome of :func:`run_scenario`: the scenario, its trajectory and run facts."""

    scenario: object
    trajectory: Trajectory
    dt: float
    steps: int
    wall_time: float
    loop: object = None


# --------------------------------------------------------------------------------------------
# Model construction
# --------------------------------------------------------------------------------------------


def default_model_factory(scenario):
    """Build the fish_sim model of a scenario.

    Returns
    -------
    model
        An object with the fish_sim core model interface (``initial_state``, ``step``,
        ``position``, ``rpy``, ``body_velocity``, ``joint_angles``, ``default_dt``).

    Raises
    ------
    ScenarioError
        If the vehicle file is rejected by the core (key ``vehicle``).
    """
    from fish_sim.core import ForceSwitches, load_vehicle, make_model

    try:
        vehicle = load_vehicle(scenario.vehicle)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ScenarioError([("vehicle", f"rejected by fish_sim: {error}")],
                            scenario.source) from None
    check_travel(scenario, vehicle)
    forces = ForceSwitches(**asdict(scenario.forces))
    return make_model(scenario.model, vehicle, forces)


def check_travel(scenario, vehicle):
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


def _thrust_argument(scenario):
    if scenario.thrust is None:
        return None
    return (scenario.thrust.magnitude, np.asarray(scenario.thrust.direction, dtype=float))


def _step_count(duration, dt):
    """Return the step count and the step (<= ``dt``) that end exactly at ``duration``."""
    n = max(1, int(math.ceil(duration / dt - 1e-9)))
    return n, duration / n


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


def run_scenario(scenario, model_factory=None, duration=None, backend="numpy"):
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
        integer number of steps ends exactly at ``duration``.
    """
    if duration is not None:
        scenario = scenario.with_duration(duration)
    factory = model_factory or default_model_factory
    model = factory(scenario)
    dt_requested = scenario.dt if scenario.dt is not None else float(model.default_dt)
    n, dt = _step_count(scenario.duration, dt_requested)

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


# --------------------------------------------------------------------------------------------
# Closed loop
# --------------------------------------------------------------------------------------------


def build_gait(gait):
    """Return the fish_control ``Gait`` of a scenario's ``gait`` entry."""
    from fish_control.core.gaits import make_gait

    params = {}
    if gait.amplitudes is not None:
        params["a1"], params["a2"] = gait.amplitudes
    if gait.frequency is not None:
        params["w"] = gait.frequency
    return make_gait(gait.name, **params)


class _SensorInTheLoop:
    """Common part of the sensors in the loop: an ideal one reads the truth at its rate.

    Parameters
    ----------
    sensors : fish_bringup.scenario.Sensors
        The scenario's sensor section (``model``: ``"ideal"`` or the emulated devices).
    rate : float
        Sample rate, Hz.
    """

    def __init__(self, sensors, rate):
        self.ideal = sensors.model == "ideal"
        self.period = 1.0 / rate
        self._next = 0

    def _ideal_samples(self, t, value):
        """Return ``value`` once per sample instant ``k * period`` in (previous call, t]."""
        out = []
        while self._next * self.period <= t + 1e-9:
            out.append(float(value))
            self._next += 1
        return out


class _Compass(_SensorInTheLoop):
    """HMR3300 in the loop: truth -> (device bytes -> driver parser) -> ENU yaw, rad."""

    def __init__(self, sensors):
        super().__init__(sensors, sensors.compass_rate)
        if not self.ideal:
            from fish_drivers.core.hmr3300 import HeadingRecord, HMR3300Emulator, HMR3300Framer

            self._record_type = HeadingRecord
            scale = sensors.compass_noise
            self._device = HMR3300Emulator(rate_hz=sensors.compass_rate,
                                           heading_noise_deg=scale,
                                           tilt_noise_deg=0.4 * scale, seed=sensors.seed)
            self._parser = HMR3300Framer()

    def samples(self, t, rpy):
        """Return the yaw readings, rad, that the driver publishes in (previous call, t]."""
        if self.ideal:
            return self._ideal_samples(t, rpy[2])
        self._device.set_orientation_rpy(*[float(x) for x in rpy])
        records = self._parser.feed(self._device.output(t), t)
        return [r.rpy()[2] for r in records if isinstance(r, self._record_type)]


class _DepthSensor(_SensorInTheLoop):
    """PDCR4010 in the loop: truth depth -> (bridge bytes -> driver parser) -> depth, m."""

    def __init__(self, sensors):
        super().__init__(sensors, sensors.pressure_rate)
        if not self.ideal:
            from fish_drivers.core.pdcr4010 import PDCR4010Emulator, PDCR4010Framer

            self._device = PDCR4010Emulator(rate_hz=sensors.pressure_rate,
                                            noise_std_counts=sensors.pressure_noise,
                                            seed=sensors.seed + 1)
            self._parser = PDCR4010Framer()

    def samples(self, t, depth):
        """Return the depth readings, m positive down, published in (previous call, t]."""
        if self.ideal:
            return self._ideal_samples(t, depth)
        self._device.set_depth(float(depth))
        return [r.depth_m for r in self._parser.feed(self._device.output(t), t)]


class ClosedLoop:
    """The ROS graph's closed loop, in-process and deterministic.

    Per integration step at time ``t`` (the same order as the graph's callbacks):

    1. servo command: at ``sensors.command_rate`` the fish_control ``GaitScheduler`` is
       stepped (gait + controller contributions, ramped at cycle boundaries), the scenario's
       open-loop ``joints`` inputs of the joints nobody else drives are added, and the
       command is held until the next command instant, as the gait generator publishes it;
       every controller receives the new gait state (as from the gait-state topic);
    2. sensors: the compass (``compass_rate``) and the pressure bridge (``pressure_rate``)
       render the true attitude and depth; each reading goes to its controller with the
       latest gait state;
    3. a controller output that changed (once per gait cycle, from the cycle-mean error) is
       handed to the scheduler for the cycle it names.

    Differences from the ROS graph, on purpose: the devices see the truth of the current
    integration step (the simulator node publishes truth at its own rate, so there it is up
    to one truth period old), and no message is ever lost or delayed.

    Gains are converted from the scenario's node-parameter units (deg) to the control core's
    rad: depth ``kp``, ``ki``, ``kd`` and ``fin_limit`` by deg -> rad; heading gains are
    ratios of angles (unchanged) and ``output_limit`` deg -> rad.

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Closed-loop scenario (``gait`` and at least one controller).
    rows : int
        Number of time steps that will be recorded.
    """

    def __init__(self, scenario, rows):
        from fish_control.core.controllers import DepthController, HeadingController
        from fish_control.core.gaits import GaitScheduler

        self.scenario = scenario
        self.gait = build_gait(scenario.gait)
        self.period = self.gait.period
        self.scheduler = GaitScheduler(self.gait, t0=0.0)
        self.controllers = {}
        if scenario.depth is not None:
            d = scenario.depth
            self.controllers["depth"] = DepthController(
                setpoint=d.setpoint, kp=math.radians(d.kp), ki=math.radians(d.ki),
                kd=math.radians(d.kd), output_limit=math.radians(d.fin_limit),
                integral_limit=d.integral_limit, output_sign=d.output_sign)
            self.depth_sensor = _DepthSensor(scenario.sensors)
        if scenario.heading is not None:
            h = scenario.heading
            self.controllers["heading"] = HeadingController(
                setpoint=h.target(0.0), kp=h.kp, ki=h.ki, kd=h.kd,
                output_limit=math.radians(h.output_limit), output_sign=h.output_sign)
            self.compass = _Compass(scenario.sensors)
        self._command_period = 1.0 / scenario.sensors.command_rate
        self._next_command = 0
        self._command = None
        self._gait_state = None
        self._measured = {"depth": math.nan, "heading": math.nan}
        names = ("cycle_index", "depth_measured", "depth_setpoint", "fin_angle",
                 "yaw_measured", "heading_setpoint", "tail_bias")
        self._log = {name: np.full(rows, np.nan) for name in names}
        self.updates = {name: 0 for name in self.controllers}

    def initial_command(self):
        """Return the command at t = 0, rad, shape (4,) (the servos' initial position)."""
        return np.array(self.gait.angles(0.0), dtype=float) + self.scenario.joint_command(0.0)

    def _apply(self, name, output, t):
        if output.updated:
            self.scheduler.set_contribution(name, output.offsets, t,
                                            effective_cycle=max(output.cycle_index, 0))
            self.updates[name] += 1

    def command(self, k, t, state, model):
        """Advance the loop to step ``k`` at time ``t`` s; return the held command, rad."""
        if self._next_command * self._command_period <= t + 1e-9:
            while self._next_command * self._command_period <= t + 1e-9:
                self._next_command += 1
            joint_command = self.scheduler.step(t)
            # Joints that neither the gait nor a controller drives keep the scenario's own
            # open-loop input (validation leaves only those non-zero).
            self._command = (np.array(joint_command.angles, dtype=float)
                             + self.scenario.joint_command(t))
            self._gait_state = joint_command.state
            for name, controller in self.controllers.items():
                self._apply(name, controller.update(t, None, self._gait_state), t)
        if "heading" in self.controllers:
            controller = self.controllers["heading"]
            target = self.scenario.heading.target(t)
            if target != controller.setpoint:
                controller.set_setpoint(target)
            for yaw in self.compass.samples(t, model.rpy(state)):
                self._measured["heading"] = yaw
                self._apply("heading", controller.update(t, yaw, self._gait_state), t)
        if "depth" in self.controllers:
            controller = self.controllers["depth"]
            depth = -float(model.position(state)[2])
            for reading in self.depth_sensor.samples(t, depth):
                self._measured["depth"] = reading
                self._apply("depth", controller.update(t, reading, self._gait_state), t)
        log = self._log
        log["cycle_index"][k] = self._gait_state.cycle_index
        if "depth" in self.controllers:
            log["depth_measured"][k] = self._measured["depth"]
            log["depth_setpoint"][k] = self.controllers["depth"].setpoint
            log["fin_angle"][k] = self.controllers["depth"].output
        if "heading" in self.controllers:
            log["yaw_measured"][k] = self._measured["heading"]
            log["heading_setpoint"][k] = self.controllers["heading"].setpoint
            log["tail_bias"][k] = self.controllers["heading"].output
        return self._command

    def columns(self):
        """Return the closed-loop CSV columns (only those of the active controllers)."""
        keep = ["cycle_index"]
        if "depth" in self.controllers:
            keep += ["depth_measured", "depth_setpoint", "fin_angle"]
        if "heading" in self.controllers:
            keep += ["yaw_measured", "heading_setpoint", "tail_bias"]
        return {name: self._log[name] for name in keep}


# --------------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------------


def path_length(position):
    """Length of a polyline of positions, m: sum of the step lengths."""
    return float(np.sum(np.linalg.norm(np.diff(position, axis=0), axis=1)))


def _finite_or_none(x):
    if x is None:
        return None
    x = float(x)
    return x + 0.0 if math.isfinite(x) else None  # + 0.0: no "-0.0" in the JSON


def cycle_mean(t, signal, period):
    """Trailing moving average of ``signal`` over one gait period.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Uniformly spaced times, s.
    signal : ndarray, shape (n,)
        Samples.
    period : float
        Averaging window, s.

    Returns
    -------
    ndarray, shape (n,)
        Mean of the samples in ``(t - period, t]``; the first ``period`` averages what exists.
    """
    signal = np.asarray(signal, dtype=float)
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    width = max(1, int(round(period / dt))) if dt > 0 else 1
    csum = np.concatenate(([0.0], np.cumsum(signal)))
    idx = np.arange(len(signal))
    lo = np.maximum(idx + 1 - width, 0)
    return (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)


def settling_metrics(t, value, target, t_change, period, tolerance):
    """Settling time, overshoot and final error of a cycle-averaged response.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time, s.
    value, target : ndarray, shape (n,)
        Measured quantity and its setpoint (same units: m or rad).
    t_change : float
        Time of the last setpoint change, s (0 for a constant setpoint).
    period : float
        Gait cycle period, s; the body's oscillation at the gait frequency is removed with a
        trailing one-period moving average before any metric is taken.
    tolerance : float
        Settling band, same unit as ``value``.

    Returns
    -------
    dict
        ``error`` mean |target - value| over the last gait cycle (raw signal, not averaged,
        so it includes the body's oscillation at the gait frequency); ``mean_error`` mean of
        ``value - target`` over the last cycle (signed; the oscillation averages out);
        ``settling_time`` s after ``t_change`` from which the averaged error stays inside
        the band to the end (None if it never does, or only within the last cycle);
        ``overshoot`` largest excursion of the averaged value past the final target, in the
        direction of the last step, after ``t_change`` (>= 0, same unit);
        ``overshoot_fraction`` the same divided by the size of the last step (None for a
        step smaller than the tolerance).
    """
    t = np.asarray(t, dtype=float)
    value = np.asarray(value, dtype=float)
    target = np.asarray(target, dtype=float)
    last = t >= t[-1] - period
    error = float(np.mean(np.abs(target[last] - value[last])))
    mean_error = float(np.mean(value[last] - target[last]))
    averaged = cycle_mean(t, value, period)
    after = t >= t_change
    final_target = float(target[-1])
    outside = np.abs(averaged - target) > tolerance
    outside &= after
    settling = None
    if not outside[-1]:
        idx = np.nonzero(outside)[0]
        first_inside = (idx[-1] + 1) if len(idx) else int(np.argmax(after))
        if t[-1] - t[first_inside] >= period:
            settling = float(t[first_inside] - t_change)
    start_index = int(np.argmax(after))
    start_value = float(averaged[start_index]) if t_change > 0 else float(value[0])
    step = final_target - start_value
    overshoot = 0.0
    if abs(step) > 0:
        excursion = np.sign(step) * (averaged[after] - final_target)
        overshoot = max(0.0, float(np.max(excursion)))
    fraction = overshoot / abs(step) if abs(step) >= tolerance else None
    return {"error": error, "mean_error": mean_error, "settling_time": settling,
            "overshoot": overshoot, "overshoot_fraction": fraction}


def summarize(result):
    """Return the JSON summary of a run (plain floats, lists, None; no NaN).

    Keys
    ----
    ``scenario``, ``model``: source file and model name. ``duration`` s, ``dt`` s, ``steps``.
    ``position`` [x, y, z] final, world ENU, m. ``rpy`` [roll, pitch, yaw] final, rad, yaw
    unwrapped. ``initial_position`` m. ``displacement`` [dx, dy, dz] m, ``distance`` m
    (straight line), ``path_length`` m (along the path), ``mean_speed`` m/s
    (path_length / duration), ``net_speed`` m/s (distance / duration). ``yaw_change`` rad,
    ``depth`` final m (positive down), ``depth_range`` [min, max] m. ``body_velocity`` and
    ``body_angular_velocity`` final, body frame. ``mean_body_velocity`` over the last
    quarter of the run. ``wall_time`` s. Closed loop, per controller (null when absent):
    ``depth_error`` m, ``heading_error`` rad (mean |error| over the last gait cycle),
    ``depth_mean_error`` m (mean depth - target, positive too deep), ``heading_mean_error``
    rad (mean yaw - target, positive counter-clockwise of it) over the last gait cycle,
    ``depth_settling_time``, ``heading_settling_time`` s, ``depth_overshoot`` m,
    ``heading_overshoot`` rad; and ``settling_time`` s (the later of the active loops, null
    if any never settles) and ``overshoot`` (largest overshoot of the active loops as a
    fraction of its step).
    """
    s = result.scenario
    tr = result.trajectory
    duration = float(tr.t[-1] - tr.t[0])
    length = path_length(tr.position)
    disp = tr.position[-1] - tr.position[0]
    tail = tr.t >= tr.t[-1] - 0.25 * duration
    out = {
        "scenario": s.source,
        "model": s.model,
        "duration": duration,
        "dt": result.dt,
        "steps": result.steps,
        "position": tr.position[-1].tolist(),
        "rpy": tr.rpy[-1].tolist(),
        "initial_position": tr.position[0].tolist(),
        "displacement": disp.tolist(),
        "distance": float(np.linalg.norm(disp)),
        "path_length": length,
        "mean_speed": length / duration if duration > 0 else 0.0,
        "net_speed": float(np.linalg.norm(disp)) / duration if duration > 0 else 0.0,
        "yaw_change": float(tr.rpy[-1, 2] - tr.rpy[0, 2]),
        "depth": float(tr.depth[-1]),
        "depth_range": [float(np.min(tr.depth)), float(np.max(tr.depth))],
        "body_velocity": tr.velocity[-1].tolist(),
        "body_angular_velocity": tr.angular_velocity[-1].tolist(),
        "mean_body_velocity": tr.velocity[tail].mean(axis=0).tolist(),
        "wall_time": result.wall_time,
    }
    out.update(closed_loop_summary(result))
    return _clean(out)


def closed_loop_summary(result):
    """Closed-loop keys of :func:`summarize` (all None for an open-loop run)."""
    s = result.scenario
    tr = result.trajectory
    keys = ("depth_error", "heading_error", "depth_mean_error", "heading_mean_error",
            "depth_settling_time", "heading_settling_time", "depth_overshoot",
            "heading_overshoot", "settling_time", "overshoot")
    out = dict.fromkeys(keys)
    if not s.closed_loop:
        return out
    period = result.loop.period
    settle, fractions = [], []
    if s.depth is not None:
        m = settling_metrics(tr.t, tr.depth, np.full(len(tr.t), s.depth.setpoint), 0.0,
                             period, DEPTH_TOLERANCE)
        out.update(depth_error=m["error"], depth_mean_error=m["mean_error"],
                   depth_settling_time=m["settling_time"], depth_overshoot=m["overshoot"])
        settle.append(m["settling_time"])
        fractions.append(m["overshoot_fraction"])
    if s.heading is not None:
        target = s.heading.target(tr.t)
        m = settling_metrics(tr.t, tr.rpy[:, 2], _unwrap_target(target, tr.rpy[:, 2]),
                             s.heading.last_change, period, HEADING_TOLERANCE)
        out.update(heading_error=m["error"], heading_mean_error=m["mean_error"],
                   heading_settling_time=m["settling_time"], heading_overshoot=m["overshoot"])
        settle.append(m["settling_time"])
        fractions.append(m["overshoot_fraction"])
    out["settling_time"] = None if any(x is None for x in settle) else max(settle)
    fractions = [f for f in fractions if f is not None]
    out["overshoot"] = max(fractions) if fractions else None
    return out


def _unwrap_target(target, yaw):
    """Shift each heading target by whole turns to the branch nearest the unwrapped yaw."""
    return target + 2 * np.pi * np.round((yaw - target) / (2 * np.pi))


def _clean(obj):
    """Replace NaN/inf by None and numpy scalars by Python numbers, recursively."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return _finite_or_none(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_csv(trajectory, path, every=1):
    """Write the time series as CSV with a header row.

    Columns: ``t, x, y, z, roll, pitch, yaw`` (s, m world ENU, rad, yaw unwrapped), then
    ``vx, vy, vz, wx, wy, wz`` (body frame, m/s, rad/s), ``cmd_<joint>`` and ``act_<joint>``
    (commanded and actual angles, rad, paper order), then closed-loop columns if any.

    Parameters
    ----------
    trajectory : Trajectory
    path : str or path-like or file object
    every : int
        Keep every ``every``-th row (the last row is always kept).
    """
    header, table = trajectory.columns()
    index = np.arange(0, len(table), max(1, int(every)))
    if index[-1] != len(table) - 1:
        index = np.append(index, len(table) - 1)
    np.savetxt(path, table[index], delimiter=",", header=",".join(header), comments="",
               fmt="%.10g")


def format_summary(summary):
    """Human-readable lines of a summary."""
    lines = [
        f"scenario   {summary['scenario']} (model {summary['model']}, "
        f"{summary['duration']:g} s, dt {summary['dt']:.3g} s, {summary['steps']} steps, "
        f"{summary['wall_time']:.2f} s wall)",
        "position   x {:.4f}  y {:.4f}  z {:.4f} m (world ENU)".format(*summary["position"]),
        "attitude   roll {:.4f}  pitch {:.4f}  yaw {:.4f} rad (yaw unwrapped)".format(
            *summary["rpy"]),
        f"path       {summary['path_length']:.4f} m, mean speed {summary['mean_speed']:.4f} "
        f"m/s, net {summary['net_speed']:.4f} m/s, yaw change {summary['yaw_change']:.4f} rad",
    ]
    for name, unit in (("depth", "m"), ("heading", "rad")):
        if summary.get(f"{name}_error") is not None:
            settle = summary[f"{name}_settling_time"]
            settle = "never" if settle is None else f"{settle:.2f} s"
            lines.append(f"{name:<10} error {summary[f'{name}_error']:.4f} {unit} (last cycle; "
                         f"mean {summary[f'{name}_mean_error']:+.4f}), "
                         f"settling {settle}, overshoot {summary[f'{name}_overshoot']:.4f} "
                         f"{unit}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Subcommand
# --------------------------------------------------------------------------------------------


def register(subparsers):
    """Add the ``run`` subcommand to the ``fish`` command's subparsers."""
    parser = subparsers.add_parser(
        "run", help="run a scenario in-process (no ROS) and summarise it",
        description="Integrate SCENARIO.yaml with the fish_sim core and print a summary. "
                    "Exit status 2 when the scenario is invalid.")
    parser.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as one JSON object (the last stdout line)")
    parser.add_argument("--csv", metavar="FILE", help="write the time series to FILE")
    parser.add_argument("--csv-every", metavar="N", type=int, default=1,
                        help="keep every N-th integration step in the CSV (default 1)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="override the scenario's duration, s")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a scenario key before validation, e.g. "
                             "--set initial.position=[0,0,-2] (repeatable)")
    parser.add_argument("--check", action="store_true",
                        help="only validate the scenario, do not run it")
    parser.add_argument("--ros", action="store_true",
                        help="run through the real ROS 2 graph (one process per node), "
                             "recorded to MCAP; the summary is computed from the recording")
    parser.add_argument("--run-dir", metavar="DIR",
                        help="with --ros: folder for the recording, node logs and ROS_HOME "
                             "(default: a new temporary folder)")
    parser.add_argument("--bag", metavar="FILE", help="with --ros: keep the MCAP recording")
    parser.add_argument("--plot", metavar="FILE",
                        help="write the mission figure (depth, heading, joints) as PNG")
    parser.add_argument("--backend", choices=BACKENDS, default="numpy",
                        help="integrator of an open-loop run: numpy (default) or jax "
                             "(compiled: seconds to compile, then several times faster)")
    parser.add_argument("--rate", type=float, default=1.0, metavar="X",
                        help="with --ros: simulated seconds per wall second (default 1)")
    parser.set_defaults(handler=run_command)
    return parser


def run_command(args):
    """Handle ``fish run``; return the exit status."""
    overrides = list(args.overrides)
    if args.duration is not None:
        overrides.append(f"duration={args.duration!r}")
    if args.csv_every < 1:
        raise ScenarioError([("--csv-every", f"must be >= 1, got {args.csv_every}")],
                            "fish run")
    scenario = load_scenario(args.scenario, overrides=overrides)
    if args.check:
        print(f"{scenario.source}: ok")
        return 0
    if args.backend != "numpy" and (args.ros or scenario.closed_loop):
        raise ScenarioError([("--backend", "the compiled backend runs open-loop scenarios "
                              "in-process only")], "fish run")
    if args.bag and not args.ros:
        raise ScenarioError([("--bag", "only a run with --ros is recorded")], "fish run")
    if args.ros:
        from fish_bringup.graph_run import run_command_through_graph

        status, summary, trajectory = run_command_through_graph(scenario, args)
        if status:
            return status
    else:
        try:
            result = run_scenario(scenario, backend=args.backend)
        except FloatingPointError as error:
            print(f"fish run: {scenario.source}: {error}", file=sys.stderr)
            return 1
        summary = summarize(result)
        trajectory = result.trajectory
    if args.plot:
        from fish_bringup.plots import plot_trajectory

        plot_trajectory(trajectory, args.plot, title=Path(scenario.source).name)
    if args.csv:
        write_csv(trajectory, args.csv, every=args.csv_every)
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(format_summary(summary))
    sys.stdout.flush()
    return 0
