"""The nodes' parameters of a scenario's graph run, and the files the nodes read.

:func:`node_parameters` maps a validated scenario onto every node's ROS parameters (the
simulator's model and initial state, the drivers' sensors, the gait generator's gait and
joint program, the controllers' gains, the sim-time and lockstep rules, hardware in the
loop); the launch files use it too. Importing it loads nothing of ROS.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from fish_bringup.graph.description import (
    HIL_NODE,
    servo_limits,
    sim_time_parameters,
)
from fish_bringup.headless.closed_loop import initial_command
from fish_bringup.scenario import Scenario, ScenarioError
from fish_bringup.scenario.model import COMPASS_NOISE
from fish_control.core.gaits import DEFAULT_CYCLE_FREQUENCY
from fish_control.core.joint_program import JointProgram
from fish_graph.joints import JOINT_NAMES
from fish_sim.core import (
    default_vehicle_path,
    load_vehicle,
    vehicle_tree,
)


def node_parameters(
    scenario: Scenario,
    bag: Path,
    real_time_factor: float,
    sim_time: bool = True,
    lockstep: bool | None = None,
    vehicle_file: Path | None = None,
    servo_driver: bool = False,
) -> dict[str, dict[str, Any]]:
    """Return the ROS parameters of every node of a scenario's graph.

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        A validated scenario: a ``gait`` and its controllers, a ``joints:`` program, or
        both (see :func:`gait_parameters`); on the simplified model the simulator applies
        its ``thrust``.
    bag : pathlib.Path
        Recording to write.
    real_time_factor : float
        Simulated seconds per wall second; 0 runs a lockstep graph unpaced.
    sim_time : bool
        The simulator owns ``/clock`` and every node runs on it; otherwise everything runs
        on ROS (wall) time at 1x.
    lockstep : bool, optional
        Lockstep simulated time (the default with ``sim_time``): one tick per servo
        command period, every node in the loop waiting for its inputs by stamp (see
        ``fish_control/CONTROL.md``, "Time in lockstep").
    vehicle_file : pathlib.Path, optional
        The vehicle file the nodes read: by default the scenario's; a scenario with
        ``vehicle_overrides`` runs from the file :func:`write_vehicle_file` wrote for it.
    servo_driver : bool
        Hardware in the loop: the servo driver between the gait generator and the
        simulator, on the emulated Maestro with the vehicle's servo limits (lockstep only;
        :data:`~fish_bringup.graph.description.HIL_REMAPS`).

    Returns
    -------
    dict
        ``{node_name: {parameter: value}}`` for the nodes that run.

    Raises
    ------
    ScenarioError
        The scenario asks for what the graph cannot do; or ``servo_driver`` without
        lockstep.
    """
    lockstep = bool(sim_time) if lockstep is None else bool(lockstep) and bool(sim_time)
    if servo_driver and not lockstep:
        raise ScenarioError(
            [
                (
                    "servo_driver",
                    "the servo driver runs in the loop in lockstep "
                    "simulated time only (no --no-lockstep)",
                )
            ],
            scenario.source,
        )
    _refuse_what_the_drivers_cannot_emulate(scenario)
    sensors = scenario.sensors
    vehicle = str(scenario.vehicle if vehicle_file is None else vehicle_file)
    params = {
        "recorder": {"output": str(bag), "run_metadata": run_metadata(scenario, vehicle)},
        "simulator": _simulator_parameters(scenario, vehicle, real_time_factor, lockstep),
        "hmr3300_driver": {
            "transport": "sim",
            "rate": float(sensors.compass_rate),
            "seed": int(sensors.seed),
        },
        "pdcr4010_driver": {
            "transport": "sim",
            "rate": float(sensors.pressure_rate),
            "seed": int(sensors.seed) + 1,
            "noise_std": float(sensors.pressure_noise),
        },
        "gait_generator": gait_parameters(scenario),
        **_controller_parameters(scenario),
    }
    if servo_driver:
        params[HIL_NODE] = servo_limits(load_vehicle(vehicle))
    if scenario.navigation is not None:
        params.update(navigation_parameters(scenario))
        # REP-105: the estimator, not the truth, owns map -> odom -> base_link on /tf.
        params["simulator"]["publish_odom_tf"] = False
    if sim_time:
        clocked = sim_time_parameters(list(params), sensors.command_rate, lockstep)
        for name, values in clocked.items():
            params[name].update(values)
    return params


def navigation_parameters(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Return the USBL driver's, the estimator's and the path follower's parameters.

    The headless loop's (:class:`fish_bringup.headless.closed_loop.NavigationInTheLoop`):
    the emulated system's physics and seed (``sensors.seed + 2``), the filter's start (the
    scenario's initial x, y) and noise, and the waypoints as the path follower's mission.
    """
    nav = scenario.navigation
    assert nav is not None
    fixes, est = nav.fixes, nav.estimator
    east, north, head_depth = fixes.transceiver
    return {
        "usbl_driver": {
            "transport": "sim",
            "rate": float(fixes.rate),
            "seed": int(scenario.sensors.seed) + 2,
            "transceiver_x": float(east),
            "transceiver_y": float(north),
            "transceiver_depth": float(head_depth),
            "sound_speed": float(fixes.sound_speed),
            "processing_delay": float(fixes.processing_delay),
            "range_noise": float(fixes.range_noise),
            "angle_noise": float(fixes.angle_noise),
            "outlier_probability": float(fixes.outlier_probability),
            "outlier_max": float(fixes.outlier_max),
            "dropout_probability": float(fixes.dropout_probability),
        },
        "estimator": {
            "cruise_speed": float(est.cruise_speed),
            "initial_position": [float(v) for v in scenario.initial.position[:2]],
            "initial_position_std": float(est.initial_position_std),
            "initial_speed_std": float(est.initial_speed_std),
            "yaw_std_deg": float(est.yaw_std_deg),
            "speed_noise": float(est.speed_noise),
            "current_noise": float(est.current_noise),
            "speed_bias_noise": float(est.speed_bias_noise),
            "drift_std": float(est.drift_std),
            "drift_time": float(est.drift_time),
            "fix_gate": float(est.fix_gate),
            "publish_tf": True,
        },
        "path_follower": {
            "lookahead": float(nav.lookahead),
            "mission_waypoints": [float(v) for point in nav.waypoints for v in point],
            "mission_acceptance_radius": float(nav.acceptance_radius),
        },
    }


