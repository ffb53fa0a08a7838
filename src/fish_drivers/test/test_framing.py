"""Tests of the shared line framer and the emulators' sample clock."""

import math

import pytest

from fish_drivers.core.framing import LineFramer, RejectionCounters
from fish_drivers.core.timing import SampleClock

STREAM = b"1.0, 2.0, 3.0\r\n4.0, 5.0, 6.0\r\n7.0, 8.0, 9.0\r\n"
LINES = [b"1.0, 2.0, 3.0", b"4.0, 5.0, 6.0", b"7.0, 8.0, 9.0"]


@pytest.mark.parametrize(
    "data",
    [
        b"a\r\nb\r\nc\r\n",  # CRLF
        b"a\nb\nc\n",  # LF
        b"a\rb\rc\r",  # CR
        b"a\r\nb\nc\r",  # mixed
        b"\r\n\r\na\r\n\r\r\n\nb\n\n\rc\r\n\r\n",  # empty lines are not lines
    ],
)
def test_terminators(data):
    f = LineFramer()
    assert f.feed(data) == [b"a", b"b", b"c"]
    assert f.overlong == 0
    assert f.pending == b""


def test_every_split_point_gives_the_same_lines():
    for i in range(len(STREAM) + 1):
        for j in range(i, len(STREAM) + 1):
            f = LineFramer()
            got = f.feed(STREAM[:i]) + f.feed(STREAM[i:j]) + f.feed(STREAM[j:])
            assert got == LINES, (i, j)


def test_byte_by_byte():
    f = LineFramer()
    got = []
    for k in range(len(STREAM)):
        got += f.feed(STREAM[k : k + 1])
    assert got == LINES


def test_unfinished_line_is_held_until_its_terminator():
    f = LineFramer()
    assert f.feed(b"12.3, 4") == []
    assert f.pending == b"12.3, 4"
    assert f.feed(b".5, 6.7") == []
    assert f.feed(b"\r") == [b"12.3, 4.5, 6.7"]
    assert f.feed(b"\n") == []


def test_overlong_complete_line_is_dropped_and_counted():
    f = LineFramer(max_line_length=10)
    assert f.feed(b"0123456789\r\n01234567890\r\nok\r\n") == [b"0123456789", b"ok"]
    assert f.overlong == 1


def test_overlong_unterminated_line_is_discarded_up_to_its_terminator():
    f = LineFramer(max_line_length=8)
    assert f.feed(b"good\r\n0123456") == [b"good"]
    assert f.feed(b"789abc") == []  # now overlong: counted once, memory released
    assert f.overlong == 1 and f.pending == b""
    assert f.feed(b"more garbage without end") == []
    assert f.feed(b"x" * 10_000) == []
    assert f.overlong == 1 and f.pending == b""
    assert f.feed(b"tail\r\nnext\r\n") == [b"next"]  # 'tail' ends the overlong line
    assert f.overlong == 1


def test_overlong_then_terminator_at_start_of_next_chunk():
    f = LineFramer(max_line_length=4)
    assert f.feed(b"123456") == []
    assert f.feed(b"\r\nab\r\n") == [b"ab"]
    assert f.overlong == 1


def test_reset_drops_partial_line():
    f = LineFramer()
    f.feed(b"partial")
    f.reset()
    assert f.feed(b"line\n") == [b"line"]


def test_bad_configuration_raises():
    with pytest.raises(ValueError):
        LineFramer(0)
    with pytest.raises(ValueError):
        SampleClock(0.0)
    with pytest.raises(ValueError):
        SampleClock(float("nan"))
    with pytest.raises(ValueError):
        SampleClock(8.0, max_burst=0)


def test_rejection_counters_have_every_key():
    c = RejectionCounters(["parse_error", "checksum_error"])
    assert c == {"lines": 0, "accepted": 0, "overlong": 0, "parse_error": 0, "checksum_error": 0}
    c["lines"], c["accepted"], c["overlong"] = 5, 3, 1
    assert c.rejected == 3


def test_sample_clock_rate_and_times():
    clock = SampleClock(8.0, start_time=10.0)
    assert clock.due(9.99) == []
    assert clock.due(10.0) == [10.0]
    assert clock.due(10.1) == []
    times = clock.due(11.0)
    assert times == pytest.approx([10.0 + k / 8 for k in range(1, 9)])
    # 1000 s of 8 Hz, called at an unrelated 30 Hz: exactly 8000 more samples, no drift.
    n = sum(len(clock.due(11.0 + i / 30.0)) for i in range(1, 30_001))
    assert n == 8000
    assert math.isclose(clock.next_time(), 1011.0 + 1 / 8)


def test_sample_clock_burst_limit_and_backwards_time():
    clock = SampleClock(10.0, max_burst=5)
    assert len(clock.due(100.0)) == 5
    assert clock.skipped == 1001 - 5
    assert clock.due(100.0) == []
    assert clock.due(float("nan")) == []
    assert clock.due(3.0) == [3.0]  # time went backwards: schedule restarts at t
    assert clock.due(3.1) == pytest.approx([3.1])
