"""Bring up the robot itself (``ros2 launch fish_bringup hardware.launch.py``): no simulator.

The HMR3300 compass and PDCR4010 pressure drivers on their serial ports, the servo driver
on the Pololu Maestro's, the gait generator, the heading and depth controllers and the
recorder, each its own process, on the wall clock (``use_sim_time`` false: a real device
does not wait for simulated time). Parameters come from the packages' ``config/*.yaml``
(:data:`fish_bringup.graph.description.CONFIG_FILES`); the servo driver's joint travel and
rate limits from the vehicle file (``vehicle:=``, the stack's by default), through
:func:`fish_bringup.graph.description.servo_limits`, so the two never disagree.

``navigation:=true`` adds the USBL driver on ``usbl_port``, the estimator and the path
follower: the estimator owns ``map -> odom -> base_link`` on ``/tf`` (REP-105; its
dead-reckoned odometry and the fixes' correction), so with ``robot_state_publisher`` the
whole tree is there, and ``ros2 action send_goal /follow_waypoints`` sends the fish.

``dry_run:=true`` keeps the servos on the Maestro emulator while the sensors are real: the
gait and the controllers run against the robot's own readings and nothing moves.
``params_file:=FILE`` lays a parameter file over every node; ``bag:=PATH`` is the recording
(a rosbag2 folder, or one file if it ends in ``.mcap``).

``robot_state_publisher:=auto`` (the default) also starts the distribution's
``robot_state_publisher`` where it is installed, with the vehicle's URDF
(:func:`fish_sim.urdf.robot_urdf`, joints named as ``joint_states`` names them): the servo
driver's read-back becomes the links' ``/tf`` and the model on ``/robot_description``, for
RViz and Foxglove; ``true`` requires it, ``false`` leaves it out.
"""

import os
import time

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from fish_bringup.graph.description import (
    CONFIG_FILES,
    EXECUTABLES,
    ROBOT_PORTS,
    robot_parameters,
)
from fish_graph.node_main import supervised_by_this_process

_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def _argument(context: LaunchContext, name: str) -> str:
    return LaunchConfiguration(name).perform(context).strip()


def _flag(context: LaunchContext, name: str) -> bool:
    value = _argument(context, name).lower()
    if value not in _TRUE + _FALSE:
        raise ValueError(f"launch argument {name}:={value!r}: expected true or false")
    return value in _TRUE


def _robot_state_publisher(context: LaunchContext) -> bool:
    """Return whether to start robot_state_publisher (``auto``: where it is installed)."""
    wanted = _argument(context, "robot_state_publisher").lower()
    if wanted not in (*_TRUE, *_FALSE, "auto"):
        raise ValueError(
            f"launch argument robot_state_publisher:={wanted!r}: expected true, false or auto"
        )
    if wanted in _FALSE:
        return False
    try:
        get_package_share_directory("robot_state_publisher")
    except PackageNotFoundError:
        if wanted in _TRUE:
            raise ValueError(
                "launch argument robot_state_publisher:=true: the package "
                "robot_state_publisher is not installed"
            ) from None
        return False
    return True


def _nodes(context: LaunchContext) -> list[Node]:
    from fish_sim.core import load_vehicle
    from fish_sim.urdf import robot_urdf

    vehicle = _argument(context, "vehicle") or "default"
    bag = os.path.abspath(
        _argument(context, "bag")
        or os.path.join("runs", time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()), "robot")
    )
    model = load_vehicle(vehicle)
    overrides = robot_parameters(
        model,
        bag,
        {port: _argument(context, port) for port in ROBOT_PORTS.values()},
        dry_run=_flag(context, "dry_run"),
        navigation=_flag(context, "navigation"),
    )
    params_file = _argument(context, "params_file")
    extra = [os.path.abspath(params_file)] if params_file else []
    nodes = []
    for name, values in overrides.items():
        package, executable = EXECUTABLES[name]
        config_package, file_name = CONFIG_FILES[name]
        config = os.path.join(get_package_share_directory(config_package), "config", file_name)
        nodes.append(
            Node(
                package=package,
                executable=executable,
                parameters=[config, values, *extra],
                output="screen",
                additional_env=supervised_by_this_process(),
            )
        )
    if _robot_state_publisher(context):
        # The distribution's node, not the stack's: it stops with ros2 launch.
        nodes.append(
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                parameters=[{"robot_description": robot_urdf(model)}],
                output="screen",
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    """Return every node of the robot's graph."""
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "compass_port", default_value="/dev/ttyUSB0", description="HMR3300 serial device"
            ),
            DeclareLaunchArgument(
                "pressure_port",
                default_value="/dev/ttyUSB1",
                description="PDCR4010 ADC-bridge serial device",
            ),
            DeclareLaunchArgument(
                "servo_port",
                default_value="/dev/ttyACM0",
                description="the Pololu Maestro's command port",
            ),
            DeclareLaunchArgument(
                "usbl_port",
                default_value="/dev/ttyUSB2",
                description="USBL positioning system's output line (navigation:=true)",
            ),
            DeclareLaunchArgument(
                "navigation",
                default_value="false",
                description="true: also the USBL driver, the estimator (map -> odom -> "
                "base_link on /tf) and the path follower (follow_waypoints)",
            ),
            DeclareLaunchArgument(
                "dry_run",
                default_value="false",
                description="true: the servos stay on the Maestro emulator (the sensors are "
                "real, nothing moves)",
            ),
            DeclareLaunchArgument(
                "vehicle",
                default_value="default",
                description="vehicle YAML whose servo limits the servo driver "
                "takes (default: the stack's)",
            ),
            DeclareLaunchArgument(
                "bag",
                default_value="",
                description="recording to write: a rosbag2 folder, or one file if it ends in "
                ".mcap (default: runs/<UTC time>/robot)",
            ),
            DeclareLaunchArgument(
                "params_file", default_value="", description="parameter file laid over every node"
            ),
            DeclareLaunchArgument(
                "robot_state_publisher",
                default_value="auto",
                description="start robot_state_publisher with the vehicle's URDF (the links on "
                "/tf from the servos' joint_states): true, false, or auto (where "
                "it is installed)",
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