def _refuse_what_the_drivers_cannot_emulate(scenario: Scenario) -> None:
    """Raise ScenarioError for sensors the graph's drivers cannot be told to emulate."""
    sensors = scenario.sensors
    if sensors.model != "emulated":
        raise ScenarioError(
            [
                (
                    "sensors.model",
                    "the ROS graph's drivers emulate the devices "
                    "(`emulated`); `ideal` sensors exist only in-process",
                )
            ],
            scenario.source,
        )
    if sensors.compass_noise != COMPASS_NOISE:
        raise ScenarioError(
            [
                (
                    "sensors.compass_noise",
                    f"the hmr3300 driver emulates the "
                    f"datasheet's {COMPASS_NOISE:g} deg; other values run "
                    "in-process only",
                )
            ],
            scenario.source,
        )
    if not 0 <= sensors.seed < 2**31 - 1:
        raise ScenarioError(
            [("sensors.seed", "the drivers take seeds in [0, 2**31 - 2]")], scenario.source
        )


def _simulator_parameters(
    scenario: Scenario, vehicle: str, real_time_factor: float, lockstep: bool
) -> dict[str, Any]:
    """Return the simulator's parameters: model, vehicle, initial state, forces, timing."""
    initial = scenario.initial
    simulator = {
        "model": scenario.model,
        "vehicle": vehicle,
        "real_time_factor": float(real_time_factor),
        "start_paused": True,
        "initial_position": [float(v) for v in initial.position],
        "initial_rpy": [float(v) for v in initial.rpy],
        "initial_velocity": [float(v) for v in initial.velocity],
        "initial_angular_velocity": [float(v) for v in initial.angular_velocity],
        # The servos start where the headless run starts them: the first command.
        "initial_joints": [
            float(v)
            for v in (
                initial.joints
                if initial.joints is not None
                else initial_command(scenario)
                if scenario.gait is not None
                else scenario.joint_command(0.0)
            )
        ],
        "lift": scenario.forces.lift,
        "drag": scenario.forces.drag,
        "buoyancy": scenario.forces.buoyancy,
        "gravity": scenario.forces.gravity,
        "added_mass": scenario.forces.added_mass,
        "publish_clock": False,
        "lockstep": False,
    }
    if scenario.thrust is not None:
        simulator["thrust"] = [
            float(scenario.thrust.magnitude),
            *(float(v) for v in scenario.thrust.direction),
        ]
    if lockstep:
        simulator["end_time"] = float(scenario.duration)
    if scenario.dt is not None:
        simulator["step"] = float(scenario.dt)
    return simulator


