"""depth_controller node: private-context graph tests and one test of the installed process.

A probe node publishes GaitState and Depth messages with synthetic header stamps (the node
uses stamps only, never its receive time), and the published commands and states are
compared with the core replay of the same stream, which must agree exactly.
"""

import math

import pytest

from control_helpers import ControllerLink, gait_ticks
from fish_control.core import controllers, gaits, replay

NS = replay.NS_PER_S
T0 = 1000 * NS  # stamp origin of the synthetic streams


def stream(t_end, depth, gait_rate=50, depth_rate=20, start=0.0, stop=None):
    """Events (kind, ns, value) in stamp order: gait ticks of a scheduler, depth samples."""
    events = gait_ticks(T0, t_end, gait_rate)
    for i in range(int(t_end * depth_rate)):
        ns = T0 + i * NS // depth_rate + 3_000_000
        t = (ns - T0) / NS
        if t >= start and (stop is None or t < stop):
            events.append(("measurement", ns, depth(t)))
    return sorted(events, key=lambda e: (e[1], e[0] != "gait"))


class Link(ControllerLink):
    """The depth controller's link: Depth measurements, depth topics."""

    def __init__(self, harness, node):
        from fish_graph import topics
        from fish_msgs.msg import Depth

        super().__init__(harness, node, (Depth, topics.DEPTH), topics.DEPTH_SETPOINT,
                         topics.DEPTH_COMMAND, topics.DEPTH_STATE)

    def measurement_message(self, ns, value):
        return self.measurement_type(depth=float(value))


def make_node(harness, **parameters):
    from fish_control.depth_controller_node import DepthController

    return harness.add_node(DepthController, **parameters)


def test_fin_commands_at_cycle_boundaries_masked_signed_and_as_the_replay(harness):
    node = make_node(harness)
    link = Link(harness, node)
    events = stream(3.0, lambda t: 0.50)  # 12 cm too deep
    expected = replay.replay(controllers.DepthController(), events)
    assert len(expected) == 5
    link.send(events)
    link.settle(len(expected))
    assert len(link.commands) == len(expected) == len(link.states)
    first_tick = {}
    for kind, ns, tick in events:
        if kind == "gait":
            first_tick.setdefault(tick.cycle_index, ns)
    for cmd, state, exp in zip(link.commands, link.states, expected, strict=True):
        out = exp.output
        assert list(cmd.mask) == [False, False, True, True]
        assert cmd.angle[0] == cmd.angle[1] == 0.0
        assert cmd.angle[2] == cmd.angle[3] == out.output == state.output  # bit for bit
        assert out.output < 0.0  # too deep: leading edge up = negative right-handed angle
        assert (replay.header_stamp_ns(cmd) == replay.header_stamp_ns(state) == exp.stamp_ns
                == first_tick[out.cycle_index])
        assert state.cycle_index == out.cycle_index
        assert state.averaged_error == out.averaged_error
        assert state.error == pytest.approx(0.12) and state.setpoint == 0.38
        assert state.measurement == 0.5 and not state.stale and not state.saturated
    # first update: the paper's law in deg, kd term 0, integral e * T
    e, period = 0.12, gaits.forward_experiment_gait().period
    assert math.degrees(link.states[0].output) == pytest.approx(-(78.7 * e + 7.87 * e * period))


def test_saturates_at_40_deg_and_goes_neutral_with_stale_flag(harness):
    node = make_node(harness)
    link = Link(harness, node)
    events = stream(4.0, lambda t: 2.0, stop=2.5)  # 1.6 m too deep, then the sensor stops
    expected = replay.replay(controllers.DepthController(), events)
    link.send(events)
    link.settle(len(expected))
    assert [s.output for s in link.states] == [e.output.output for e in expected]
    active = [s for s in link.states if not s.stale]
    assert active and all(s.saturated for s in active)
    assert all(math.degrees(s.output) == pytest.approx(-40.0) for s in active)
    stale = [(c, s) for c, s in zip(link.commands, link.states, strict=True) if s.stale]
    assert len(stale) == 1
    cmd, state = stale[0]
    assert cmd.angle[2] == cmd.angle[3] == state.output == 0.0 and not state.saturated
    last_depth = max(ns for kind, ns, _ in events if kind == "measurement")
    assert 0.5 * NS < replay.header_stamp_ns(state) - last_depth <= 0.5 * NS + NS // 50


def test_setpoint_topic_and_parameter_validation(harness):
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    node = make_node(harness)
    link = Link(harness, node)
    link.setpoint_pub.publish(Float64(data=0.6))
    assert harness.spin_until(lambda: node.get_parameter("setpoint").value == 0.6)
    link.setpoint_pub.publish(Float64(data=-1.0))  # above the surface: rejected
    link.setpoint_pub.publish(Float64(data=float("nan")))
    harness.spin_for(0.3)
    assert node.get_parameter("setpoint").value == 0.6
    result = node.set_parameters([Parameter("fin_limit", value=0.0)])[0]
    assert not result.successful and "fin_limit" in result.reason and "deg" in result.reason
    result = node.set_parameters([Parameter("output_sign", value=0.5)])[0]
    assert not result.successful and "+1 or -1" in result.reason
    result = node.set_parameters([Parameter("kp", value=2000.0)])[0]
    assert not result.successful  # outside the descriptor range (deg/m)
    assert node.set_parameters([Parameter("fin_limit", value=20.0)])[0].successful
    # the change reaches the core as a stamped configuration event
    events = stream(3.0, lambda t: 2.0)
    link.send(events)
    link.settle(1)
    assert math.degrees(link.states[-1].output) == pytest.approx(-20.0)
    assert link.states[-1].setpoint == 0.6
    assert node.controller.pid.output_limit == pytest.approx(math.radians(20.0))


def test_installed_process_with_defaults_answers_depth_and_gait_states(ros, env, domain_id,
                                                                        tmp_path):
    from fish_control.controller_node import time_msg
    from fish_graph import topics
    from fish_graph.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS
    from fish_msgs.msg import Depth, GaitState, ServoCommand
    from graph_helpers import executable, graph_probe, process_group

    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        group.start("depth", [executable("fish_control", "depth_controller")])
        commands = []
        probe.node.create_subscription(ServoCommand, topics.DEPTH_COMMAND, commands.append,
                                       COMMAND_QOS)
        gait_pub = probe.node.create_publisher(GaitState, topics.GAIT_STATE, STATE_QOS)
        depth_pub = probe.node.create_publisher(Depth, topics.DEPTH, SENSOR_QOS)
        assert probe.spin_until(
            lambda: gait_pub.get_subscription_count() > 0
            and depth_pub.get_subscription_count() > 0
            and probe.node.count_publishers(topics.DEPTH_COMMAND) > 0, timeout=20.0), \
            group.log_tail("depth")
        for kind, ns, value in stream(3.0, lambda t: 0.6):
            if kind == "gait":
                msg = GaitState(gait_name="forward", cycle_index=value.cycle_index,
                                period=value.period)
                msg.header.stamp = time_msg(ns)
                gait_pub.publish(msg)
            else:
                msg = Depth(depth=value)
                msg.header.stamp = time_msg(ns)
                depth_pub.publish(msg)
            probe.executor.spin_once(timeout_sec=0.003)
        assert probe.spin_until(lambda: commands, timeout=10.0), group.log_tail("depth")
        assert list(commands[0].mask) == [False, False, True, True]
        assert commands[0].angle[2] == commands[0].angle[3] < 0.0  # too deep: leading edge up
        assert group.interrupt("depth") == 0, group.log_tail("depth")
