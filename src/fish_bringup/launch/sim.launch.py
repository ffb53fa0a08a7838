"""Bring up the whole simulated robot (``ros2 launch fish_bringup sim.launch.py``).

Simulator, both drivers on their ``sim`` transports, gait generator, heading and depth
controllers and the MCAP recorder, each its own process, parameters from the packages'
``config/*.yaml``. ``use_sim_time:=true`` runs every node on the simulator's ``/clock``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _config(package: str, name: str) -> str:
    return os.path.join(get_package_share_directory(package), "config", name)


def generate_launch_description() -> LaunchDescription:
    """Return every node of the simulated robot."""
    sim_time = {"use_sim_time": LaunchConfiguration("use_sim_time")}
    nodes = [
        ("fish_sim", "simulator", _config("fish_sim", "simulator.yaml"), {}),
        ("fish_drivers", "hmr3300_driver", _config("fish_drivers", "drivers.yaml"),
         {"transport": "sim"}),
        ("fish_drivers", "pdcr4010_driver", _config("fish_drivers", "drivers.yaml"),
         {"transport": "sim"}),
        ("fish_control", "gait_generator", _config("fish_control", "control.yaml"), {}),
        ("fish_control", "heading_controller", _config("fish_control", "control.yaml"), {}),
        ("fish_control", "depth_controller", _config("fish_control", "control.yaml"), {}),
        ("fish_bringup", "recorder", _config("fish_bringup", "recorder.yaml"),
         {"output": LaunchConfiguration("bag")}),
    ]
    return LaunchDescription(
        [
            DeclareLaunchArgument("use_sim_time", default_value="false"),
            DeclareLaunchArgument("bag", default_value="run.mcap"),
        ]
        + [
            Node(
                package=package,
                executable=executable,
                parameters=[config, sim_time, overrides],
                output="screen",
            )
            for package, executable, config, overrides in nodes
        ]
    )
