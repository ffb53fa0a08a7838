"""Read MCAP recordings, complete or cut short, without rclpy."""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

_log = logging.getLogger(__name__)


class BagTruncatedError(RuntimeError):
    """The recording ends inside a record: it was not closed (crash, kill, full disk)."""


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes
    ----------
    topic : str
    type_name : str
        For example ``sensor_msgs/msg/Imu``.
    message : object or None
        The decoded message (attribute access like the ROS type), or None when not decoded.
    data : bytes
        The serialized CDR bytes as recorded.
    log_time_ns : int
        Receive time on the recorder's clock, ns.
    publish_time_ns : int
        Publisher's send time, ns.
    """

    topic: str
    type_name: str
    message: Any
    data: bytes
    log_time_ns: int
    publish_time_ns: int


def _records(path: Path, state: dict[str, str | None]) -> Iterator[McapRecord]:
    """Yield the records of one file in order, stopping cleanly where it was cut short."""
    with open(path, "rb") as stream:
        try:
            yield from StreamReader(stream, record_size_limit=1 << 30).records
        except (McapError, EOFError, struct.error, ValueError) as error:
            # Everything before the incomplete record has been yielded.
            state["truncated"] = f"{path}: {type(error).__name__}: {error}"


def _paths(path: str | PathLike[str]) -> list[Path]:
    """Return the files of a recording: one file, or the split files of a folder."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"), key=lambda p: (len(p.name), p.name))
        if not files:
            raise FileNotFoundError(f"no .mcap files in {path}")
        return files
    if not path.is_file():
        raise FileNotFoundError(f"no recording at {path}")
    return [path]


def read_messages(path: str | PathLike[str], topics: Iterable[str] | None = None,
                  decode: bool = True, strict: bool = False) -> Iterator[BagMessage]:
    """Yield the messages of a recording in file order.

    Parameters
    ----------
    path : str or pathlib.Path
        An ``.mcap`` file, or a folder of split files.
    topics : iterable of str, optional
        Only these topics; all when None.
    decode : bool
        Decode CDR into message objects (``mcap_ros2``) using the schemas in the file.
    strict : bool
        Raise :class:`BagTruncatedError` at the end of a file that was not closed; otherwise
        log a warning and keep what was readable.

    Yields
    ------
    BagMessage
    """
    wanted = None if topics is None else set(topics)
    factory = DecoderFactory()
    for file in _paths(path):
        state = {"truncated": None}
        schemas, channels, decoders = {}, {}, {}
        for record in _records(file, state):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                if wanted is not None and channel.topic not in wanted:
                    continue
                schema = schemas[channel.schema_id]
                message = None
                if decode:
                    decoder = decoders.get(channel.id)
                    if decoder is None:
                        decoder = factory.decoder_for(channel.message_encoding, schema)
                        decoders[channel.id] = decoder
                    message = decoder(record.data)
                yield BagMessage(
                    channel.topic,
                    schema.name,
                    message,
                    record.data,
                    record.log_time,
                    record.publish_time,
                )
        if state["truncated"]:
            if strict:
                raise BagTruncatedError(state["truncated"])
            _log.warning("recording cut short, read up to the last complete chunk: %s",
                         state["truncated"])


@dataclass
class TopicInfo:
    """Per-topic summary of a recording."""

    type_name: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0

    @property
    def rate(self) -> float:
        """Mean message rate, Hz (0 with fewer than two messages)."""
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass
class BagInfo:
    """Summary of a recording: topics, counts, rates, time span, completeness."""

    files: list[str]
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    truncated: bool = False
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Time from the first to the last message, s."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    @property
    def message_count(self) -> int:
        """Messages in the recording, all topics."""
        return sum(t.count for t in self.topics.values())


def bag_info(path: str | PathLike[str]) -> BagInfo:
    """Summarise a recording without decoding its messages.

    Parameters
    ----------
    path : str or pathlib.Path
        An ``.mcap`` file, or a folder of split files.

    Returns
    -------
    BagInfo
    """
    files = _paths(path)
    info = BagInfo(files=[str(f) for f in files])
    start, end = None, None
    for file in files:
        state = {"truncated": None}
        schemas, channels = {}, {}
        for record in _records(file, state):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = record
                info.topics.setdefault(record.topic, TopicInfo(schemas[record.schema_id]))
            elif isinstance(record, Message):
                topic = info.topics[channels[record.channel_id].topic]
                if topic.count == 0:
                    topic.first_ns = record.log_time
                topic.count += 1
                topic.last_ns = max(topic.last_ns, record.log_time)
                start = record.log_time if start is None else min(start, record.log_time)
                end = record.log_time if end is None else max(end, record.log_time)
            elif isinstance(record, Metadata):
                info.metadata[record.name] = dict(record.metadata)
        info.truncated = info.truncated or bool(state["truncated"])
    info.start_ns, info.end_ns = start or 0, end or 0
    return info
