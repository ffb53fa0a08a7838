"""Helpers of the device parser tests (HMR3300, PDCR4010): counters, reads, fuzz strategies.

Both framers count every complete line as ``lines``, then as ``accepted`` or under one
rejection reason; the helpers here check that bookkeeping and build the byte streams the
hand-written and the hypothesis tests feed them.
"""

from hypothesis import HealthCheck
from hypothesis import strategies as st

# Deterministic in CI: fixed derandomised search, no example database on disk.
FUZZ = dict(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
TERMINATORS = [b"\r\n", b"\n", b"\r", b"\r\n\r\n", b"\n\r"]

garbage = st.binary(max_size=32).map(lambda b: b.replace(b"\r", b"").replace(b"\n", b""))
# Read boundaries: each byte is one cut, scaled to the stream (one draw for all cuts).
cut_bytes = st.binary(max_size=6)


def rejection_counts(counters, reasons):
    """Return ``{reason: count}`` of the ``reasons`` whose count is not zero."""
    return {k: v for k, v in counters.items() if k in reasons and v}


def check_counters(counters, reasons):
    """Check that every line is accepted or rejected for one of ``reasons``, none negative."""
    assert counters["lines"] == counters["accepted"] + sum(counters[k] for k in reasons)
    assert all(v >= 0 for v in counters.values())


def check_line_rejected(make_framer, line, reason, reasons, valid_line):
    """Check that ``line`` is rejected once for ``reason`` whatever its terminator.

    Parameters
    ----------
    make_framer : callable
        Returns a new framer.
    line : bytes
        The malformed line, without terminator.
    reason : str
        The reason it must be counted under.
    reasons : iterable of str
        Every reason the framer reports (the others must stay at 0).
    valid_line : bytes
        A good line with terminator: the framer must accept it after the rejection.
    """
    for terminator in (b"\r\n", b"\n", b"\r"):
        f = make_framer()
        assert f.feed(line + terminator, 0.0) == []
        assert rejection_counts(f.counters, reasons) == {reason: 1}
        assert f.counters["lines"] == 1 and f.counters["accepted"] == 0
        assert f.last_rejection[0] == reason
        # The parser is usable after every rejection.
        assert len(f.feed(valid_line, 1.0)) == 1


def in_alphabet(data: bytes, alphabet: bytes) -> bytes:
    """Map every byte of ``data`` onto ``alphabet`` (byte ``x`` -> ``alphabet[x % len]``)."""
    return bytes(alphabet[x % len(alphabet)] for x in data)


def alphabet_text(alphabet: bytes, max_size: int):
    """Return a strategy of byte strings over ``alphabet`` (one byte-string draw, fast)."""
    return st.binary(max_size=max_size).map(lambda b: in_alphabet(b, alphabet))


def split(data: bytes, cuts: bytes):
    """Split ``data`` at the positions encoded by ``cuts`` (serial reads of any size)."""
    points = sorted({c * (len(data) + 1) // 256 for c in cuts})
    return [data[a:b] for a, b in zip([0] + points, points + [len(data)], strict=True)]


def is_subsequence(needle, haystack):
    """Return whether ``needle`` occurs in ``haystack`` in order (gaps allowed)."""
    it = iter(haystack)
    return all(any(x == y for y in it) for x in needle)


def mutate(stream: bytes, ops: bytes) -> bytes:
    """Apply byte flips, insertions and deletions encoded 3 bytes each in ``ops``."""
    data = bytearray(stream)
    for j in range(0, len(ops) - 2, 3):
        op, where, value = ops[j], ops[j + 1], ops[j + 2]
        i = where * len(data) // 256
        if op % 3 == 0 and data:
            data[i] = value
        elif op % 3 == 1:
            data[i:i] = bytes([value])
        elif data:
            del data[i]
    return bytes(data)


def mutations_of(streams):
    """Return a strategy of one of ``streams`` with up to 8 :func:`mutate` operations."""
    return st.builds(
        lambda index, ops: mutate(streams[index], ops),
        st.integers(0, len(streams) - 1),
        st.binary(min_size=3, max_size=24),
    )
