"""The simulated robot's graph, described once for ``fish run --ros`` and the launch files.

Which nodes run, from which executables, and the sim-time rule: with ``use_sim_time`` the
simulator owns ``/clock`` and the graph runs in lockstep, one tick per servo command,
every node in the loop waiting for its inputs by stamp (``fish_control/CONTROL.md``, "Time
in lockstep"). Importing this module loads nothing of ROS.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from fish_graph import topics

# Nodes of the graph: name -> (package, executable), the recorder first so that it sees
# every publisher appear.
NODES = {
    "recorder": ("fish_bringup", "recorder"),
    "simulator": ("fish_sim", "simulator"),
    "hmr3300_driver": ("fish_drivers", "hmr3300_driver"),
    "pdcr4010_driver": ("fish_drivers", "pdcr4010_driver"),
    "gait_generator": ("fish_control", "gait_generator"),
    "heading_controller": ("fish_control", "heading_controller"),
    "depth_controller": ("fish_control", "depth_controller"),
}
# Nodes started on request only (``fish run --ros --live``, ``live:=true``): not in the loop,
# no parameter file of their own (their defaults, and the run's overrides).
OPTIONAL_NODES = {
    "live_view": ("fish_bringup", "live_view"),
}
# The robot's own graph (``hardware.launch.py``): no simulator; both sensor drivers on their
# serial ports, the servo driver in front of the servos, the recorder first as above.
ROBOT_NODES = {
    "recorder": NODES["recorder"],
    "hmr3300_driver": NODES["hmr3300_driver"],
    "pdcr4010_driver": NODES["pdcr4010_driver"],
    "servo_driver": ("fish_drivers", "servo_driver"),
    "gait_generator": NODES["gait_generator"],
    "heading_controller": NODES["heading_controller"],
    "depth_controller": NODES["depth_controller"],
}
# In lockstep the simulator starts paused; this node releases it once the loop is up
# (fish_bringup.nodes.lockstep_release; ``fish run --ros`` releases it itself).
RELEASE = ("fish_bringup", "lockstep_release")
# Navigation: the USBL driver's acoustic fixes (emulated from the truth), the estimator on
# them, the compass and the depth, and the path follower serving ``follow_waypoints`` with
# heading and depth setpoints for the controllers (src/fish_control/CONTROL.md, "Where the
# fish is"). ``sim.launch.py navigation:=true`` starts them beside the loop; a scenario with
# ``navigation:`` (``fish run --ros``) puts them in it, in lockstep.
NAVIGATION_NODES = {
    "usbl_driver": ("fish_drivers", "usbl_driver"),
    "estimator": ("fish_control", "estimator"),
    "path_follower": ("fish_control", "path_follower"),
}
# Every node's executable, by node name.
EXECUTABLES = {**NODES, **OPTIONAL_NODES, **ROBOT_NODES, **NAVIGATION_NODES}
# Hardware in the loop (``fish run --ros --servo-driver``, ``servo_driver:=true``): the servo
# driver between the gait generator and the simulator, on the emulated Maestro, in lockstep.
# The simulator takes the servos' reported angles as its servo command, and the driver's
# read-back leaves the simulator's joint_states (the truth) alone.
HIL_NODE = "servo_driver"
HIL_REMAPS = {
    "simulator": {topics.SERVO_COMMAND: topics.SERVO_REPORTED},
    HIL_NODE: {topics.JOINT_STATES: topics.SERVO_JOINT_STATES},
}
DRIVERS = ("hmr3300_driver", "pdcr4010_driver", "usbl_driver")
# In lockstep each controller waits for the progress of the driver that measures for it.
LOCKSTEP_SOURCES = {"depth_controller": "pdcr4010_driver", "heading_controller": "hmr3300_driver"}
# With navigation in the loop, the controllers also wait for the path follower's setpoints,
# the path follower for the estimator, the estimator for the three drivers.
SETPOINT_SOURCE = "path_follower"
ESTIMATOR_SOURCES = ("hmr3300_driver", "pdcr4010_driver", "usbl_driver")
# The loop's nodes that report lockstep progress, each on ``<node>/lockstep_progress``.
PROGRESS_REPORTERS = (*DRIVERS, *LOCKSTEP_SOURCES, "estimator", SETPOINT_SOURCE)
# In lockstep, what each node of the loop must hear before the first tick (a message sent
# before its subscription is matched is lost to it, and the loop would wait for it), beside
# the progress of the nodes it waits for (loop_inputs).
LOOP_INPUTS = {
    "simulator": (topics.SERVO_COMMAND,),
    "pdcr4010_driver": (topics.SIM_PRESSURE,),
    "hmr3300_driver": (topics.SIM_IMU,),
    "gait_generator": (topics.CLOCK, topics.DEPTH_COMMAND, topics.HEADING_COMMAND),
    "depth_controller": (topics.DEPTH, topics.GAIT_STATE),
    "heading_controller": (topics.IMU, topics.GAIT_STATE),
    HIL_NODE: (topics.SERVO_COMMAND,),
    "usbl_driver": (topics.SIM_ODOM,),
    "estimator": (topics.IMU, topics.DEPTH, topics.ACOUSTIC_FIX),
    "path_follower": (topics.ODOMETRY_FILTERED, topics.GAIT_STATE),
    # Not in the loop, but the run's record starts at tick 0 only if the recorder hears
    # the mission's topics first (a short unpaced run is over in a second).
    "recorder": (topics.SIM_ODOM, topics.SERVO_COMMAND, topics.GAIT_STATE),
}
# What a controller hears from the path follower in a navigation run.
SETPOINT_TOPICS = {
    "heading_controller": topics.HEADING_SETPOINT,
    "depth_controller": topics.DEPTH_SETPOINT,
}


def remaps(name: str, nodes) -> dict[str, str]:
    """Return the topic remappings of node ``name`` in a run of ``nodes`` (``{from: to}``)."""
    return dict(HIL_REMAPS.get(name, {})) if HIL_NODE in nodes else {}


def loop_inputs(nodes: list[str]) -> dict[str, tuple[str, ...]]:
    """Return what each loop node of a run must hear before the first tick, by node.

    :data:`LOOP_INPUTS`, and the ``<node>/lockstep_progress`` of each node it waits for in
    this run: a controller its driver, the gait generator the controllers that run, and the
    recorder every node that reports (it records their progress from the first tick).
    """
    controllers = [name for name in LOCKSTEP_SOURCES if name in nodes]
    navigation = SETPOINT_SOURCE in nodes
    waits_for = {
        name: [LOCKSTEP_SOURCES[name], *([SETPOINT_SOURCE] if navigation else [])]
        for name in controllers
    }
    waits_for["gait_generator"] = controllers
    waits_for["estimator"] = list(ESTIMATOR_SOURCES)
    waits_for[SETPOINT_SOURCE] = ["estimator"]
    waits_for["recorder"] = [name for name in PROGRESS_REPORTERS if name in nodes]
    hears = {
        name: LOOP_INPUTS[name] + ((SETPOINT_TOPICS[name],) if navigation else ())
        for name in controllers
    }
    return {
        name: tuple(
            topics.absolute(remaps(name, nodes).get(t, t))
            for t in hears.get(name, LOOP_INPUTS[name])
        )
        + tuple(
            topics.absolute(topics.lockstep_progress(source)) for source in waits_for.get(name, ())
        )
        for name in nodes
        if name in LOOP_INPUTS
    }


# The packages' parameter files, by node (the launch files start from these).
CONFIG_FILES = {
    "recorder": ("fish_bringup", "recorder.yaml"),
    "simulator": ("fish_sim", "simulator.yaml"),
    "hmr3300_driver": ("fish_drivers", "drivers.yaml"),
    "pdcr4010_driver": ("fish_drivers", "drivers.yaml"),
    "gait_generator": ("fish_control", "control.yaml"),
    "heading_controller": ("fish_control", "control.yaml"),
    "depth_controller": ("fish_control", "control.yaml"),
    "servo_driver": ("fish_drivers", "servo_driver.yaml"),
    "usbl_driver": ("fish_drivers", "usbl_driver.yaml"),
    "estimator": ("fish_control", "navigation.yaml"),
    "path_follower": ("fish_control", "navigation.yaml"),
}
# The robot's serial devices (hardware.launch.py's launch arguments), by driver.
ROBOT_PORTS = {
    "hmr3300_driver": "compass_port",
    "pdcr4010_driver": "pressure_port",
    "servo_driver": "servo_port",
    "usbl_driver": "usbl_port",
}


def robot_parameters(
    vehicle, bag: str, ports: dict[str, str], dry_run: bool, navigation: bool
) -> dict[str, dict[str, Any]]:
    """Return the robot's graph (``hardware.launch.py``): each node's values over its file.

    Parameters
    ----------
    vehicle : fish_sim.core.vehicle.Vehicle
        The servo driver's joint travel and rate limits come from it (:func:`servo_limits`).
    bag : str
        The recording's path (a rosbag2 folder, or one file ending in ``.mcap``).
    ports : dict
        Serial device by launch argument (:data:`ROBOT_PORTS`' values).
    dry_run : bool
        Keep the servos on the Maestro emulator (the sensors stay real).
    navigation : bool
        Also the USBL driver on its port, the estimator owning ``map -> odom -> base_link``
        on ``/tf`` (REP-105) and the path follower serving ``follow_waypoints``.

    Returns
    -------
    dict
        Node name -> parameter overrides, in start order (the recorder first).
    """
    names = [*ROBOT_NODES, *(NAVIGATION_NODES if navigation else ())]
    params: dict[str, dict[str, Any]] = {name: {} for name in names}
    params["recorder"]["output"] = bag
    for name in names:
        if name in ROBOT_PORTS:
            params[name].update(transport="serial", port=ports[ROBOT_PORTS[name]])
    params["servo_driver"].update(servo_limits(vehicle))
    if dry_run:
        params["servo_driver"]["transport"] = "sim"
    if navigation:
        params["estimator"]["publish_tf"] = True
    return params


def servo_limits(vehicle) -> dict[str, list[float]]:
    """Return the servo driver's joint limits from a vehicle, so the two never disagree.

    Parameters
    ----------
    vehicle : fish_sim.core.vehicle.Vehicle
        Its tail servo drives the peduncle and caudal joints, its fin servo both pectoral
        fins.

    Returns
    -------
    dict
        ``travel_deg`` and ``rate_limit_deg_s``, one entry per joint (joint order).
    """
    import math

    servos = (vehicle.tail_servo, vehicle.tail_servo, vehicle.fin_servo, vehicle.fin_servo)
    # Rounded: the file's degrees came to radians and back.
    return {
        "travel_deg": [round(math.degrees(s.travel), 9) for s in servos],
        "rate_limit_deg_s": [round(math.degrees(s.rate_limit), 9) for s in servos],
    }


def sim_time_parameters(
    nodes: list[str], command_rate: float, lockstep: bool = True
) -> dict[str, dict[str, Any]]:
    """Return the parameters that put ``nodes`` on the simulator's clock.

    Parameters
    ----------
    nodes : list of str
        Names (keys of :data:`EXECUTABLES`) of the nodes that run.
    command_rate : float
        The gait generator's servo command rate, Hz: in lockstep the simulator's tick.
    lockstep : bool
        Lockstep simulated time (the default); without it the simulator free-runs.

    Returns
    -------
    dict
        ``{node: {parameter: value}}`` to lay over each node's own parameters.
    """
    params: dict[str, dict[str, Any]] = {name: {} for name in nodes}
    for name in nodes:
        if name != "simulator":
            params[name]["use_sim_time"] = True
    if "simulator" in params:
        params["simulator"].update(publish_clock=True, lockstep=bool(lockstep))
        if lockstep:
            # One tick per servo command: the truth, the command and the clock share a grid.
            params["simulator"]["tick"] = 1.0 / float(command_rate)
            # Tick 0 must not go out before the loop can hear it: released by RELEASE.
            params["simulator"]["start_paused"] = True
    if lockstep:
        _put_in_lockstep(params)
    return params


def _put_in_lockstep(params: dict[str, dict[str, Any]]) -> None:
    """Add the lockstep parameters of the nodes of a run: who waits for whose progress."""
    for name in DRIVERS:
        if name in params:
            params[name]["lockstep"] = True
    controllers = [name for name in LOCKSTEP_SOURCES if name in params]
    for name in controllers:
        params[name].update(lockstep=True, lockstep_source=LOCKSTEP_SOURCES[name])
        if SETPOINT_SOURCE in params:
            params[name]["setpoint_source"] = SETPOINT_SOURCE
    for name in ("estimator", SETPOINT_SOURCE):
        if name in params:
            params[name]["lockstep"] = True
    if "gait_generator" in params:
        params["gait_generator"].update(lockstep=True, lockstep_controllers=controllers)
    if HIL_NODE in params:
        params[HIL_NODE].update(lockstep=True, transport="sim")


#: s of wall time between seeing every endpoint of the loop and releasing the simulator.
DISCOVERY_SETTLE = 1.0
#: s of wall time before an unanswered ~/pause(false) goes again (an answer is lost when the
#: simulator replies before its reply writer has matched the caller; pausing is idempotent).
RELEASE_RESEND = 2.0


def unheard_loop_inputs(node: Any, names: Iterable[str]) -> list[str]:
    """Return ``"<node> on <topic>"`` for each loop input of ``names`` not yet subscribed.

    Parameters
    ----------
    node : rclpy.node.Node
        A node in the graph's namespace (its graph cache is asked): the loop's nodes and
        topics are looked for in that namespace, ``/clock`` at the root, where it always is.
    names : iterable of str
        The nodes of the run (those without loop inputs are skipped).
    """
    namespace = node.get_namespace()
    prefix = namespace.rstrip("/")
    return [
        f"{name} on {topic}"
        for name, inputs in loop_inputs(list(names)).items()
        for topic in (t if t == topics.CLOCK else prefix + t for t in inputs)
        if not any(
            info.node_name == name and info.node_namespace == namespace
            for info in node.get_subscriptions_info_by_topic(topic)
        )
    ]
