"""Gait generator node (skeleton: parameters only)."""

from rclpy.node import Node

from fish_graph import run_node
from fish_graph.params import declare


class GaitGenerator(Node):
    """Declares the gait generator's parameters; gaits arrive with issue 5."""

    def __init__(self):
        super().__init__("gait_generator")
        declare(self, "gait", "forward", "Named gait of the paper's section 5")
        declare(self, "amplitudes", [0.4, 0.4], "Gait amplitudes, rad")
        declare(self, "frequency", 8.0, "Gait frequency, rad/s", (0.1, 50.0))
        declare(self, "rate", 50.0, "Servo command publish rate, Hz", (1.0, 1000.0))


def main(args=None):
    """Run the gait generator until SIGINT or SIGTERM."""
    return run_node(GaitGenerator, args)
