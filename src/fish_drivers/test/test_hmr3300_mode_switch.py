"""HMR3300 mode switching: the command for a mode change and the policy in a closed loop."""

import pytest

from fish_drivers.core.hmr3300 import HMR3300Framer, Mode
from fish_drivers.core.hmr3300_emulator import HMR3300Emulator
from fish_drivers.core.hmr3300_mode_switch import ModeSwitchPolicy, mode_switch_command


def test_mode_switch_command_function():
    assert mode_switch_command(Mode.HEADING, Mode.HEADING) == b""
    assert mode_switch_command(Mode.MAGNETOMETER, Mode.MAGNETOMETER) == b""
    assert mode_switch_command(Mode.UNKNOWN, Mode.HEADING) == b""  # never on a guess
    assert mode_switch_command(Mode.MAGNETOMETER, Mode.HEADING) == b"*H\r\n"
    assert mode_switch_command(Mode.HEADING, Mode.MAGNETOMETER) == b"*M\r\n"


def closed_loop(device_mode, wanted, seconds=20.0, retry=3.0):
    """Driver loop at 50 Hz: read the device, let the policy decide, write its command."""
    emu = HMR3300Emulator(mode=device_mode)
    f = HMR3300Framer()
    policy = ModeSwitchPolicy(wanted, retry_interval_s=retry)
    sent = []
    for i in range(int(seconds * 50)):
        t = i / 50.0
        f.feed(emu.output(t), t)
        command = policy.update(f.mode, t)
        if command:
            sent.append(command)
            f.feed(emu.handle_command(command), t)
    return emu, f, sent


@pytest.mark.parametrize("mode", [Mode.HEADING, Mode.MAGNETOMETER])
def test_policy_sends_nothing_when_the_stream_shows_the_wanted_mode(mode):
    emu, f, sent = closed_loop(mode, mode)
    assert sent == []
    assert emu.nvm_writes == 0 and emu.commands == []
    assert f.mode is mode


@pytest.mark.parametrize(
    ("device", "wanted", "command"),
    [(Mode.MAGNETOMETER, Mode.HEADING, b"*H\r\n"), (Mode.HEADING, Mode.MAGNETOMETER, b"*M\r\n")],
)
def test_policy_sends_exactly_one_switch_when_the_mode_is_wrong(device, wanted, command):
    emu, f, sent = closed_loop(device, wanted)
    assert sent == [command]
    assert emu.nvm_writes == 1
    assert emu.mode is wanted and f.mode is wanted


def test_policy_retries_at_most_max_attempts_when_ignored():
    policy = ModeSwitchPolicy(Mode.HEADING, retry_interval_s=2.0, max_attempts=3)
    sent = [policy.update(Mode.MAGNETOMETER, i / 10.0) for i in range(200)]  # 20 s
    assert [i for i, c in enumerate(sent) if c] == [0, 20, 40]
    assert policy.gave_up and policy.commands_sent == 3
    assert policy.update(Mode.HEADING, 21.0) == b"" and not policy.gave_up
    assert policy.update(Mode.UNKNOWN, 22.0) == b""
    assert policy.update(Mode.MAGNETOMETER, 22.0) == b"*H\r\n"
    with pytest.raises(ValueError):
        ModeSwitchPolicy(Mode.UNKNOWN)
