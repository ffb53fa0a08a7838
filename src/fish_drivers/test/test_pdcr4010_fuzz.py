"""Hypothesis fuzzing of the PDCR4010 bridge parser (11,000 examples, derandomised)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fish_drivers.core.pdcr4010 import (
    REJECTION_REASONS,
    PDCR4010Framer,
    PDCRCalibration,
    encode_line,
    encode_sentence,
)
from fish_drivers.core.pdcr4010_emulator import PDCR4010Emulator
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

CAL = PDCRCalibration()
_ALPHABET = b"$PDCR,*0123456789ABCDEFabcdef-+naif "  # the protocol's own (near-miss text)


def _near_miss(n: int) -> bytes:
    """Break a well-formed line in one way (checksum, spaces, truncation, glued...)."""
    seq, counts, kind = 30_000 + n % 1000, n // 1000 % 4000 - 2000, n // 4_000_000 % 6
    line = encode_line(seq, counts).rstrip(b"\r\n")
    if kind == 0:  # wrong checksum
        return line[:-2] + b"%02X" % (int(line[-2:], 16) ^ 0x5A)
    if kind == 1:  # field with spaces, checksum recomputed
        return encode_sentence(b"PDCR, %d,%d" % (seq, counts))
    if kind == 2:  # missing checksum
        return line[:-3]
    if kind == 3:  # non-finite counts with a valid checksum
        return encode_sentence(b"PDCR,%d,nan" % seq)
    if kind == 4:  # truncated
        return line[: 1 + n % (len(line) - 1)]
    return line + line  # two sentences glued together


def check_invariants(f: PDCR4010Framer, records):
    check_counters(f.counters, REJECTION_REASONS)
    assert f.counters["accepted"] == len(records)
    fs = CAL.full_scale_pa
    for r in records:
        assert 0 <= r.seq < 65536 and r.dropped_before >= 0
        assert CAL.adc_min < r.counts < CAL.adc_max
        assert -0.1 * fs <= r.pressure_pa <= 1.1 * fs
        assert math.isfinite(r.depth_m) and r.pressure_variance_pa2 > 0.0


def summary(records):
    return [(r.seq, r.counts, r.dropped_before) for r in records]


# Streams of near-miss text: protocol alphabet plus terminators.
alphabet_streams = alphabet_text(_ALPHABET + b"\r\n", max_size=300)
# Streams of broken sentences: 4 bytes per line select the way each one is broken.
near_miss_streams = st.binary(max_size=40).map(
    lambda b: b"\n".join(
        _near_miss(int.from_bytes(b[j : j + 4], "big") % 24_000_000)
        for j in range(0, len(b) - 3, 4)
    )
)


@settings(max_examples=4000, **FUZZ)
@given(
    data=st.one_of(st.binary(max_size=400), alphabet_streams, near_miss_streams), cuts=cut_bytes
)
def test_random_streams_never_raise_and_are_split_invariant(data, cuts):
    whole = PDCR4010Framer(max_line_length=40)
    records = whole.feed(data, 0.0)
    check_invariants(whole, records)
    pieces = PDCR4010Framer(max_line_length=40)
    got = []
    for chunk in split(data, cuts):
        got += pieces.feed(chunk, 0.0)
    assert summary(got) == summary(records)
    assert pieces.counters == whole.counters


def build_stream(spec: bytes, pool: bytes, first_seq: int):
    """Decode ``spec`` (8 bytes per line) into consecutive valid lines and junk lines.

    Each 8-byte word picks the kind (valid sentence 2 times in 5, else raw binary garbage
    or protocol-alphabet garbage cut from ``pool``, or a near-miss sentence), the
    terminator that follows it and the content. Valid sentences carry consecutive sequence
    numbers from ``first_seq`` (wrapping) and counts strictly inside the accepted range.
    Two byte-string draws describe the whole stream, which keeps hypothesis fast.

    Returns
    -------
    tuple
        ``(stream_bytes, expected)``, ``expected`` the ``(seq, counts)`` of valid lines.
    """
    stream, expected, seq = b"", [], first_seq
    for j in range(0, len(spec) - 7, 8):
        n = int.from_bytes(spec[j : j + 8], "big")
        n, kind = divmod(n, 5)
        n, term = divmod(n, len(TERMINATORS))
        if kind < 2:
            counts = n % 1501 - 125  # -0.1 .. 1.1 full scale
            text = encode_line(seq, counts).rstrip(b"\r\n")
            expected.append((seq, counts))
            seq = (seq + 1) % 65536
        elif kind == 4:
            text = _near_miss(n % 24_000_000)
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
    first_seq=st.integers(0, 65535),
    cuts=cut_bytes,
)
def test_valid_lines_embedded_in_garbage_are_recovered(spec, pool, prefix, first_seq, cuts):
    body, expected = build_stream(spec, pool, first_seq)
    stream = prefix + b"\n" + body
    f = PDCR4010Framer()
    records = []
    for chunk in split(stream, cuts):
        records += f.feed(chunk, 1.0)
    check_invariants(f, records)
    got = [(r.seq, r.counts) for r in records]
    assert is_subsequence(expected, got), (expected, got)
    assert got == expected  # near misses and garbage are never accepted...
    # ...and consecutive numbers across garbage are not counted as drops.
    assert f.counters["dropped"] == 0 and f.counters["sequence_resets"] == 0


def _device_streams():
    """Bridge output across the range, at both rails and across the sequence wrap."""
    streams = []
    for k in range(48):
        emu = PDCR4010Emulator(seed=k, start_seq=65530 + k * 3, noise_std_counts=1.0)
        emu.set_pressure((k - 4) * 0.05 * CAL.full_scale_pa * (30.0 if k % 11 == 0 else 1.0))
        streams.append(emu.output(0.2))  # 5 lines
    return streams


DEVICE_STREAMS = _device_streams()
mutated_streams = mutations_of(DEVICE_STREAMS)


@settings(max_examples=3000, **FUZZ)
@given(data=mutated_streams, cuts=cut_bytes)
def test_mutated_device_streams(data, cuts):
    f = PDCR4010Framer()
    records = []
    for chunk in split(data, cuts):
        records += f.feed(chunk, 0.0)
    check_invariants(f, records)
