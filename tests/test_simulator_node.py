"""The simulator node as its own process: truth topics, servo commands, clock, services."""

import itertools
import math

import numpy as np
import pytest

from graph_helpers import executable, graph_probe, process_group

# Every test runs the simulator as its own process.
pytestmark = pytest.mark.slow


def _start(group, *params):
    argv = [executable("fish_sim", "simulator"), "--ros-args"]
    for p in params:
        argv += ["-p", p]
    return group.start("simulator", argv)


@pytest.fixture
def graph(ros, env, domain_id, tmp_path):
    with process_group(env, tmp_path / "logs") as group, graph_probe(domain_id) as probe:
        yield group, probe


def _collect(probe, msg_type, topic, qos):
    received = []
    probe.node.create_subscription(msg_type, topic, received.append, qos)
    return received


def test_servo_command_moves_only_the_masked_joint(graph):
    from sensor_msgs.msg import JointState

    from fish_graph.qos import COMMAND_QOS, STATE_QOS
    from fish_msgs.msg import ServoCommand

    group, probe = graph
    _start(group, "publish_clock:=true", "real_time_factor:=2.0",
           "initial_position:=[0.0, 0.0, -1.0]")
    joints = _collect(probe, JointState, "joint_states", STATE_QOS)
    assert probe.wait_for_node("/simulator"), group.log_tail("simulator")
    command = probe.node.create_publisher(ServoCommand, "servo_command", COMMAND_QOS)
    assert probe.spin_until(lambda: command.get_subscription_count() > 0, 10.0)
    command.publish(ServoCommand(angle=[0.3, 9.0, math.nan, 0.0], mask=[True, False, True,
                                                                          False]))
    assert probe.spin_until(lambda: joints and abs(joints[-1].position[0] - 0.3) < 0.01, 10.0), \
        group.log_tail("simulator")
    last = joints[-1]
    assert list(last.name) == ["peduncle", "caudal", "pectoral_right", "pectoral_left"]
    # Unmasked (caudal) and non-finite (right fin) targets are ignored.
    assert last.position[1] == pytest.approx(0.0, abs=1e-6)
    assert last.position[2] == pytest.approx(0.0, abs=1e-6)


def test_truth_topics_are_consistent_and_clock_advances(graph):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu

    from fish_graph.qos import SENSOR_QOS, STATE_QOS

    group, probe = graph
    _start(group, "publish_clock:=true", "real_time_factor:=2.0",
           "initial_position:=[0.0, 0.0, -2.0]", "initial_rpy:=[0.0, 0.0, 0.5]")
    odom = _collect(probe, Odometry, "sim/odom", STATE_QOS)
    pressure = _collect(probe, FluidPressure, "sim/pressure", SENSOR_QOS)
    imu = _collect(probe, Imu, "sim/imu", SENSOR_QOS)
    clock = _collect(probe, Clock, "/clock", 10)
    assert probe.spin_until(lambda: len(odom) > 20 and len(pressure) > 20 and len(imu) > 20,
                            20.0), group.log_tail("simulator")
    o, p = odom[-1], pressure[-1]
    assert o.header.frame_id == "world" and o.child_frame_id == "base_link"
    depth = -o.pose.pose.position.z
    assert 1.5 < depth < 2.5
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in odom]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    # 50 Hz in simulated time, from t = 0 on. The probe may miss the first few messages, and
    # one whose queue (depth 10, 2x real time) overflowed while the test process was
    # descheduled: every interval is a whole number of periods, nearly all exactly one.
    intervals = np.diff(stamps) / 0.02
    assert np.allclose(intervals, np.round(intervals), atol=5e-5)
    assert np.mean(np.round(intervals) == 1) > 0.9
    assert stamps[0] / 0.02 == pytest.approx(round(stamps[0] / 0.02), abs=1e-6)
    # Absolute pressure from the same truth (within the motion between the two samples).
    assert p.fluid_pressure == pytest.approx(101325.0 + 1000.0 * 9.80665 * depth, abs=50.0)
    q = imu[-1].orientation
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    assert yaw == pytest.approx(0.5, abs=0.05)
    # Level, neutrally buoyant and nearly at rest: the accelerometer reads +g up (base_link).
    a = imu[-1].linear_acceleration
    assert a.z == pytest.approx(9.80665, abs=0.3)
    assert math.hypot(a.x, a.y) < 0.3
    assert clock and clock[-1].clock.sec + 1e-9 * clock[-1].clock.nanosec >= stamps[-1] - 0.05


def test_pause_and_reset_services(graph):
    from nav_msgs.msg import Odometry
    from std_srvs.srv import SetBool, Trigger

    from fish_graph.qos import STATE_QOS

    group, probe = graph
    _start(group, "publish_clock:=true", "real_time_factor:=2.0", "start_paused:=true",
           "initial_position:=[0.0, 0.0, 0.0]")
    odom = _collect(probe, Odometry, "sim/odom", STATE_QOS)
    assert probe.wait_for_node("/simulator"), group.log_tail("simulator")
    probe.spin_for(1.0)
    assert not odom, "a paused simulator published odometry"

    def call(srv_type, name, request):
        client = probe.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(request)
        assert probe.spin_until(future.done, 10.0)
        return future.result()

    assert call(SetBool, "/simulator/pause", SetBool.Request(data=False)).success
    # Started at the surface, neutrally buoyant but half out of the water: it sinks.
    assert probe.spin_until(lambda: odom and odom[-1].pose.pose.position.z < -0.05, 20.0)
    assert call(Trigger, "/simulator/reset", Trigger.Request()).success
    count = len(odom)
    assert probe.spin_until(lambda: len(odom) > count + 2, 10.0)
    assert odom[-1].pose.pose.position.z > -0.05
