"""HMR3300 compass driver node (skeleton: lifecycle and parameters only)."""

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from fish_graph import run_node
from fish_graph.params import declare


class Hmr3300Driver(LifecycleNode):
    """Lifecycle node for the HMR3300; the serial and sim transports arrive with issue 4."""

    def __init__(self):
        super().__init__("hmr3300_driver")
        declare(self, "transport", "sim", "Byte source: serial or sim", read_only=True)
        declare(self, "port", "/dev/ttyUSB0", "Serial device path", read_only=True)
        declare(self, "baud", 19200, "Serial baud rate, default 19200", (1200, 115200))
        declare(self, "frame_id", "base_link", "frame_id of the published messages")
        declare(self, "field_order", "heading,pitch,roll", "Order of the heading-mode fields")
        declare(self, "declination", 0.0, "Magnetic declination, rad, east positive", (-3.2, 3.2))
        declare(self, "autostart", True, "Configure and activate on start", read_only=True)
        if self.get_parameter("autostart").value:
            self.trigger_configure()
            self.trigger_activate()

    def on_configure(self, state):
        """Open the transport (skeleton: nothing to open yet)."""
        return TransitionCallbackReturn.SUCCESS


def main(args=None):
    """Run the HMR3300 driver until SIGINT or SIGTERM."""
    return run_node(Hmr3300Driver, args)
