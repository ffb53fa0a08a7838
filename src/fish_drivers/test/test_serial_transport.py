"""SerialTransport on real pseudo-terminals, without ROS: reads, writes, loss, backoff."""

import os
import threading
import time

import pytest

from fish_drivers.core.pdcr4010 import PDCR4010Framer
from fish_drivers.core.pdcr4010_emulator import PDCR4010Emulator
from fish_drivers.pty_device import PtyDevice
from fish_drivers.transports import SerialTransport, TransportError

pytest.importorskip("serial")


class Inbox:
    """Collects what a transport delivers; stands in for the node's executor."""

    def __init__(self):
        self.wake = threading.Event()
        self.chunks = []
        self.reconnects = []

    def notify(self):
        self.wake.set()

    def drain(self, transport):
        transport.drain(lambda data, stamp: self.chunks.append((data, stamp)),
                        self.reconnects.append)

    def data(self):
        return b"".join(d for d, _ in self.chunks)

    def wait_for(self, transport, predicate, timeout=5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.wake.wait(0.05)
            self.wake.clear()
            self.drain(transport)
            if predicate():
                return True
        return predicate()


def _transport(port, inbox, **kwargs):
    kwargs.setdefault("reconnect_min_delay", 0.05)
    kwargs.setdefault("reconnect_max_delay", 0.2)
    return SerialTransport(str(port), 115200, clock=time.monotonic, notify=inbox.notify,
                           **kwargs)


@pytest.fixture
def bridge(tmp_path):
    with PtyDevice(lambda t: PDCR4010Emulator(start_time=t, noise_std_counts=0.0),
                   tmp_path / "bridge") as device:
        device.plug()
        yield device


def test_missing_port_raises_a_clear_error(tmp_path):
    port = tmp_path / "no_such_tty"
    transport = _transport(port, Inbox())
    with pytest.raises(TransportError, match=r"cannot open serial port .*no_such_tty.*115200"):
        transport.open()
    assert not transport.connected
    transport.close()  # harmless after a failed open


def test_reads_stamped_chunks_and_writes_commands(bridge):
    inbox = Inbox()
    transport = _transport(bridge.link, inbox)
    t_open = time.monotonic()
    transport.open()
    try:
        assert transport.connected
        framer = PDCR4010Framer()
        assert inbox.wait_for(transport, lambda: inbox.data().count(b"\n") >= 10)
        records = [r for d, s in inbox.chunks for r in framer.feed(d, s)]
        assert len(records) >= 9
        assert all(r.depth_m == pytest.approx(0.0, abs=0.02) for r in records)
        stamps = [s for _, s in inbox.chunks]
        assert stamps == sorted(stamps) and stamps[0] >= t_open
        assert framer.counters.rejected == 0
        assert transport.write(b"hello\r\n")
        deadline = time.monotonic() + 2.0
        while bytes(bridge.received) != b"hello\r\n" and time.monotonic() < deadline:
            time.sleep(0.01)
        assert bytes(bridge.received) == b"hello\r\n"
        assert transport.bytes_written == 7
    finally:
        transport.close()
    assert not transport.connected


def test_unplug_and_replug_reconnects_and_marks_the_stream(bridge):
    inbox = Inbox()
    transport = _transport(bridge.link, inbox)
    transport.open()
    try:
        assert inbox.wait_for(transport, lambda: b"\n" in inbox.data())
        bridge.unplug()
        assert inbox.wait_for(transport, lambda: transport.disconnects == 1, 3.0)
        assert not transport.connected and transport.read_errors == 1
        time.sleep(0.3)  # a few failed reopen attempts on the dangling link
        assert transport.failed_attempts >= 1 and transport.reconnects == 0
        before = len(inbox.chunks)
        bridge.plug()
        assert inbox.wait_for(
            transport, lambda: transport.reconnects == 1 and len(inbox.chunks) > before + 3, 3.0)
        assert transport.connected and len(inbox.reconnects) == 1
        # The stream resumes after the reconnect mark with whole bridge lines.
        framer = PDCR4010Framer()
        assert framer.feed(b"".join(d for d, _ in inbox.chunks[before:]), 0.0)
    finally:
        transport.close()


def test_vanished_port_is_a_disconnect(bridge):
    inbox = Inbox()
    transport = _transport(bridge.link, inbox)
    transport.open()
    try:
        # The path disappears while the pty itself stays open (and quiet).
        with bridge.lock:
            bridge.emulator = type("Silent", (), {"output": lambda self, t: b"",
                                                  "handle_command": lambda self, d: b""})()
        os.unlink(bridge.link)
        assert inbox.wait_for(transport, lambda: transport.disconnects == 1, 3.0)
        assert "vanished" in transport.last_error and transport.read_errors == 0
    finally:
        transport.close()


def test_reopen_backoff_doubles_up_to_the_maximum(tmp_path):
    attempts = []

    def factory(port, baud, timeout, write_timeout):
        attempts.append(time.monotonic())
        if len(attempts) == 1:
            return FlakyPort()
        raise OSError(2, "No such file or directory")

    class FlakyPort:
        in_waiting = 0

        def read(self, n):
            raise OSError(5, "Input/output error")

        def close(self):
            pass

    transport = _transport(tmp_path / "x", Inbox(), serial_factory=factory,
                           reconnect_min_delay=0.05, reconnect_max_delay=0.2)
    transport.open()
    time.sleep(1.0)
    transport.close()
    gaps = [b - a for a, b in zip(attempts[1:], attempts[2:], strict=False)]
    assert len(gaps) >= 4
    # 0.05, 0.1, 0.2, 0.2, ... (each gap is the wait plus a little scheduling).
    for gap, expected in zip(gaps, (0.05, 0.1, 0.2, 0.2, 0.2), strict=False):
        assert expected - 0.005 <= gap < expected + 0.08
    assert transport.disconnects == 1 and transport.failed_attempts == len(attempts) - 1


def test_a_busy_executor_loses_the_oldest_chunks_counted(bridge):
    inbox = Inbox()
    transport = _transport(bridge.link, inbox, queue_limit=2)
    transport.open()
    try:
        time.sleep(0.5)  # ~10 lines arrive in separate reads; nobody drains
        assert transport.dropped_chunks >= 1
        inbox.drain(transport)
        assert len(inbox.chunks) == 2
    finally:
        transport.close()


def test_empty_port_or_bad_delays_are_configuration_errors():
    with pytest.raises(TransportError, match="empty"):
        SerialTransport("", 9600, clock=time.monotonic, notify=lambda: None)
    with pytest.raises(TransportError, match="reconnect_min_delay"):
        SerialTransport("/dev/null", 9600, clock=time.monotonic, notify=lambda: None,
                        reconnect_min_delay=2.0, reconnect_max_delay=1.0)
