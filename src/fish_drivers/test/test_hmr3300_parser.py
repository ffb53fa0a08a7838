"""HMR3300 stream parser: hand-written byte strings, every malformed case counted."""

import pytest

from fish_drivers.core.hmr3300 import (
    HEADING_ROLL_PITCH,
    REJECTION_REASONS,
    HeadingRecord,
    HMR3300Framer,
    MagRecord,
    Mode,
    ReplyRecord,
    parse_line,
)
from parser_helpers import check_line_rejected, rejection_counts

REASONS = REJECTION_REASONS + ("overlong",)


def hpr(rec):
    assert isinstance(rec, HeadingRecord)
    return (rec.heading_deg, rec.pitch_deg, rec.roll_deg)


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (b"123.4, 18.6, -0.5\r\n", (123.4, 18.6, -0.5)),  # datasheet example
        (b"123.4,18.6,-0.5\r\n", (123.4, 18.6, -0.5)),  # no spaces
        (b"123.4,  18.6,\t-0.5\n", (123.4, 18.6, -0.5)),  # LF only, tabs
        (b"  123.4 , 18.6 , -0.5  \r", (123.4, 18.6, -0.5)),  # CR only, padding
        (b"0.0, +60.0, -60.0\r\n", (0.0, 60.0, -60.0)),  # tilt limits inclusive
        (b"359.9, 0.0, 0.0\r\n", (359.9, 0.0, 0.0)),
        (b"360.0, 0.0, 0.0\r\n", (0.0, 0.0, 0.0)),  # 360 is north
        (b"-0.0, -0.0, 1.25\r\n", (0.0, 0.0, 1.25)),
    ],
)
def test_valid_heading_lines(data, expected):
    f = HMR3300Framer()
    records = f.feed(data, 7.5)
    assert len(records) == 1
    assert hpr(records[0]) == pytest.approx(expected)
    assert records[0].stamp == 7.5
    assert f.counters["lines"] == 1 and f.counters["accepted"] == 1
    assert rejection_counts(f.counters, REASONS) == {}


def test_minus_zero_is_normalised():
    rec = HMR3300Framer().feed(b"-0.0, -0.0, -0.0\r\n", 0.0)[0]
    assert str(rec.heading_deg) == "0.0" and str(rec.pitch_deg) == "0.0"


def test_field_order_parameter():
    line = b"10.0, 5.0, -3.0\r\n"
    assert hpr(HMR3300Framer().feed(line, 0.0)[0]) == (10.0, 5.0, -3.0)
    assert hpr(HMR3300Framer(field_order=HEADING_ROLL_PITCH).feed(line, 0.0)[0]) == (
        10.0,
        -3.0,
        5.0,
    )
    with pytest.raises(ValueError):
        HMR3300Framer(field_order=("heading", "pitch", "pitch"))


def test_magnetometer_line():
    f = HMR3300Framer()
    (rec,) = f.feed(b"1256, -234, -1894\r\n", 1.0)  # datasheet example
    assert isinstance(rec, MagRecord)
    assert (rec.x, rec.y, rec.z) == (1256, -234, -1894)
    assert rec.tesla() == pytest.approx([1256 * 2.5e-8, -234 * 2.5e-8, -1894 * 2.5e-8])
    assert rec.tesla_flu() == pytest.approx([1256 * 2.5e-8, 234 * 2.5e-8, 1894 * 2.5e-8])


