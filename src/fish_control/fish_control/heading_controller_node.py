"""Heading controller node (skeleton: parameters only)."""

from rclpy.node import Node

from fish_graph import run_node
from fish_graph.params import declare


class HeadingController(Node):
    """Declares the heading loop's parameters (paper section 6.2); control arrives in issue 5."""

    def __init__(self):
        super().__init__("heading_controller")
        declare(self, "setpoint", 0.0, "Heading setpoint, ENU yaw, rad", (-3.2, 3.2))
        declare(self, "kp", 0.32, "Proportional gain, deg bias per deg error", (0.0, 10.0))
        declare(self, "ki", 0.0, "Integral gain, deg bias per deg s", (0.0, 10.0))
        declare(self, "kd", 0.08, "Derivative gain, deg bias per deg/s", (0.0, 10.0))


def main(args=None):
    """Run the heading controller until SIGINT or SIGTERM."""
    return run_node(HeadingController, args)
