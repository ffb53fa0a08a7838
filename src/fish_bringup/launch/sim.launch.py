"""Bring up the whole simulated robot (``ros2 launch fish_bringup sim.launch.py``).

Simulator, both drivers on their ``sim`` transports, gait generator, heading and depth
controllers and the MCAP recorder, each its own process, parameters from the packages'
``config/*.yaml``; which nodes and the sim-time rule come from
:mod:`fish_bringup.graph_description`, as for ``fish run --ros``. ``use_sim_time:=true``
runs the graph in lockstep on the simulator's ``/clock``, unpaced unless
``real_time_factor`` is given. ``live:=true`` also starts the live view (Foxglove's
WebSocket protocol on ``live_port``, 8765 by default).
"""

import os
import time

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from fish_bringup.graph_description import (
    CONFIG_FILES,
    NODES,
    OPTIONAL_NODES,
    sim_time_parameters,
)


def _config(name: str) -> str:
    package, file_name = CONFIG_FILES[name]
    return os.path.join(get_package_share_directory(package), "config", file_name)


def _command_rate() -> float:
    """Return the gait generator's servo command rate, Hz, from its parameter file."""
    with open(_config("gait_generator")) as stream:
        return float(yaml.safe_load(stream)["gait_generator"]["ros__parameters"]["rate"])


def _nodes(context: LaunchContext) -> list[Node]:
    sim_time = LaunchConfiguration("use_sim_time").perform(context).lower() == "true"
    lockstep = LaunchConfiguration("lockstep").perform(context).lower() == "true"
    bag = LaunchConfiguration("bag").perform(context) or os.path.join(
        "runs", time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()), "run.mcap")
    live = LaunchConfiguration("live").perform(context).lower() == "true"
    names = list(NODES) + (["live_view"] if live else [])
    overrides = {name: {} for name in names}
    if live:
        overrides["live_view"]["port"] = int(LaunchConfiguration("live_port").perform(context))
    overrides["recorder"]["output"] = bag
    for name in ("hmr3300_driver", "pdcr4010_driver"):
        overrides[name]["transport"] = "sim"
    if sim_time:
        clocked = sim_time_parameters(names, _command_rate(), lockstep)
        for name, values in clocked.items():
            overrides[name].update(values)
        rate = LaunchConfiguration("real_time_factor").perform(context)
        overrides["simulator"]["real_time_factor"] = float(rate or (0.0 if lockstep else 1.0))
    nodes = [
        Node(
            package=package,
            executable=executable,
            parameters=[_config(name), overrides[name]],
            output="screen",
        )
        for name, (package, executable) in NODES.items()
    ]
    if live:
        package, executable = OPTIONAL_NODES["live_view"]
        nodes.append(Node(package=package, executable=executable,
                          parameters=[overrides["live_view"]], output="screen"))
    return nodes


def generate_launch_description() -> LaunchDescription:
    """Return every node of the simulated robot."""
    return LaunchDescription([
        DeclareLaunchArgument(
            "use_sim_time", default_value="false",
            description="true: the simulator owns /clock and every node runs on it"),
        DeclareLaunchArgument(
            "lockstep", default_value="true",
            description="with use_sim_time: every node in the loop waits for its inputs by "
                        "stamp, so runs are exact and repeatable (false: the simulator "
                        "free-runs)"),
        DeclareLaunchArgument(
            "real_time_factor", default_value="",
            description="with use_sim_time: simulated s per wall s (default: unpaced in "
                        "lockstep, 1 otherwise)"),
        DeclareLaunchArgument(
            "bag", default_value="",
            description="MCAP recording to write (default: runs/<UTC time>/run.mcap)"),
        DeclareLaunchArgument(
            "live", default_value="false",
            description="true: also start the live view, the graph and the robot's 3-D "
                        "scene served to Foxglove over WebSocket"),
        DeclareLaunchArgument(
            "live_port", default_value="8765",
            description="with live: the live view's WebSocket port"),
        OpaqueFunction(function=_nodes),
    ])
