"""Live view node: the graph and a 3-D scene of the robot, served to Foxglove over WebSocket.

Open Foxglove, "Open connection", ``ws://localhost:8765`` (the ``port`` parameter), and load
``share/fish_bringup/foxglove/fish_layout.json`` for the 3-D panel and the plots.

Every topic of the graph becomes a channel carrying the CDR bytes as published, with the
``ros2msg`` schema the recorder writes (:func:`fish_bringup.bag.message_definition`); they are
never deserialised. From the truth (``/sim/odom`` and ``/joint_states``, paired by stamp) and
the depth controller's setpoint the node adds the scene channels of
:mod:`fish_bringup.scene`. A client that cannot keep up loses its oldest messages (counted,
logged when it leaves, and on ``/diagnostics``); the node, the other clients and the graph
never wait for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from fish_bringup.bag import message_definition
from fish_bringup.foxglove_server import ClientStats, FoxgloveServer
from fish_bringup.scene import SCENE_ENCODING, SCENE_SCHEMAS, RobotScene, TruthPairer, scene_schema
from fish_bringup.topic_taps import TopicTaps
from fish_graph import topics
from fish_graph.events import StackEvents
from fish_graph.joints import JOINT_NAMES
from fish_graph.node_main import run_node
from fish_graph.params import declare
from fish_msgs.msg import ControllerState
from fish_sim.core import load_vehicle

ODOM, JOINTS = f"/{topics.SIM_ODOM}", f"/{topics.JOINT_STATES}"
DEPTH_STATE = f"/{topics.DEPTH_STATE}"


def _stamp_ns(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class LiveView(StackEvents, Node):
    """Serve every topic and the robot's scene to Foxglove clients."""

    def __init__(self) -> None:
        super().__init__("live_view")
        host = declare(self, "host", "127.0.0.1",
                       "Address to serve on (127.0.0.1: this machine only)", read_only=True)
        port = declare(self, "port", 8765, "WebSocket port of the Foxglove protocol",
                       (0, 65535), read_only=True)
        queue = declare(self, "client_queue", 1000,
                        "Messages queued per client; beyond, its oldest are dropped",
                        (1, 1_000_000), read_only=True)
        send_buffer = declare(self, "send_buffer", 256,
                              "Kernel send buffer per client, KiB; 0: the kernel's default",
                              (0, 65536), read_only=True)
        vehicle = declare(self, "vehicle", "default", "Vehicle YAML of the scene, or 'default'",
                          read_only=True)
        self._scene_on = declare(self, "scene", True, "Serve the robot's 3-D scene channels",
                                 read_only=True)
        self._excluded = set(declare(self, "exclude", [""], "Topics never served",
                                     read_only=True)) - {""}
        discovery_period = declare(self, "discovery_period", 0.2,
                                   "Look for new topics this often, s", (0.01, 60.0),
                                   read_only=True)
        take_period = declare(self, "take_period", 0.02,
                              "Take the queued messages this often, s", (0.001, 10.0),
                              read_only=True)
        world = declare(self, "world_frame", "world", "ENU world frame id", read_only=True)
        body = declare(self, "body_frame", "base_link", "Body frame id", read_only=True)

        self._scene = RobotScene(load_vehicle(vehicle), world, body)
        self._pairer = TruthPairer()
        self._depth_target = None
        self._channels = {}  # topic -> channel id
        self._server = FoxgloveServer(host, port, "fish live_view", queue,
                                      send_buffer * 1024 or None, self._on_client)
        self._server.start()
        if self._scene_on:
            for topic in SCENE_SCHEMAS:
                name, data = scene_schema(topic)
                self._channels[topic] = self._server.add_channel(
                    topic, SCENE_ENCODING, name, SCENE_ENCODING, data)
        self._taps = TopicTaps(self, lambda t: t not in self._excluded, self._add_topic,
                               self._on_message)
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._taps.discover()
        self.create_timer(discovery_period, self._taps.discover, clock=steady)
        self.create_timer(take_period, self._taps.take, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"serving Foxglove's WebSocket protocol on ws://{host}:{self._server.port}")

    def _on_client(self, event: str, stats: ClientStats) -> None:
        if event == "joined":
            self.get_logger().info(f"client {stats.address} joined")
        elif event == "dropping":
            self.get_logger().warning(f"client {stats.address} is not keeping up: its oldest "
                                      "messages are dropped")
        else:
            self.get_logger().info(f"client {stats.address} left: {stats.sent} messages sent, "
                                   f"{stats.dropped} dropped")

    def _add_topic(self, topic: str, type_name: str, offered: list) -> None:
        self._channels[topic] = self._server.add_channel(
            topic, "cdr", type_name, "ros2msg", message_definition(type_name).encode())

    def _on_message(self, topic: str, data: bytes, info: Any) -> None:
        stamp = self.get_clock().now().nanoseconds
        self._server.send(self._channels[topic], stamp, bytes(data))
        if not self._scene_on:
            return
        truth = None
        # A copy is decoded for the scene; what is served stays the publisher's bytes.
        if topic == ODOM:
            odom = deserialize_message(data, Odometry)
            p, q = odom.pose.pose.position, odom.pose.pose.orientation
            truth = self._pairer.add_pose(_stamp_ns(odom.header), (p.x, p.y, p.z),
                                          (q.x, q.y, q.z, q.w))
        elif topic == JOINTS:
            joints = deserialize_message(data, JointState)
            by_name = dict(zip(joints.name, joints.position, strict=False))
            if all(name in by_name for name in JOINT_NAMES):
                truth = self._pairer.add_joints(_stamp_ns(joints.header),
                                                [by_name[n] for n in JOINT_NAMES])
        elif topic == DEPTH_STATE:
            self._depth_target = deserialize_message(data, ControllerState).setpoint
        if truth is not None:
            for scene_topic, payload in self._scene.messages(truth, self._depth_target):
                self._server.send(self._channels[scene_topic], truth.stamp_ns, payload)

    def _publish_diagnostics(self) -> None:
        clients = self._server.clients()
        level = DiagnosticStatus.WARN if self._server.dropped else DiagnosticStatus.OK
        status = DiagnosticStatus(
            level=level, name="live_view: clients", hardware_id="fish_bringup",
            message=f"{len(clients)} clients, {self._server.dropped} messages dropped")
        status.values = [KeyValue(key=k, value=str(v)) for k, v in {
            "port": self._server.port, "clients": len(clients), "channels": len(self._channels),
            "sent": self._server.sent, "dropped": self._server.dropped}.items()]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)

    def destroy_node(self) -> None:
        """Close the clients' connections, then destroy the node."""
        self._server.stop()
        return super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """Run the live view until SIGINT or SIGTERM."""
    return run_node(LiveView, args)
