"""Depth controller node (skeleton: parameters only)."""

from rclpy.node import Node

from fish_graph import run_node
from fish_graph.params import declare


class DepthController(Node):
    """Declares the depth loop's parameters (paper section 6.2); control arrives in issue 5."""

    def __init__(self):
        super().__init__("depth_controller")
        declare(self, "setpoint", 0.38, "Depth setpoint, m below the surface", (0.0, 20.0))
        declare(self, "kp", 78.7, "Proportional gain, deg fin per m error", (0.0, 1000.0))
        declare(self, "ki", 7.87, "Integral gain, deg fin per m s", (0.0, 1000.0))
        declare(self, "kd", 7.87, "Derivative gain, deg fin per m/s", (0.0, 1000.0))
        declare(self, "fin_limit", 40.0, "Pectoral fin angle limit, deg", (0.0, 90.0))
        declare(self, "integral_limit", 0.15, "Clamp of the error integral, m s", (0.0, 10.0))


def main(args=None):
    """Run the depth controller until SIGINT or SIGTERM."""
    return run_node(DepthController, args)
