"""A server of Foxglove's WebSocket protocol (``foxglove.websocket.v1``) that never blocks.

The protocol, as far as a viewer of live topics needs it: on connection the server sends
``serverInfo`` and ``advertise`` (every channel: topic, message encoding, schema name, schema
text or, for binary schemas, base64, schema encoding); a client sends ``subscribe`` with its
own subscription ids and ``unsubscribe``; each message goes to each subscriber as a binary
frame ``0x01 | subscription id (u32 LE) | log time ns (u64 LE) | payload``. Channels added
later are advertised to the clients already connected.

The server runs an asyncio loop on a thread of its own. :meth:`FoxgloveServer.send` only
appends to each subscribed client's bounded queue: a client that cannot keep up loses its
oldest messages (counted per client and in total) and never holds up the caller, the other
clients or the ROS graph behind it.
"""

from __future__ import annotations

import asyncio
import base64
import json
import logging
import socket
import struct
import threading
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import websockets
from websockets.asyncio.server import ServerConnection, serve

SUBPROTOCOL = "foxglove.websocket.v1"
_MESSAGE_DATA = 0x01
_HEADER = struct.Struct("<BIQ")
# Schema encodings whose schema is text; any other (protobuf) is sent base64.
_TEXT_SCHEMAS = {"ros2msg", "ros2idl", "jsonschema", "ros1msg", "omgidl"}


@dataclass
class ClientStats:
    """What one client was sent and what it lost."""

    address: str
    sent: int = 0
    dropped: int = 0


@dataclass
class _Client:
    connection: ServerConnection
    stats: ClientStats
    queue_size: int
    subscriptions: dict = field(default_factory=dict)  # channel id -> subscription id
    queue: deque = field(default_factory=deque)  # (subscription id, log time, payload)
    wake: asyncio.Event = field(default_factory=asyncio.Event)


