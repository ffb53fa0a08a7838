"""Live view node: the graph and a 3-D scene of the robot, served to Foxglove over WebSocket.

Open Foxglove, "Open connection", ``ws://localhost:8765`` (the ``port`` parameter), and load
``share/fish_bringup/foxglove/fish_layout.json`` for the 3-D panel and the plots.

Every topic of the graph becomes a channel carrying the CDR bytes as published, with the
``ros2msg`` schema the recorder writes (:func:`fish_bringup.bag.message_definition`); they are
never deserialised; a transient-local topic's last message (the URDF on
``/robot_description``, ``/tf_static``) is kept and sent to each client that subscribes
later, as ROS gives it to a late subscriber. From the truth (``/sim/odom`` and
``/joint_states``, paired by stamp) and the depth controller's setpoint the node adds the
scene channels of :mod:`fish_bringup.foxglove.scene`, ROS messages too (``tf2_msgs/msg/TFMessage``,
``visualization_msgs/msg/MarkerArray``), served the same way. A client that cannot keep up
loses its oldest messages (counted, logged when it leaves, and on ``/diagnostics``); the
node, the other clients and the graph never wait for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message

from fish_bringup.bag import message_definition
from fish_bringup.foxglove.scene import SCENE_QOS, SCENE_TYPES, TRUTH_TOPICS, SceneFeed
from fish_bringup.foxglove.server import ClientStats, FoxgloveServer
from fish_bringup.nodes.topic_taps import TopicTaps, matching_qos, message_class
from fish_graph import topics
from fish_graph.events import StackEvents
from fish_graph.node_main import ReleasedOnStop, run_node
from fish_graph.params import declare
from fish_sim.core import load_vehicle
from fish_sim.core.frames import BASE_FRAME, MAP_FRAME, ODOM_FRAME


class LiveView(ReleasedOnStop, StackEvents, Node):
    """Serve every topic and the robot's scene to Foxglove clients."""

    def __init__(self) -> None:
        super().__init__("live_view")
        host, port, queue, send_buffer = self._declare_server()
        vehicle = declare(
            self, "vehicle", "default", "Vehicle YAML of the scene, or 'default'", read_only=True
        )
        self._scene_on = declare(
            self, "scene", True, "Serve the robot's 3-D scene channels", read_only=True
        )
        self._excluded = set(
            declare(self, "exclude", [""], "Topics never served", read_only=True)
        ) - {""}
        # The simulator's REP-105 frames (fish_sim.core.frames).
        world = declare(
            self,
            "world_frame",
            MAP_FRAME,
            "REP-105 world-fixed ENU frame id of the scene (map)",
            read_only=True,
        )
        odom = declare(self, "odom_frame", ODOM_FRAME, "REP-105 odometry frame id", read_only=True)
        body = declare(self, "body_frame", BASE_FRAME, "Body frame id", read_only=True)

        self._feed = SceneFeed(load_vehicle(vehicle), world, odom, body)
        self._channels = {}  # topic -> channel id
        self._server = FoxgloveServer(
            host, port, "fish live_view", queue, send_buffer * 1024 or None, self._on_client
        )
        self._server.start()
        if self._scene_on:
            for topic, type_name in SCENE_TYPES.items():
                self._add_topic(topic, type_name, [SCENE_QOS])
        self._taps = TopicTaps(
            self, lambda t: t not in self._excluded, self._add_topic, self._on_message
        )
        # Decoded for the scene: topic -> message class.
        self._truth_types = (
            {t: message_class(n) for t, n in TRUTH_TOPICS.items()} if self._scene_on else {}
        )
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._taps.start()
        self.create_timer(
            1.0, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(
            f"serving Foxglove's WebSocket protocol on ws://{host}:{self._server.port}"
        )

    def _declare_server(self) -> tuple[str, int, int, int]:
        """Declare the address, port and per-client queue and send buffer (KiB) served with."""
        host = declare(
            self,
            "host",
            "127.0.0.1",
            "Address to serve on (127.0.0.1: this machine only)",
            read_only=True,
        )
        port = declare(
            self,
            "port",
            8765,
            "WebSocket port of the Foxglove protocol",
            (0, 65535),
            read_only=True,
        )
        queue = declare(
            self,
            "client_queue",
            1000,
            "Messages queued per client; beyond, its oldest are dropped",
            (1, 1_000_000),
            read_only=True,
        )
        send_buffer = declare(
            self,
            "send_buffer",
            256,
            "Kernel send buffer per client, KiB; 0: the kernel's default",
            (0, 65536),
            read_only=True,
        )
        return host, port, queue, send_buffer

    def _on_client(self, event: str, stats: ClientStats) -> None:
        if event == "joined":
            self.get_logger().info(f"client {stats.address} joined")
        elif event == "dropping":
            self.get_logger().warning(
                f"client {stats.address} is not keeping up: its oldest messages are dropped"
            )
        elif event == "bad_request":
            self.get_logger().warning(
                f"client {stats.address}: refused a request "
                f"({stats.bad_requests} so far): {stats.last_error}"
            )
        elif event == "send_error":
            self.get_logger().error(
                f"client {stats.address}: a message could not be sent "
                f"({stats.send_errors} so far): {stats.last_error}"
            )
        else:
            self.get_logger().info(
                f"client {stats.address} left: {stats.sent} messages sent, {stats.dropped} dropped"
            )

    def _add_topic(self, topic: str, type_name: str, offered: list) -> None:
        # A topic every publisher keeps for late joiners (robot_description, /tf_static)
        # keeps its last message for clients that subscribe later.
        latched = matching_qos(offered).durability == DurabilityPolicy.TRANSIENT_LOCAL
        self._channels[topic] = self._server.add_channel(
            topic, "cdr", type_name, "ros2msg", message_definition(type_name).encode(), latched
        )

    def _on_message(self, topic: str, data: bytes, info: Any) -> None:
        stamp = self.get_clock().now().nanoseconds
        self._server.send(self._channels[topic], stamp, bytes(data))
        if topic in self._truth_types:
            # A copy is decoded for the scene; what is served stays the publisher's bytes.
            message = deserialize_message(data, self._truth_types[topic])
            for scene_topic, stamp_ns, payload in self._feed.feed(topic, message):
                self._server.send(self._channels[scene_topic], stamp_ns, payload)

    def _publish_diagnostics(self) -> None:
        clients = self._server.clients()
        level = (
            DiagnosticStatus.WARN
            if self._server.dropped or self._server.send_errors
            else DiagnosticStatus.OK
        )
        status = DiagnosticStatus(
            level=level,
            name="live_view: clients",
            hardware_id="fish_bringup",
            message=f"{len(clients)} clients, {self._server.dropped} messages dropped",
        )
        status.values = [
            KeyValue(key=k, value=str(v))
            for k, v in {
                "port": self._server.port,
                "clients": len(clients),
                "channels": len(self._channels),
                "sent": self._server.sent,
                "dropped": self._server.dropped,
                "bad_requests": self._server.bad_requests,
                "send_errors": self._server.send_errors,
            }.items()
        ]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)

    def release(self) -> None:
        """Close the clients' connections and the server."""
        self._server.stop()


def main(args: Sequence[str] | None = None) -> int:
    """Run the live view until SIGINT or SIGTERM."""
    return run_node(LiveView, args)
