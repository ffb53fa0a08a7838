"""heading_controller node: private-context graph tests (tail bias on joints 0 and 1).

A probe node publishes GaitState and Imu messages with synthetic header stamps; the node's
commands and states are compared with the core replay of the same stream (exactly).
"""

import math
import time

import pytest

from fish_control.core import controllers as C
from fish_control.core import gaits as G
from fish_control.core import replay as R

NS = R.NS_PER_S
T0 = 2000 * NS


def quaternion(roll, pitch, yaw):
    """(x, y, z, w) of ZYX roll, pitch, yaw (world <- body)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def stream(t_end, yaw, gait_rate=50, imu_rate=8):
    """Events (kind, ns, value) in stamp order; IMU values are (x, y, z, w) quaternions."""
    sch = G.GaitScheduler(G.forward_experiment_gait(), t0=T0 / NS)
    events = []
    for i in range(int(t_end * gait_rate)):
        ns = T0 + i * NS // gait_rate
        s = sch.step(ns / NS).state
        events.append(("gait", ns, R.GaitTick(s.cycle_index, s.period)))
    for i in range(int(t_end * imu_rate)):
        ns = T0 + i * NS // imu_rate + 1_000_000
        events.append(("measurement", ns, yaw((ns - T0) / NS)))
    return sorted(events, key=lambda e: (e[1], e[0] != "gait"))


def as_core(events):
    """Return the stream with the yaw the node extracts (the core replay's input)."""
    return [(k, ns, C.yaw_from_quaternion(*v) if k == "measurement" else v)
            for k, ns, v in events]


class Harness:
    """Private context, executor, a probe node; nodes built here are destroyed on close."""

    def __init__(self, domain_id):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.probe = self.add(rclpy.create_node("probe", context=self.context))

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.rclpy.shutdown(context=self.context)


@pytest.fixture
def harness(ros, domain_id):
    h = Harness(domain_id)
    try:
        yield h
    finally:
        h.close()



class Link:
    """Publishers of the controller's inputs and recorders of its outputs, on the probe."""

    def __init__(self, h, node):
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Float64

        from fish_graph import COMMAND_QOS, SENSOR_QOS, STATE_QOS, topics
        from fish_msgs.msg import ControllerState, GaitState, ServoCommand

        self.h, self.node = h, node
        self.Imu, self.GaitState = Imu, GaitState
        p = h.probe
        self.gait_pub = p.create_publisher(GaitState, topics.GAIT_STATE, STATE_QOS)
        self.imu_pub = p.create_publisher(Imu, topics.IMU, SENSOR_QOS)
        self.setpoint_pub = p.create_publisher(Float64, topics.HEADING_SETPOINT, COMMAND_QOS)
        self.commands, self.states = [], []
        p.create_subscription(ServoCommand, topics.HEADING_COMMAND, self.commands.append,
                              COMMAND_QOS)
        p.create_subscription(ControllerState, topics.HEADING_STATE, self.states.append,
                              STATE_QOS)
        pubs = (self.gait_pub, self.imu_pub, self.setpoint_pub)
        assert h.spin_until(lambda: all(x.get_subscription_count() > 0 for x in pubs)
                            and node.count_subscribers(topics.HEADING_COMMAND) > 0
                            and node.count_subscribers(topics.HEADING_STATE) > 0)

    def send(self, events, no_orientation=()):
        from fish_control.controller_node import time_msg

        for kind, ns, value in events:
            if kind == "gait":
                msg = self.GaitState(gait_name="forward_experiment", phase=0.0,
                                     cycle_index=value.cycle_index, period=value.period)
                msg.header.stamp = time_msg(ns)
                self.gait_pub.publish(msg)
            else:
                msg = self.Imu()
                msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = value
                if ns in no_orientation:
                    msg.orientation_covariance[0] = -1.0  # REP-145: not provided
                msg.header.stamp = time_msg(ns)
                self.imu_pub.publish(msg)
            for _ in range(3):
                self.h.executor.spin_once(timeout_sec=0.002)

    def settle(self, n):
        assert self.h.spin_until(lambda: len(self.commands) >= n and len(self.states) >= n)
        self.h.spin_for(0.1)


def make_node(h, **overrides):
    from rclpy.parameter import Parameter

    from fish_control.heading_controller_node import HeadingController

    params = [Parameter(k, value=v) for k, v in overrides.items()]
    return h.add(HeadingController(context=h.context, parameter_overrides=params))


def test_tail_bias_masked_to_joints_0_1_with_the_paper_sign_and_as_the_replay(harness):
    node = make_node(harness, setpoint=0.5)
    link = Link(harness, node)
    events = stream(3.0, lambda t: quaternion(0.05, -0.1, 0.0))  # heading 0, target 0.5 rad
    expected = R.replay(C.HeadingController(setpoint=0.5), as_core(events))
    assert len(expected) == 5
    link.send(events)
    link.settle(len(expected))
    assert len(link.commands) == len(expected) == len(link.states)
    for cmd, state, exp in zip(link.commands, link.states, expected, strict=True):
        assert list(cmd.mask) == [True, True, False, False]
        assert cmd.angle[0] == cmd.angle[1] == state.output == exp.output.output
        assert cmd.angle[2] == cmd.angle[3] == 0.0
        assert state.output < 0.0  # target counter-clockwise: negative bias (turns CCW)
        assert state.error == pytest.approx(0.5) and state.measurement == pytest.approx(0.0)
        assert state.cycle_index == exp.output.cycle_index and not state.stale
    assert link.states[0].output == pytest.approx(-0.32 * 0.5)  # kd term 0 at first update


def test_orientation_not_provided_goes_neutral_with_stale_flag(harness):
    node = make_node(harness, setpoint=-0.4)
    link = Link(harness, node)
    events = stream(3.0, lambda t: quaternion(0.0, 0.0, 0.2))
    bad = {ns for k, ns, _ in events if k == "measurement" and ns - T0 > 2 * NS}
    link.send(events, no_orientation=bad)
    assert harness.spin_until(lambda: any(s.stale for s in link.states))
    harness.spin_for(0.1)
    assert link.states[0].output > 0.0  # target clockwise: positive bias
    stale = [(c, s) for c, s in zip(link.commands, link.states, strict=True) if s.stale]
    assert len(stale) == 1
    cmd, state = stale[0]
    assert cmd.angle[0] == cmd.angle[1] == state.output == 0.0
    assert R.stamp_ns(state.header.stamp.sec, state.header.stamp.nanosec) == min(bad)
    assert node.controller.output == 0.0


def test_setpoint_topic_wraps_and_invalid_parameters_are_rejected(harness):
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    node = make_node(harness)
    link = Link(harness, node)
    link.setpoint_pub.publish(Float64(data=7.0))
    assert harness.spin_until(lambda: node.get_parameter("setpoint").value != 0.0)
    assert node.get_parameter("setpoint").value == pytest.approx(7.0 - 2 * math.pi)
    result = node.set_parameters([Parameter("output_limit", value=0.0)])[0]
    assert not result.successful and "output_limit" in result.reason
    result = node.set_parameters([Parameter("kd", value=-0.1)])[0]
    assert not result.successful
    result = node.set_parameters([Parameter("reset_integral_on_fault", value=True),
                                  Parameter("ki", value=0.05)])[0]
    assert result.successful
    assert node.get_parameter("ki").value == 0.05