class FoxgloveServer:
    """Serve channels to Foxglove clients over WebSocket.

    Parameters
    ----------
    host : str
        Address to listen on (``127.0.0.1``: this machine only).
    port : int
        TCP port; 0 picks a free one (see :attr:`port`).
    name : str
        Server name shown by the client.
    queue_size : int
        Messages queued per client; beyond it the oldest is dropped.
    send_buffer : int, optional
        Kernel send buffer of each connection, bytes; by default the kernel's, which grows
        to megabytes, so a stalled client would hold seconds of data before it lost any.
    on_client : callable, optional
        ``on_client(event, stats)`` with ``"joined"``, ``"dropping"`` (its first message
        lost) or ``"left"``, called on the server's thread.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, name: str = "fish",
                 queue_size: int = 1000, send_buffer: int | None = None,
                 on_client: Callable[[str, ClientStats], None] | None = None) -> None:
        if queue_size < 1:
            raise ValueError("queue_size must be at least 1")
        self._host, self._requested_port, self._name = host, port, name
        self._queue_size = queue_size
        self._send_buffer = send_buffer
        self._on_client = on_client or (lambda event, stats: None)
        self._channels: dict[int, dict] = {}
        self._clients: list[_Client] = []
        self._lock = threading.Lock()  # channels and clients: the caller's thread vs the loop
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._stopped: asyncio.Event | None = None
        self.port = None
        self.sent = 0
        self.dropped = 0
        self._session = uuid.uuid4().hex

    # ------------------------------------------------------------ caller's side
    def start(self, timeout: float = 10.0) -> None:
        """Start listening; return once the port is open.

        Raises
        ------
        OSError
            When the port cannot be bound (in use, or not allowed).
        """
        ready = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:
            self._loop = asyncio.new_event_loop()
            try:
                self._loop.run_until_complete(self._serve(ready))
            except BaseException as error:  # reported to start() below
                failure.append(error)
                ready.set()
            finally:
                self._loop.close()

        self._thread = threading.Thread(target=run, name="foxglove-server", daemon=True)
        self._thread.start()
        if not ready.wait(timeout):
            raise OSError(f"the WebSocket server did not start within {timeout} s")
        if failure:
            raise failure[0]

    def add_channel(self, topic: str, encoding: str, schema_name: str,
                    schema_encoding: str, schema: bytes) -> int:
        """Add a channel, advertise it to every client and return its id.

        Parameters
        ----------
        topic : str
        encoding : str
            Message encoding: ``cdr`` for ROS 2, ``protobuf`` for the scene.
        schema_name : str
            ``sensor_msgs/msg/Imu``, ``foxglove.SceneUpdate`` ...
        schema_encoding : str
            ``ros2msg``, ``protobuf`` ...
        schema : bytes
            The schema: text for the text encodings, a ``FileDescriptorSet`` for protobuf.
        """
        text = (schema.decode() if schema_encoding in _TEXT_SCHEMAS
                else base64.b64encode(schema).decode())
        with self._lock:
            channel_id = len(self._channels) + 1
            channel = {"id": channel_id, "topic": topic, "encoding": encoding,
                       "schemaName": schema_name, "schema": text,
                       "schemaEncoding": schema_encoding}
            self._channels[channel_id] = channel
            clients = list(self._clients)
        if clients and self._loop is not None and not self._loop.is_closed():
            for client in clients:
                asyncio.run_coroutine_threadsafe(
                    self._send_text(client, {"op": "advertise", "channels": [channel]}),
                    self._loop)
        return channel_id

    def send(self, channel_id: int, log_time_ns: int, payload: bytes) -> None:
        """Queue a message for every client subscribed to the channel; never blocks."""
        with self._lock:
            for client in self._clients:
                subscription = client.subscriptions.get(channel_id)
                if subscription is None:
                    continue
                if len(client.queue) >= client.queue_size:
                    client.queue.popleft()
                    client.stats.dropped += 1
                    self.dropped += 1
                    if client.stats.dropped == 1:
                        self._call_soon(self._on_client, "dropping", client.stats)
                client.queue.append((subscription, log_time_ns, payload))
                if not client.wake.is_set():
                    self._call_soon(client.wake.set)

    def clients(self) -> list[ClientStats]:
        """Return the counts of the clients connected now."""
        with self._lock:
            return [client.stats for client in self._clients]

    def stop(self) -> None:
        """Close every connection and stop the server's thread."""
        if self._loop is not None and self._stopped is not None and self._loop.is_running():
            self._call_soon(self._stopped.set)
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _call_soon(self, callback: Callable, *args) -> None:
        try:
            self._loop.call_soon_threadsafe(callback, *args)
        except RuntimeError:
            pass  # the loop has closed: the server is stopping

    # ------------------------------------------------------------ server's thread
    async def _serve(self, ready: threading.Event) -> None:
        self._stopped = asyncio.Event()
        # The library's own per-connection logs would repeat what on_client reports.
        logger = logging.getLogger("fish_bringup.foxglove_server")
        logger.addHandler(logging.NullHandler())
        logger.propagate = False
        async with serve(self._handle, self._host, self._requested_port,
                         subprotocols=[SUBPROTOCOL], compression=None,
                         logger=logger) as server:
            self.port = server.sockets[0].getsockname()[1]
            ready.set()
            await self._stopped.wait()

    async def _send_text(self, client: _Client, message: dict) -> None:
        try:
            await client.connection.send(json.dumps(message))
        except websockets.ConnectionClosed:
            pass

    async def _handle(self, connection: ServerConnection) -> None:
        host, port = connection.remote_address[:2]
        client = _Client(connection, ClientStats(f"{host}:{port}"), self._queue_size)
        if self._send_buffer:
            sock = connection.transport.get_extra_info("socket")
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self._send_buffer)
        await connection.send(json.dumps({
            "op": "serverInfo", "name": self._name, "capabilities": [],
            "supportedEncodings": [], "metadata": {}, "sessionId": self._session}))
        with self._lock:
            channels = list(self._channels.values())
            self._clients.append(client)
        await connection.send(json.dumps({"op": "advertise", "channels": channels}))
        self._on_client("joined", client.stats)
        writer = asyncio.create_task(self._write(client))
        try:
            async for text in connection:
                self._on_request(client, text)
        except websockets.ConnectionClosed:
            pass
        finally:
            writer.cancel()
            with self._lock:
                self._clients.remove(client)
            self._on_client("left", client.stats)

    def _on_request(self, client: _Client, text: str | bytes) -> None:
        try:
            request = json.loads(text)
            op = request["op"]
            if op == "subscribe":
                with self._lock:
                    for item in request["subscriptions"]:
                        if int(item["channelId"]) in self._channels:
                            client.subscriptions[int(item["channelId"])] = int(item["id"])
            elif op == "unsubscribe":
                ended = {int(i) for i in request["subscriptionIds"]}
                with self._lock:
                    client.subscriptions = {c: s for c, s in client.subscriptions.items()
                                            if s not in ended}
        except (ValueError, KeyError, TypeError) as error:
            asyncio.ensure_future(self._send_text(client, {
                "op": "status", "level": 2, "message": f"bad request: {error}"}))

    async def _write(self, client: _Client) -> None:
        """Send the client's queue as fast as it takes it (a slow client waits here alone)."""
        while True:
            await client.wake.wait()
            client.wake.clear()
            while True:
                with self._lock:
                    if not client.queue:
                        break
                    subscription, log_time, payload = client.queue.popleft()
                try:
                    await client.connection.send(
                        _HEADER.pack(_MESSAGE_DATA, subscription, log_time) + payload)
                except websockets.ConnectionClosed:
                    return
                client.stats.sent += 1
                with self._lock:
                    self.sent += 1
