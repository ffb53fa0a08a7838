"""Recorder node: records topics of the graph, as received, to a rosbag2 folder (MCAP)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from fish_bringup.bag import RUN_METADATA, BagWriter
from fish_bringup.nodes.topic_taps import TopicTaps, message_class
from fish_graph.node_main import ReleasedOnStop, run_node
from fish_graph.params import declare


class Recorder(ReleasedOnStop, Node):
    """Subscribe to the recorded topics as they appear and write every message to MCAP.

    The subscription of each topic takes the publishers' offered QoS into account (best
    effort if any publisher is best effort, transient local only if all are), so that every
    publisher matches (:class:`fish_bringup.nodes.topic_taps.TopicTaps`). Messages are taken as
    serialized bytes and written unchanged. With ``scene`` the robot's 3-D scene
    (:mod:`fish_bringup.foxglove.scene`: ``tf2_msgs/msg/TFMessage`` and
    ``visualization_msgs/msg/MarkerArray``) is written beside them, so that Foxglove draws
    the fish from the file itself; off by default, since the scene is made from the
    recorded truth and ``fish bag scene`` adds it to any recording later.

    The executor never wakes for a recorded message: every ``take_period`` a timer takes all
    that are queued (1,000 per topic). rclpy costs about 1 ms of CPU per executor wake
    here, so waking once per message made the recorder the graph's second-largest CPU user;
    a message's log time is therefore when it was taken, within ``take_period`` of arrival
    (its publish time is the publisher's own stamp).
    """

    def __init__(self) -> None:
        super().__init__("recorder")
        self._released = False
        self._output = declare(
            self,
            "output",
            "run",
            "rosbag2 folder to write (metadata.yaml and <name>_0.mcap, as "
            "ros2 bag record -s mcap writes it), or one file if it ends in "
            ".mcap",
            read_only=True,
        )
        overwrite = declare(
            self,
            "overwrite",
            False,
            "Replace an existing output; otherwise refuse to start",
            read_only=True,
        )
        topics = declare(self, "topics", [""], "Topics to record; empty for all", read_only=True)
        self._wanted = {t for t in topics if t}
        self._excluded = set(
            declare(self, "exclude", [""], "Topics never recorded", read_only=True)
        ) - {""}
        self._bag, flush_period = self._open_bag(overwrite)
        origin = declare(
            self,
            "run_metadata",
            [""],
            "key=value entries written at the start as the bag's 'fish_run' "
            "metadata (the vehicle file and its sha256, the scenario, the gait)",
            read_only=True,
        )
        entries = dict(entry.partition("=")[::2] for entry in origin if entry)
        if entries:
            self._bag.add_metadata(RUN_METADATA, entries)
        self.received = 0
        self._scene = None
        self._declare_scene()
        self._taps = TopicTaps(self, self._records, self._add_topic, self._write)
        self._taps.start()
        # Housekeeping runs on the steady clock: with use_sim_time a paused /clock must not
        # stop flushing. Message log times still come from the node clock.
        self.create_timer(
            flush_period, self._bag.flush, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(f"recording to {self._output}")

    def _open_bag(self, overwrite: bool) -> tuple[BagWriter, float]:
        """Declare the chunking, splitting and flushing; return the open bag and flush period."""
        chunk_kib = declare(
            self, "chunk_size", 256, "MCAP chunk size, KiB", (4, 65536), read_only=True
        )
        compression = declare(self, "compression", "zstd", "zstd, lz4 or none", read_only=True)
        split_mib = declare(
            self,
            "split_size",
            0.0,
            "Split files at this size, MiB; 0 off",
            (0.0, 1e6),
            read_only=True,
        )
        split_s = declare(
            self,
            "split_duration",
            0.0,
            "Split files after this long, s; 0 off",
            (0.0, 1e6),
            read_only=True,
        )
        flush_period = declare(
            self,
            "flush_period",
            1.0,
            "Write the chunk in progress this often, s (bounds crash loss)",
            (0.05, 3600.0),
            read_only=True,
        )
        bag = BagWriter(
            self._output,
            chunk_size=chunk_kib * 1024,
            compression=compression,
            split_size=int(split_mib * 1024 * 1024) or None,
            split_duration=split_s or None,
            overwrite=overwrite,
        )
        return bag, flush_period

    def _declare_scene(self) -> None:
        """Declare whether the robot's 3-D scene is written and its vehicle; set it up if so."""
        if declare(
            self,
            "scene",
            False,
            "Also write the robot's 3-D scene for Foxglove, made from the truth: "
            "/scene/frames (tf2_msgs/msg/TFMessage) and /scene/robot "
            "(visualization_msgs/msg/MarkerArray)",
            read_only=True,
        ):
            vehicle = declare(
                self,
                "vehicle",
                "default",
                "Vehicle YAML of the scene, or 'default'",
                read_only=True,
            )
            # Only with the scene: the dynamics core takes seconds to load, and the recorder
            # starts first in every graph.
            from fish_bringup.foxglove.scene import SCENE_QOS, SCENE_TYPES, TRUTH_TOPICS, SceneFeed
            from fish_sim.core import load_vehicle

            self._scene = SceneFeed(load_vehicle(vehicle))
            self._truth_types = {t: message_class(n) for t, n in TRUTH_TOPICS.items()}
            for topic, type_name in SCENE_TYPES.items():
                self._bag.add_topic(topic, type_name, [SCENE_QOS])

    def _records(self, topic: str) -> bool:
        if topic in self._excluded:
            return False
        return not self._wanted or topic in self._wanted

    def _add_topic(self, topic: str, type_name: str, offered: list) -> None:
        self._bag.add_topic(topic, type_name, offered)
        self.get_logger().info(f"recording {topic} [{type_name}]")

    def _write(self, topic: str, data: bytes, info: Any) -> None:
        self.received += 1
        log_time = self.get_clock().now().nanoseconds
        self._bag.write(
            topic,
            data,
            log_time,
            info.get("source_timestamp") if isinstance(info, dict) else None,
        )
        if self._scene is not None and topic in self._truth_types:
            # A copy is decoded for the scene; the recorded bytes are the publisher's.
            message = deserialize_message(data, self._truth_types[topic])
            for scene_topic, stamp_ns, payload in self._scene.feed(topic, message):
                self._bag.write(scene_topic, payload, log_time, stamp_ns)

    def release(self) -> None:
        """Take what is still queued and finalise the recording (once)."""
        if self._released:
            return
        self._released = True
        self._taps.take()
        counts = dict(self._bag.counts)
        self._bag.close({"received": self.received, "written": sum(counts.values())})
        # The context is usually shut down by now (SIGINT), so rosout is gone: print.
        lost = (
            f", {self._bag.dropped} more after the write error not recorded"
            if self._bag.failure is not None
            else ""
        )
        print(
            f"[recorder] recorded {sum(counts.values())} of {self.received} received messages "
            f"on {len(counts)} topics to {', '.join(str(p) for p in self._bag.paths)}{lost}",
            file=sys.stderr,
        )


def main(args: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT or SIGTERM, then finalise the MCAP file."""
    return run_node(Recorder, args)
