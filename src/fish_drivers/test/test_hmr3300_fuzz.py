"""Hypothesis fuzzing of the HMR3300 stream parser (11,000 examples, derandomised)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fish_drivers.core.hmr3300 import (
    REJECTION_REASONS,
    HeadingRecord,
    HMR3300Framer,
    MagRecord,
    Mode,
)
from fish_drivers.core.hmr3300_emulator import HMR3300Emulator
from parser_helpers import (
    FUZZ,
    TERMINATORS,
    alphabet_text,
    check_counters,
    cut_bytes,
    garbage,
    in_alphabet,
    is_subsequence,
    mutations_of,
    split,
)

pytestmark = pytest.mark.slow  # thousands of hypothesis examples

_ALPHABET = b"0123456789.,-+ \tnaifNI#*HM"  # the device's own (near-miss text)

_SEPARATORS = [", ", ",", " , ", ",\t", ",  "]
_PADDING = ["", " ", "\t", "  "]
_N_LINES = 4 * 3601 * 1201 * 1201 * len(_SEPARATORS) * len(_PADDING)


def _heading_line(n: int):
    """Decode one integer into a valid heading-mode line (bytes) and its values.

    One integer draw per line instead of five keeps hypothesis fast; it still covers every
    heading (0.0-360.0), pitch and roll (+/-60.0) at 0.1 deg, separator and padding, with
    one line in four put on the range ends (heading 0.0/0.1/359.9/360.0, tilt +/-60.0).
    """
    n, edge = divmod(n, 4)
    n, h = divmod(n, 3601)
    n, p = divmod(n, 1201)
    n, r = divmod(n, 1201)
    if edge == 0:
        h = (0, 1, 3599, 3600)[h % 4]
        p = (0, 1, 1199, 1200)[p % 4]
        r = (0, 1, 1199, 1200)[r % 4]
    n, sep = divmod(n, len(_SEPARATORS))
    pad = _PADDING[n % len(_PADDING)]
    h, p, r = h / 10.0, (p - 600) / 10.0, (r - 600) / 10.0
    sep = _SEPARATORS[sep]
    text = f"{pad}{h:.1f}{sep}{p:.1f}{sep}{r:.1f}{pad}".encode("ascii")
    return text, (h % 360.0, p, r)


def summary(records):
    out = []
    for r in records:
        if isinstance(r, HeadingRecord):
            out.append(("h", r.heading_deg, r.pitch_deg, r.roll_deg))
        elif isinstance(r, MagRecord):
            out.append(("m", r.x, r.y, r.z))
        else:
            out.append(("r", r.text))
    return out


def check_invariants(f: HMR3300Framer, records):
    check_counters(f.counters, REJECTION_REASONS)
    for r in records:
        if isinstance(r, HeadingRecord):
            assert 0.0 <= r.heading_deg < 360.0
            assert abs(r.pitch_deg) <= 60.0 and abs(r.roll_deg) <= 60.0
            assert all(math.isfinite(v) for v in (r.heading_deg, r.pitch_deg, r.roll_deg))
        elif isinstance(r, MagRecord):
            assert max(abs(r.x), abs(r.y), abs(r.z)) <= 32767


# Streams of near-miss lines: device alphabet plus terminators.
near_miss_streams = alphabet_text(_ALPHABET + b"\r\n", max_size=300)


@settings(max_examples=4000, **FUZZ)
@given(data=st.one_of(st.binary(max_size=400), near_miss_streams), cuts=cut_bytes)
def test_random_streams_never_raise_and_are_split_invariant(data, cuts):
    whole = HMR3300Framer(max_line_length=40)
    records = whole.feed(data, 0.0)
    check_invariants(whole, records)
    pieces = HMR3300Framer(max_line_length=40)
    got = []
    for chunk in split(data, cuts):
        got += pieces.feed(chunk, 0.0)
    assert summary(got) == summary(records)
    assert pieces.counters == whole.counters


def build_stream(spec: bytes, pool: bytes):
    """Decode ``spec`` (8 bytes per line) into valid lines and garbage lines.

    Each 8-byte word picks the kind (valid line half of the time, else raw binary garbage or
    near-miss device-alphabet garbage cut from ``pool``), the terminator that follows it
    and the line's content. Two byte-string draws describe the whole stream, which keeps
    hypothesis fast; shrinking still works (towards all-zero words: valid lines at 0 deg).

    Returns
    -------
    tuple
        ``(stream_bytes, expected)`` with ``expected`` the values of the valid lines.
    """
    stream, expected = b"", []
    for j in range(0, len(spec) - 7, 8):
        n = int.from_bytes(spec[j : j + 8], "big")
        n, kind = divmod(n, 4)
        n, term = divmod(n, len(TERMINATORS))
        if kind < 2:
            text, values = _heading_line(n % _N_LINES)
            expected.append(("h",) + values)
        else:
            n, start = divmod(n, len(pool) + 1)
            text = pool[start : start + n % 33]
            if kind == 2:
                text = text.replace(b"\r", b"").replace(b"\n", b"")
            else:
                text = in_alphabet(text, _ALPHABET)
        stream += text + TERMINATORS[term]
    return stream, expected


@settings(max_examples=4000, **FUZZ)
@given(
    spec=st.binary(min_size=8, max_size=64),
    pool=st.binary(max_size=64),
    prefix=garbage,
    cuts=cut_bytes,
)
def test_valid_lines_embedded_in_garbage_are_recovered(spec, pool, prefix, cuts):
    body, expected = build_stream(spec, pool)
    stream = prefix + b"\n" + body
    f = HMR3300Framer()
    records = []
    for chunk in split(stream, cuts):
        records += f.feed(chunk, 1.0)
    check_invariants(f, records)
    headings = [s for s in summary(records) if s[0] == "h"]
    assert is_subsequence(expected, headings), (expected, headings)


def _device_streams():
    """Emulator output for headings around the dial, tilts up to saturation, both modes."""
    streams = []
    for k in range(48):
        emu = HMR3300Emulator(seed=k, mode=Mode.MAGNETOMETER if k % 6 == 5 else Mode.HEADING)
        emu.set_orientation(k * 7.5 + (359.97 if k % 4 == 0 else 0.0), (k % 9 - 4) * 17.0, -k)
        streams.append(emu.output(0.5))  # 5 lines
    return streams


DEVICE_STREAMS = _device_streams()
mutated_streams = mutations_of(DEVICE_STREAMS)


@settings(max_examples=3000, **FUZZ)
@given(data=mutated_streams, cuts=cut_bytes)
def test_mutated_device_streams(data, cuts):
    f = HMR3300Framer()
    records = []
    for chunk in split(data, cuts):
        records += f.feed(chunk, 0.0)
    check_invariants(f, records)
