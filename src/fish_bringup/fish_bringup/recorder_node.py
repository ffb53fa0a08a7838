"""MCAP recorder node (skeleton: parameters only)."""

from rclpy.node import Node

from fish_graph import run_node
from fish_graph.params import declare


class Recorder(Node):
    """Declares the recorder's parameters; recording arrives with issue 6."""

    def __init__(self):
        super().__init__("recorder")
        declare(self, "output", "run.mcap", "Path of the MCAP file to write", read_only=True)
        declare(self, "topics", [""], "Topics to record; empty for all", read_only=True)


def main(args=None):
    """Run the recorder until SIGINT or SIGTERM."""
    return run_node(Recorder, args)
