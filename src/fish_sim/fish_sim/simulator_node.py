"""Simulator node: integrates the fish_sim core and publishes truth topics (skeleton)."""

from rclpy.node import Node

from fish_graph import run_node
from fish_graph.params import declare


class Simulator(Node):
    """Declares the simulator's parameters; integration arrives with the simulator issue."""

    def __init__(self):
        super().__init__("simulator")
        declare(self, "model", "full", "Model: full, simplified, planar", read_only=True)
        declare(self, "vehicle", "default", "Vehicle YAML path, or 'default'", read_only=True)
        declare(self, "step_rate", 500.0, "Integration rate, Hz", (10.0, 10000.0))
        declare(self, "real_time_factor", 1.0, "Simulated s per wall s on sim time", (0.01, 100.0))
        declare(self, "imu_rate", 50.0, "Truth IMU publish rate, Hz", (1.0, 1000.0))
        declare(self, "pressure_rate", 50.0, "Truth pressure publish rate, Hz", (1.0, 1000.0))
        declare(self, "odom_rate", 50.0, "Ground-truth odometry publish rate, Hz", (1.0, 1000.0))
        declare(self, "initial_position", [0.0, 0.0, 0.0], "Initial position, world ENU, m")
        declare(self, "initial_rpy", [0.0, 0.0, 0.0], "Initial roll, pitch, yaw (ZYX), rad")


def main(args=None):
    """Run the simulator node until SIGINT or SIGTERM."""
    return run_node(Simulator, args)
