"""Launch both sensor drivers on real serial ports (``ros2 launch fish_drivers ...``).

Arguments ``compass_port`` and ``pressure_port`` name the devices; ``transport:=sim`` runs the
drivers against the simulator's truth topics instead.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the HMR3300 and PDCR4010 driver nodes."""
    config = os.path.join(get_package_share_directory("fish_drivers"), "config", "drivers.yaml")
    transport = LaunchConfiguration("transport")
    return LaunchDescription(
        [
            DeclareLaunchArgument("transport", default_value="serial"),
            DeclareLaunchArgument("compass_port", default_value="/dev/ttyUSB0"),
            DeclareLaunchArgument("pressure_port", default_value="/dev/ttyUSB1"),
            Node(
                package="fish_drivers",
                executable="hmr3300_driver",
                parameters=[
                    config,
                    {"transport": transport, "port": LaunchConfiguration("compass_port")},
                ],
                output="screen",
            ),
            Node(
                package="fish_drivers",
                executable="pdcr4010_driver",
                parameters=[
                    config,
                    {"transport": transport, "port": LaunchConfiguration("pressure_port")},
                ],
                output="screen",
            ),
        ]
    )