def test_invalid_command_reply_is_reported():
    f = HMR3300Framer()
    (rec,) = f.feed(b"#I\r\n", 2.0)
    assert rec == ReplyRecord(2.0, "#I")
    assert f.counters["replies"] == 1 and f.counters["invalid_command_replies"] == 1
    assert f.mode is Mode.UNKNOWN


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b"123.4, 18.6", "parse_error"),  # two fields
        (b"123.4, 18.6, -0.5, 1.0", "parse_error"),  # four fields
        (b"123.4, 18.6,, -0.5", "parse_error"),
        (b"123.4, 18.6, ", "parse_error"),
        (b"abc, 18.6, -0.5", "parse_error"),  # non-numeric
        (b"12a.4, 18.6, -0.5", "parse_error"),
        (b"1_23.4, 18.6, -0.5", "parse_error"),  # Python's float() would accept this
        (b"1e2, 1.0, 1.0", "parse_error"),  # no exponents on this device
        (b"123.4, 18, -0.5", "parse_error"),  # mixed decimal/integer fields
        (b"123.4; 18.6; -0.5", "parse_error"),
        (b"123.4 18.6 -0.5", "parse_error"),
        (b".5, 1.0, 1.0", "parse_error"),
        (b"5., 1.0, 1.0", "parse_error"),
        (b"--5.0, 1.0, 1.0", "parse_error"),
        (b"*H", "parse_error"),  # our own command echoed back is not a reading
        (b"\x00\x01\x02", "parse_error"),  # ASCII control garbage
        (b"nan, 1.0, 1.0", "non_finite"),
        (b"123.4, NaN, 1.0", "non_finite"),
        (b"123.4, 1.0, inf", "non_finite"),
        (b"123.4, 1.0, -Infinity", "non_finite"),
        (b"360.1, 0.0, 0.0", "out_of_range"),
        (b"-0.1, 0.0, 0.0", "out_of_range"),
        (b"10.0, 60.1, 0.0", "out_of_range"),
        (b"10.0, 0.0, -60.1", "out_of_range"),
        (b"10.0, -99999.9, 0.0", "out_of_range"),
        (b"40000, 0, 0", "out_of_range"),  # magnetometer beyond int16
        (b"123.4, 18.6, -0.5\xff", "non_ascii"),
        (b"\xe2\x82\xac123.4, 18.6, -0.5", "non_ascii"),
    ],
)
def test_malformed_lines_are_rejected_and_counted(line, reason):
    check_line_rejected(HMR3300Framer, line, reason, REASONS, b"1.0, 2.0, 3.0\r\n")
    assert parse_line(line, 0.0) == reason


def test_overlong_line_is_rejected_and_the_next_line_recovered():
    f = HMR3300Framer(max_line_length=40)
    data = b"1.0, 2.0, 3.0\r\n" + b"9" * 500 + b"\r\n4.0, 5.0, 6.0\r\n"
    records = f.feed(data, 0.0)
    assert [hpr(r) for r in records] == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)]
    assert rejection_counts(f.counters, REASONS) == {"overlong": 1}
    assert f.counters.rejected == 1


def test_partial_reads_split_at_every_position():
    stream = b"123.4, 18.6, -0.5\r\ngarbage\r\n1256, -234, -1894\r\n#I\r\n0.0, 60.0, -60.0\n"
    expected = [(123.4, 18.6, -0.5), (1256, -234, -1894), "#I", (0.0, 60.0, -60.0)]

    def summary(recs):
        out = []
        for r in recs:
            if isinstance(r, HeadingRecord):
                out.append(hpr(r))
            elif isinstance(r, MagRecord):
                out.append((r.x, r.y, r.z))
            else:
                out.append(r.text)
        return out

    for i in range(len(stream) + 1):
        for j in range(i, len(stream) + 1, 3):
            f = HMR3300Framer()
            recs = f.feed(stream[:i], 0.0) + f.feed(stream[i:j], 1.0) + f.feed(stream[j:], 2.0)
            assert summary(recs) == expected, (i, j)
            assert f.counters["parse_error"] == 1
            assert f.counters["lines"] == 5


def test_stamp_is_that_of_the_chunk_completing_the_line():
    f = HMR3300Framer()
    assert f.feed(b"1.0, 2.0, ", 10.0) == []
    (rec,) = f.feed(b"3.0\r\n4.0", 10.2)
    assert rec.stamp == 10.2
    (rec,) = f.feed(b", 5.0, 6.0\r\n", 10.3)
    assert rec.stamp == 10.3


def test_mode_detection_needs_consecutive_lines():
    f = HMR3300Framer(mode_confirm_lines=3)
    assert f.mode is Mode.UNKNOWN
    f.feed(b"1.0, 2.0, 3.0\r\n1.0, 2.0, 3.0\r\n", 0.0)
    assert f.mode is Mode.UNKNOWN
    f.feed(b"1.0, 2.0, 3.0\r\n", 0.0)
    assert f.mode is Mode.HEADING
    # One magnetometer-looking line (e.g. corrupted) does not flip the mode...
    f.feed(b"12, 34, 56\r\n1.0, 2.0, 3.0\r\n", 0.0)
    assert f.mode is Mode.HEADING
    # ...garbage and replies do not count at all...
    f.feed(b"12, 34, 56\r\nxx\r\n#I\r\n12, 34, 56\r\n", 0.0)
    assert f.mode is Mode.HEADING
    # ...three in a row do.
    f.feed(b"12, 34, 56\r\n", 0.0)
    assert f.mode is Mode.MAGNETOMETER
    f.reset()
    assert f.mode is Mode.UNKNOWN


def test_no_exception_on_pathological_chunks():
    f = HMR3300Framer()
    for chunk in (b"", b"\r", b"\n" * 1000, bytes(range(256)), b"\xff" * 5000, b",,,\r\n"):
        f.feed(chunk, 0.0)
    assert f.counters["accepted"] == 0
