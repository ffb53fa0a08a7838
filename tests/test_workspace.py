"""The workspace foundation: packages, executables, messages and node processes."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fish_graph import stop_signals
from graph_helpers import WORKSPACE, executable, graph_probe, process_group

# Packages with nodes, configuration and launch files; fish_graph is a library of them all.
PYTHON_PACKAGES = ("fish_sim", "fish_drivers", "fish_control", "fish_bringup")
PACKAGES = ("fish_msgs", "fish_graph") + PYTHON_PACKAGES
# Executables that are ROS nodes, by package, with the node name they register.
NODES = {
    ("fish_sim", "simulator"): "/simulator",
    ("fish_drivers", "hmr3300_driver"): "/hmr3300_driver",
    ("fish_drivers", "pdcr4010_driver"): "/pdcr4010_driver",
    ("fish_control", "gait_generator"): "/gait_generator",
    ("fish_control", "heading_controller"): "/heading_controller",
    ("fish_control", "depth_controller"): "/depth_controller",
    ("fish_bringup", "recorder"): "/recorder",
}
# Lifecycle drivers: configured and activated by their constructor (autostart).
LIFECYCLE = {("fish_drivers", "hmr3300_driver"), ("fish_drivers", "pdcr4010_driver")}


def node_scripts(package):
    """Return the node executables a package installs in ``lib/<package>`` (``scripts/``)."""
    return {path.name for path in (WORKSPACE / "src" / package / "scripts").iterdir()}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_is_in_the_ament_index(ros, package):
    from ament_index_python.packages import get_package_share_directory, get_packages_with_prefixes

    assert package in get_packages_with_prefixes()
    share = get_package_share_directory(package)
    assert (WORKSPACE / "install" / package / "share" / package).samefile(share)
    assert (WORKSPACE / "install" / package / "share" / package / "package.xml").exists()


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_config_and_launch_are_installed(ros, package):
    share = WORKSPACE / "install" / package / "share" / package
    assert list((share / "config").glob("*.yaml")), f"{package}: no config YAML installed"
    assert list((share / "launch").glob("*.launch.py")), f"{package}: no launch file installed"


def test_every_node_executable_is_declared_and_installed(ros):
    declared = {(p, s) for p in PYTHON_PACKAGES for s in node_scripts(p)}
    assert set(NODES) <= declared
    for package, script in declared | {("fish_bringup", "fish")}:
        path = executable(package, script)
        assert path.is_file(), f"{package}/{script} not installed"
        assert os.access(path, os.X_OK), f"{package}/{script} is not executable"


@pytest.mark.slow
def test_fish_cli_starts(ros, env):
    result = subprocess.run(
        [executable("fish_bringup", "fish"), "--help"], env=env, capture_output=True, timeout=60
    )
    assert result.returncode == 0, result.stderr.decode()
    assert b"run" in result.stdout


@pytest.mark.slow
def test_a_ctrl_c_while_fish_loads_ends_it_quietly(ros, env):
    # The kernel runs Python: no code of the command has run yet, its imports are to come.
    # A headless mission of several seconds: the signal cannot come after the command ended.
    scenario = WORKSPACE / "src/fish_bringup/scenarios/depth_hold.yaml"
    process = subprocess.Popen(
        [executable("fish_bringup", "fish"), "run", scenario, "--backend", "numpy"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    assert _wait_for(process, _runs_python)
    process.send_signal(signal.SIGINT)
    output = process.communicate(timeout=120)[0].decode()
    assert process.returncode == 128 + signal.SIGINT, output
    assert "Traceback" not in output, output
    assert output.strip().endswith("interrupted"), output


def test_messages_serialise_round_trip(ros):
    from rclpy.serialization import deserialize_message, serialize_message

    from fish_msgs.msg import ControllerState, Depth, GaitState, ServoCommand

    command = ServoCommand()
    command.angle = [0.1, -0.2, 0.3, -0.4]
    command.mask = [True, True, False, False]
    command.header.frame_id = "base_link"
    gait = GaitState(gait_name="forward", phase=1.25, cycle_index=7, period=0.4488)
    state = ControllerState(setpoint=0.38, measurement=0.1, error=0.28, output=0.5, stale=True)
    depth = Depth(depth=0.38, variance=2.5e-4)
    for message in (command, gait, state, depth):
        copy = deserialize_message(serialize_message(message), type(message))
        assert copy == message
    assert ServoCommand.PECTORAL_LEFT == 3


PUBLISHER = """
import sys, time, rclpy
from fish_msgs.msg import ServoCommand
from fish_graph.qos import COMMAND_QOS
rclpy.init()
node = rclpy.create_node("fixture_publisher")
pub = node.create_publisher(ServoCommand, "servo_command", COMMAND_QOS)
msg = ServoCommand(angle=[0.25, -0.5, 0.125, -0.0625], mask=[True, False, True, False])
deadline = time.monotonic() + 20.0
while rclpy.ok() and time.monotonic() < deadline:
    pub.publish(msg)
    rclpy.spin_once(node, timeout_sec=0.05)