def _controller_parameters(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Return the parameters of the controllers the scenario configures, by node."""
    params: dict[str, dict[str, Any]] = {}
    if scenario.depth is not None:
        d = scenario.depth
        params["depth_controller"] = {
            "setpoint": float(d.setpoint),
            "kp": float(d.kp),
            "ki": float(d.ki),
            "kd": float(d.kd),
            "fin_limit": float(d.fin_limit),
            "integral_limit": float(d.integral_limit),
        }
        if d.output_sign is not None:
            params["depth_controller"]["output_sign"] = float(d.output_sign)
    if scenario.heading is not None:
        h = scenario.heading
        params["heading_controller"] = {
            "setpoint": float(h.target(0.0)),
            "kp": float(h.kp),
            "ki": float(h.ki),
            "kd": float(h.kd),
            "output_limit": float(h.output_limit),
        }
        if h.output_sign is not None:
            params["heading_controller"]["output_sign"] = float(h.output_sign)
        if len(h.setpoint) > 1:
            # Applied by the node at the ticks' stamps, as the headless loop does.
            params["heading_controller"]["setpoint_schedule"] = [
                float(v) for point in h.setpoint for v in point
            ]
            params["heading_controller"]["setpoint_interpolation"] = h.interpolation
    return params


def run_metadata(scenario: Scenario, vehicle_file: str) -> list[str]:
    """Return the recording's account of its origin, ``key=value`` (``fish_run`` metadata).

    The vehicle file as the scenario names it (``default``: the installed one), its
    ``vehicle_overrides`` and the sha256 of the bytes of ``vehicle_file``, the file the
    nodes read (two bags of one vehicle have the same, on any machine), the scenario file,
    the sha256 of the validated scenario (every key, overrides included), the model and what
    drove the joints: the gait, or the ``joints:`` program. ``fish fit`` reads them and
    warns when its bags came from different vehicles.
    """
    vehicle = default_vehicle_path() if vehicle_file == "default" else Path(vehicle_file)
    described = scenario.to_dict()
    drive = (
        {"gait": described["gait"]}
        if described.get("gait") is not None
        else {"joints": described.get("joints")}
    )
    entries = {
        "vehicle": str(scenario.vehicle),
        "vehicle_overrides": json.dumps(scenario.vehicle_overrides, sort_keys=True),
        "vehicle_sha256": hashlib.sha256(vehicle.read_bytes()).hexdigest(),
        "scenario": str(scenario.source),
        "scenario_sha256": hashlib.sha256(
            json.dumps(described, sort_keys=True).encode()
        ).hexdigest(),
        "model": scenario.model,
        "drive": json.dumps(drive, sort_keys=True),
    }
    return [f"{key}={value}" for key, value in entries.items()]


def write_vehicle_file(scenario: Scenario, path: Path) -> Path:
    """Write the scenario's vehicle file with its ``vehicle_overrides`` set; return ``path``."""
    tree = vehicle_tree(scenario.vehicle, scenario.vehicle_overrides)
    path.write_text(
        "# The vehicle of this run: "
        + str(scenario.vehicle)
        + " with "
        + json.dumps(scenario.vehicle_overrides, sort_keys=True)
        + "\n"
        + yaml.safe_dump(tree, sort_keys=False)
    )
    return path


def gait_parameters(scenario: Scenario) -> dict[str, Any]:
    """Return the gait generator's parameters that play a scenario's servo command.

    The scenario's ``gait`` (name, ``amplitudes`` rad, ``frequency`` rad/s; None keeps the
    node's default), or without one the ``neutral`` gait on a 1 s cycle; the scenario's
    ``joints:`` inputs, if any, as the node's joint program (``joint_bias``,
    ``joint_terms_<joint>``), added to the gait's command as the headless closed loop adds
    them (validation leaves inputs only on joints no gait or controller drives); the
    servo command rate ``sensors.command_rate``, Hz.

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        A validated scenario.
    """
    gait = scenario.gait
    values = {
        "gait": gait.name if gait is not None else "neutral",
        "rate": float(scenario.sensors.command_rate),
    }
    if gait is None:
        values["frequency"] = DEFAULT_CYCLE_FREQUENCY
    else:
        if gait.amplitudes is not None:
            values["amplitudes"] = [float(a) for a in gait.amplitudes]
        if gait.frequency is not None:
            values["frequency"] = float(gait.frequency)
    inputs = [scenario.joints[name] for name in JOINT_NAMES]
    program = JointProgram(
        tuple(joint.bias for joint in inputs), tuple(joint.terms for joint in inputs)
    )
    if not program.is_zero:
        values.update(program.parameters())
    return values


def write_parameter_file(params: dict[str, dict[str, Any]], path: Path) -> None:
    """Write ``params`` as a ROS 2 parameter YAML file (``node: {ros__parameters: ...}``)."""
    path.write_text(
        yaml.safe_dump(
            {node: {"ros__parameters": values} for node, values in params.items()}, sort_keys=False
        )
    )
