"""HMR3300 device model -> bytes -> parser round trips, device commands, magnetometer mode."""

import math

import numpy as np
import pytest

from fish_drivers.core.hmr3300 import (
    CMD_HEADING_MODE,
    CMD_MAG_MODE,
    CMD_QUERY,
    CMD_START_STOP,
    HEADING_ROLL_PITCH,
    HeadingRecord,
    HMR3300Framer,
    MagRecord,
    Mode,
    encode_command,
)
from fish_drivers.core.hmr3300_emulator import HMR3300Emulator
from fish_drivers.core.orientation import heading_from_magnetometer
from fish_graph.rotations import quaternion_from_rpy, wrap_pi

RES = 0.05 + 1e-9  # half the 0.1 deg resolution


def angle_diff_deg(a, b):
    return (a - b + 180.0) % 360.0 - 180.0


def one_reading(emu, framer, t):
    recs = framer.feed(emu.output(t), t)
    assert len(recs) == 1, recs
    return recs[0]


def test_exact_datasheet_format():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0)
    emu.set_orientation(123.44, 18.56, -0.51)
    assert emu.output(0.0) == b"123.4, 18.6, -0.5\r\n"
    emu.set_orientation(5.0, -0.01, 0.0)
    assert emu.output(0.125) == b"5.0, 0.0, 0.0\r\n"  # no "-0.0"
    emu = HMR3300Emulator(
        heading_noise_deg=0.0, tilt_noise_deg=0.0, field_order=HEADING_ROLL_PITCH
    )
    emu.set_orientation(1.0, 2.0, 3.0)
    assert emu.output(0.0) == b"1.0, 3.0, 2.0\r\n"


def test_round_trip_full_heading_range_with_wrap():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0)
    f = HMR3300Framer()
    headings = np.concatenate(
        [np.linspace(-720.0, 720.0, 2881), [359.94, 359.95, 359.96, 359.99, 360.0, -0.01, -0.06]]
    )
    for k, h in enumerate(headings):
        emu.set_orientation(h, 0.0, 0.0)
        data = emu.output(k / 8.0)
        assert 0.0 <= float(data.split(b",")[0]) < 360.0  # the device never prints 360.0
        (rec,) = f.feed(data, k / 8.0)
        assert 0.0 <= rec.heading_deg < 360.0
        assert abs(angle_diff_deg(rec.heading_deg, h)) <= RES, h
    assert f.counters["accepted"] == len(headings) and f.counters.rejected == 0


def test_round_trip_tilt_range_and_saturation():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0)
    f = HMR3300Framer()
    tilts = np.concatenate([np.linspace(-90.0, 90.0, 721), [59.94, 59.96, 60.0, -60.04, -60.06]])
    for k, a in enumerate(tilts):
        emu.set_orientation(200.0, a, -a / 2)
        rec = one_reading(emu, f, k / 8.0)
        assert abs(rec.pitch_deg - np.clip(a, -60, 60)) <= RES, a
        assert abs(rec.roll_deg - np.clip(-a / 2, -60, 60)) <= RES, a
        assert abs(rec.pitch_deg) <= 60.0 and abs(rec.roll_deg) <= 60.0
    assert f.counters.rejected == 0


def test_round_trip_rep103_truth():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0)
    f = HMR3300Framer()
    rng = np.random.default_rng(11)
    decl = 15.3
    for k in range(500):
        roll, pitch = rng.uniform(-1.0, 1.0, 2)  # within +/-57 deg
        yaw = rng.uniform(-math.pi, math.pi)
        q_roll, q_pitch = roll, pitch
        if k % 2:
            emu.set_orientation_rpy(roll, pitch, yaw, decl)
        else:
            emu.set_orientation_quaternion(quaternion_from_rpy((roll, pitch, yaw)), decl)
        rec = one_reading(emu, f, k / 8.0)
        r, p, y = rec.rpy(decl)
        tol = math.radians(RES)
        assert abs(r - q_roll) <= tol and abs(p - q_pitch) <= tol
        assert abs(wrap_pi(y - yaw)) <= tol