rclpy.try_shutdown()
"""


@pytest.mark.slow
def test_servo_command_crosses_two_processes(ros, env, domain_id, tmp_path):
    from fish_graph.qos import COMMAND_QOS
    from fish_msgs.msg import ServoCommand

    received = []
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        probe.node.create_subscription(ServoCommand, "servo_command", received.append, COMMAND_QOS)
        group.start("publisher", [sys.executable, "-c", PUBLISHER])
        assert probe.spin_until(lambda: received, timeout=60.0), group.log_tail("publisher")
    message = received[0]
    assert list(message.angle) == [0.25, -0.5, 0.125, -0.0625]
    assert list(message.mask) == [True, False, True, False]


def wait_until_started(probe, group, package, script):
    """Wait until a node is in the graph and its start-up is over, however loaded the machine.

    A signal that arrives while the node is still being built is a different case (the
    nodes' handling of it is not what these tests check), so the signal waits for: the node
    in the graph, then, for a lifecycle driver, its "active" state, and for every other node
    an answer of its parameter service, which rclpy gives only once the constructor has
    returned (subscriptions, publishers, services and timers made) and the node spins.
    """
    name = NODES[(package, script)]
    assert probe.wait_for_node(name, timeout=60.0), group.log_tail(script)
    if (package, script) in LIFECYCLE:
        state = probe.lifecycle_state(name, timeout=60.0)
        assert state == "active", f"lifecycle state {state}\n{group.log_tail(script)}"
    else:
        assert probe.wait_until_spinning(name, timeout=60.0), group.log_tail(script)


@pytest.mark.slow
@pytest.mark.parametrize("package,script", sorted(NODES))
def test_node_starts_joins_graph_and_stops_on_signal(
    ros, env, domain_id, tmp_path, package, script
):
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        process = group.start(script, [executable(package, script)])
        wait_until_started(probe, group, package, script)
        assert process.poll() is None, group.log_tail(script)
        started = time.monotonic()
        status = group.interrupt(script, timeout=5.0)
        assert status == 0, f"exit {status} after SIGINT\n{group.log_tail(script)}"
        assert time.monotonic() - started < 5.0
        assert "Traceback" not in group.log(script), group.log_tail(script)


@pytest.mark.slow
def test_node_stops_on_sigterm(ros, env, domain_id, tmp_path):
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        script = "depth_controller"
        process = group.start(script, [executable("fish_control", script)])
        wait_until_started(probe, group, "fish_control", script)
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=5.0) == 0, group.log_tail(script)
        assert "Traceback" not in group.log(script), group.log_tail(script)


def _signal_set(pid, field):
    """Return the signals of ``field`` (``SigBlk``, ``SigCgt``) of ``/proc/<pid>/status``."""
    status = Path(f"/proc/{pid}/status").read_text()
    bits = int(
        next(line.split()[1] for line in status.splitlines() if line.startswith(f"{field}:")), 16
    )
    return {number for number in signal.Signals if bits & (1 << (number - 1))}


def _wait_for(process, condition, timeout=60.0):
    """Poll ``condition(pid)`` every 0.5 ms until it holds; False if it never did."""
    deadline = time.monotonic() + timeout
    while process.poll() is None and time.monotonic() < deadline:
        try:
            if condition(process.pid):
                return True
        except OSError:  # the process is exiting
            return False
        time.sleep(0.0005)
    return False


def _runs_python(pid):
    return Path(os.readlink(f"/proc/{pid}/exe")).name.startswith("python")


@pytest.mark.slow
@pytest.mark.parametrize("package,script", sorted(NODES))
def test_a_stop_signal_during_start_up_is_a_clean_stop(
    ros, env, domain_id, tmp_path, package, script
):
    """A stop signal while a node starts is a clean stop, at every stage of its start.

    Started as ``fish run --ros`` starts its nodes (stop signals blocked until the node
    catches them), a SIGINT before the interpreter has even started. Started as ``ros2
    launch`` does, two SIGINTs as soon as the kernel runs the node's Python interpreter
    (Python is still starting: no code of the node has run), and two as soon as the node
    has caught the signals, while its module is still importing.
    """
    with process_group(env, tmp_path) as group:
        with stop_signals.blocked_in_children():
            early = group.start("early", [executable(package, script)])
        early.send_signal(signal.SIGINT)
        assert early.wait(timeout=60.0) == 0, group.log_tail("early")

        starting = group.start("starting", [executable(package, script)])
        assert _wait_for(starting, _runs_python), group.log_tail("starting")
        blocked, caught = (_signal_set(starting.pid, field) for field in ("SigBlk", "SigCgt"))
        starting.send_signal(signal.SIGINT)
        starting.send_signal(signal.SIGINT)
        if signal.SIGTERM not in caught:  # not yet caught (a busy machine may be later)
            assert set(stop_signals.STOP_SIGNALS) <= blocked, f"started with {blocked} blocked"
        assert starting.wait(timeout=60.0) == 0, group.log_tail("starting")

        importing = group.start("importing", [executable(package, script)])
        assert _wait_for(importing, lambda pid: signal.SIGTERM in _signal_set(pid, "SigCgt"))
        importing.send_signal(signal.SIGINT)
        importing.send_signal(signal.SIGINT)
        assert importing.wait(timeout=60.0) == 0, group.log_tail("importing")
        for label in ("early", "starting", "importing"):
            assert "Traceback" not in group.log(label), group.log_tail(label)


@pytest.mark.slow
@pytest.mark.parametrize(
    "package,script",
    [("fish_sim", "simulator"), ("fish_drivers", "hmr3300_driver"), ("fish_bringup", "recorder")],
)
def test_a_second_sigint_during_the_stop_is_still_a_clean_stop(
    ros, env, domain_id, tmp_path, package, script
):
    """A second SIGINT while a node stops (``ros2 launch`` sends its own after the terminal's).

    One that lands while the stopped node's interpreter is finalising must not kill it
    (exit status -2).
    """
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        process = group.start(script, [executable(package, script)])
        wait_until_started(probe, group, package, script)
        process.send_signal(signal.SIGINT)
        # The second once the node has left the graph: its process is then finalising.
        name = NODES[(package, script)]
        probe.spin_until(
            lambda: name not in probe.node_names() or process.poll() is not None, timeout=30.0
        )
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        assert process.wait(timeout=30.0) == 0, group.log_tail(script)
        assert "Traceback" not in group.log(script), group.log_tail(script)


@pytest.mark.slow
@pytest.mark.parametrize(
    "package,script",
    [
        ("fish_control", "depth_controller"),
        ("fish_control", "heading_controller"),
        ("fish_control", "gait_generator"),
        ("fish_bringup", "recorder"),
    ],
)
def test_a_burst_of_stop_signals_is_still_a_clean_stop(
    ros, env, domain_id, tmp_path, package, script
):
    """A double Ctrl-C under ``ros2 launch``: four stop signals at once are one clean stop.

    The terminal sends SIGINT to the whole process group twice and launch forwards its own;
    none of them may turn the node's clean stop into a non-zero exit.
    """
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        process = group.start(script, [executable(package, script)])
        wait_until_started(probe, group, package, script)
        for number in (signal.SIGINT, signal.SIGINT, signal.SIGINT, signal.SIGTERM):
            process.send_signal(number)
        assert process.wait(timeout=30.0) == 0, group.log_tail(script)
        assert "ending now" not in group.log(script), group.log_tail(script)
        assert "Traceback" not in group.log(script), group.log_tail(script)


HANGS_IN_TEARDOWN = '''
from fish_graph import stop_signals

stop_signals.install()

import time

from rclpy.node import Node

from fish_graph.node_main import ReleasedOnStop, run_node


class HangsInTeardown(ReleasedOnStop, Node):
    """A node whose ROS teardown never ends, as one in a Fast DDS deletion deadlock."""

    def __init__(self):
        super().__init__("hangs_in_teardown")
        self.create_timer(0.05, lambda: print("spinning", flush=True))

    def release(self):
        print("released", flush=True)

    def destroy_node(self):
        time.sleep(3600)


run_node(HangsInTeardown)
'''


@pytest.mark.slow
def test_a_stopped_node_ends_without_waiting_for_its_ros_teardown(ros, env, domain_id, tmp_path):
    """The stop releases the node's own resources and never enters rclpy's teardown.

    Deleting Fast DDS readers and writers while peers leave can deadlock (fish_graph.
    node_main); a node whose ``destroy_node`` would hang must still stop with status 0, its
    resources released, no watchdog report, and leave the graph at once (its participant
    destroyed outside the interpreter), not when its lease runs out 20 s later.
    """
    script = tmp_path / "hangs_in_teardown.py"
    script.write_text(HANGS_IN_TEARDOWN)
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        process = group.start("hangs", [sys.executable, str(script)])
        assert probe.wait_for_node("/hangs_in_teardown", timeout=60.0), group.log("hangs")
        assert probe.spin_until(lambda: "spinning" in group.log("hangs"), timeout=60.0)
        # A hung teardown would be ended by the watchdog, with status 1.
        assert group.interrupt("hangs", timeout=30.0) == 0, group.log("hangs")
        log = group.log("hangs")
        assert "released" in log, log
        assert stop_signals.TEARDOWN_REPORT not in log and "Traceback" not in log, log
        assert process.poll() == 0
        assert probe.spin_until(lambda: "/hangs_in_teardown" not in probe.node_names(), 10.0)
