"""The stop's middleware teardown, called outside the interpreter and bounded."""

import ctypes

from fish_graph.node_main import call_outside_the_interpreter

LIBC = ctypes.CDLL(None)


def test_a_c_call_that_returns_gives_its_value():
    LIBC.abs.argtypes, LIBC.abs.restype = [ctypes.c_int], ctypes.c_int
    assert call_outside_the_interpreter(LIBC.abs, -3, limit=60.0) == 3


def test_a_c_call_that_does_not_return_in_time_holds_up_only_its_thread():
    # sleep(30) outlasts the limit; its daemon thread is left behind, the caller goes on.
    LIBC.sleep.argtypes, LIBC.sleep.restype = [ctypes.c_uint], ctypes.c_uint
    assert call_outside_the_interpreter(LIBC.sleep, 30, limit=0.01) is None


def test_without_librcl_the_stop_skips_the_middleware_teardown_and_says_so(monkeypatch, capsys):
    from fish_graph import node_main

    def missing(name):
        raise OSError(f"{name}: cannot open shared object file")

    monkeypatch.setattr(node_main.ctypes, "CDLL", missing)
    node_main._leave_the_graph(node=None)
    assert "middleware teardown skipped: librcl.so" in capsys.readouterr().err