def test_noise_matches_datasheet_figures_and_is_seeded():
    def run(seed):
        emu = HMR3300Emulator(seed=seed)
        emu.set_orientation(180.0, 10.0, -5.0)
        f = HMR3300Framer()
        return np.array(
            [[r.heading_deg, r.pitch_deg, r.roll_deg] for r in f.feed(emu.output(500.0), 500.0)]
        )

    emu = HMR3300Emulator(max_burst=10_000)
    emu.set_orientation(180.0, 10.0, -5.0)
    f = HMR3300Framer()
    x = np.array(
        [[r.heading_deg, r.pitch_deg, r.roll_deg] for r in f.feed(emu.output(999.0), 0.0)]
    )
    assert len(x) == 7993
    err = x - [180.0, 10.0, -5.0]
    assert np.abs(err.mean(axis=0)).max() < 0.05
    std = err.std(axis=0)
    assert std[0] == pytest.approx(1.0, rel=0.05)
    assert std[1:] == pytest.approx([0.4, 0.4], rel=0.05)
    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_streams_at_8_hz():
    emu = HMR3300Emulator(start_time=100.0)
    f = HMR3300Framer()
    total = 0
    for i in range(1, 1001):  # 10 s polled at 100 Hz
        total += len(f.feed(emu.output(100.0 + i / 100.0), 0.0))
    assert total == 81  # samples at 100.0, 100.125, ..., 110.0
    assert emu.output(110.0) == b""


def test_commands_start_stop_query_and_invalid():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0)
    emu.set_orientation(10.0, 1.0, 2.0)
    assert emu.output(1.0) != b""
    assert emu.handle_command(CMD_QUERY) == b""  # *Q only while stopped
    assert emu.handle_command(CMD_START_STOP) == b""
    assert not emu.streaming
    assert emu.output(2.0) == b""  # stopped: nothing streamed
    assert emu.handle_command(CMD_QUERY) == b"10.0, 1.0, 2.0\r\n"
    assert emu.handle_command(b"*X\r\n") == b"#I\r\n"
    assert emu.handle_command(b"hello\r\n*Q\r\n") == b"#I\r\n10.0, 1.0, 2.0\r\n"
    # Commands split across writes.
    assert emu.handle_command(b"*") == b""
    assert emu.handle_command(b"S\r") == b""
    assert emu.streaming
    assert emu.output(2.5).count(b"\r\n") == 4  # only samples after the restart
    assert emu.nvm_writes == 0
    assert emu.commands == [b"*Q", b"*S", b"*Q", b"*X", b"hello", b"*Q", b"*S"]


def test_mode_commands_and_magnetometer_output():
    emu = HMR3300Emulator(heading_noise_deg=0.0, tilt_noise_deg=0.0, mag_noise_counts=0.0)
    f = HMR3300Framer()
    assert emu.handle_command(CMD_MAG_MODE) == b""
    assert emu.mode is Mode.MAGNETOMETER and emu.nvm_writes == 1
    rng = np.random.default_rng(2)
    for k in range(300):
        h = rng.uniform(0, 360)
        p, r = rng.uniform(-50, 50, 2)
        emu.set_orientation(h, p, r)
        rec = one_reading(emu, f, k / 8.0)
        assert isinstance(rec, MagRecord)
        b = np.array([rec.x, rec.y, rec.z])
        assert np.linalg.norm(b) == pytest.approx(53e-6 * 4e7, abs=2.0)
        # Down component of the field is its vertical part (inclination 68.5 deg).
        assert abs(angle_diff_deg(heading_from_magnetometer(b, p, r), h)) < 0.1
    assert f.mode is Mode.MAGNETOMETER
    emu.handle_command(CMD_HEADING_MODE)
    assert emu.mode is Mode.HEADING and emu.nvm_writes == 2
    emu.handle_command(CMD_START_STOP)
    assert isinstance(f.feed(emu.handle_command(CMD_QUERY), 0.0)[0], HeadingRecord)


def test_non_finite_truth_emits_nothing():
    emu = HMR3300Emulator()
    emu.set_orientation(float("nan"), 0.0, 0.0)
    assert emu.output(5.0) == b""
    emu.set_orientation_quaternion([0.0, 0.0, 0.0, 0.0])  # unset truth message
    assert emu.output(6.0) == b""
    emu.set_orientation_quaternion([0.0, 0.0, 0.0, 1.0])
    assert emu.output(6.125).count(b"\r\n") == 1


def test_encode_command():
    assert encode_command("h") == b"*H\r\n"
    for bad in ("", "HH", "1", "\u00e9"):
        with pytest.raises(ValueError):
            encode_command(bad)
    with pytest.raises(ValueError):
        HMR3300Emulator(mode=Mode.UNKNOWN)
    with pytest.raises(ValueError):
        HMR3300Emulator(heading_noise_deg=-1.0)
