"""PDCR4010 pressure driver node (skeleton: lifecycle and parameters only)."""

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from fish_graph import run_node
from fish_graph.params import declare


class Pdcr4010Driver(LifecycleNode):
    """Lifecycle node for the PDCR4010 bridge; the transports arrive with issue 4."""

    def __init__(self):
        super().__init__("pdcr4010_driver")
        declare(self, "transport", "sim", "Byte source: serial or sim", read_only=True)
        declare(self, "port", "/dev/ttyUSB1", "Serial device path", read_only=True)
        declare(self, "baud", 115200, "Serial baud rate of the ADC bridge", (1200, 921600))
        declare(self, "frame_id", "pressure_link", "frame_id of the published messages")
        declare(self, "full_scale", 2.0, "Transducer full scale, atm", (0.1, 100.0))
        declare(self, "water_density", 1000.0, "Water density, kg/m^3", (900.0, 1100.0))
        declare(self, "autostart", True, "Configure and activate on start", read_only=True)
        if self.get_parameter("autostart").value:
            self.trigger_configure()
            self.trigger_activate()

    def on_configure(self, state):
        """Open the transport (skeleton: nothing to open yet)."""
        return TransitionCallbackReturn.SUCCESS


def main(args=None):
    """Run the PDCR4010 driver until SIGINT or SIGTERM."""
    return run_node(Pdcr4010Driver, args)
