"""Helpers of the fish_control tests: synthetic gait-tick streams and the node harness.

:class:`NodeHarness` spins the nodes under test and a probe node on one executor of a
private context (the ``harness`` fixture of ``conftest.py``); :class:`ControllerLink` talks
to a cycle-averaged controller node through that probe. Nothing here imports rclpy at import
time, so the pure tests that use :func:`gait_ticks` run without the workspace.
"""

from fish_control.core import gaits, replay
from graph_helpers import GraphProbe


def gait_ticks(t0_ns, t_end, rate):
    """Return the gait events of a scheduler of the forward experiment gait.

    Parameters
    ----------
    t0_ns : int
        Stamp of the first tick and time origin of the scheduler, ns.
    t_end : float
        Length of the stream, s.
    rate : int
        Tick rate, Hz.

    Returns
    -------
    list of tuple
        ``("gait", stamp_ns, GaitTick)`` events in stamp order.
    """
    scheduler = gaits.GaitScheduler(gaits.forward_experiment_gait(), t0=t0_ns / replay.NS_PER_S)
    events = []
    for i in range(int(t_end * rate)):
        ns = t0_ns + i * replay.NS_PER_S // rate
        state = scheduler.step(ns / replay.NS_PER_S).state
        events.append(("gait", ns, replay.GaitTick(state.cycle_index, state.period)))
    return events


class NodeHarness(GraphProbe):
    """A probe node and the nodes under test on one executor of a private context.

    Parameters
    ----------
    domain_id : int
        ROS domain of the private context.

    Attributes
    ----------
    probe : rclpy.node.Node
        The probe node, which publishes the inputs and records the outputs.
    nodes : list of rclpy.node.Node
        The nodes made by :meth:`add_node`; :meth:`close` destroys them.
    """

    poll_interval = 0.01

    def __init__(self, domain_id):
        super().__init__(domain_id, name="probe")
        self.probe = self.node
        self.nodes = []

    def add_node(self, node_class, **parameters):
        """Make a node on the private context with parameter overrides and spin it too.

        Parameters
        ----------
        node_class : type
            An ``rclpy.node.Node`` subclass taking ``context`` and ``parameter_overrides``.
        **parameters
            Parameter name -> value overrides.

        Returns
        -------
        rclpy.node.Node
            The node.
        """
        from rclpy.parameter import Parameter

        overrides = [Parameter(name, value=value) for name, value in parameters.items()]
        node = node_class(context=self.context, parameter_overrides=overrides)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self):
        """Destroy the nodes under test, then the probe node and the private context."""
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        super().close()


class ControllerLink:
    """Publishers of a cycle-averaged controller node's inputs and recorders of its outputs.

    The constructor waits until the node and the probe are connected both ways; subclasses
    say how a measurement event becomes a message (:meth:`measurement_message`).

    Parameters
    ----------
    harness : NodeHarness
        Harness of the node; the link lives on its probe.
    node : fish_control.controller_node.CycleControllerNode
        The controller node.
    measurement : tuple
        (message type, topic) of the node's measurement input.
    setpoint_topic, command_topic, state_topic : str
        The node's other topics.

    Attributes
    ----------
    gait_pub, measurement_pub, setpoint_pub : rclpy.publisher.Publisher
        Publishers of the node's inputs.
    commands, states : list
        ``ServoCommand`` and ``ControllerState`` messages received, in arrival order.
    """

    def __init__(self, harness, node, measurement, setpoint_topic, command_topic,
                 state_topic):
        from std_msgs.msg import Float64

        from fish_graph import topics
        from fish_graph.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS
        from fish_msgs.msg import ControllerState, GaitState, ServoCommand

        self.harness, self.node = harness, node
        self.GaitState = GaitState
        self.measurement_type, measurement_topic = measurement
        probe = harness.probe
        self.gait_pub = probe.create_publisher(GaitState, topics.GAIT_STATE, STATE_QOS)
        self.measurement_pub = probe.create_publisher(self.measurement_type, measurement_topic,
                                                      SENSOR_QOS)
        self.setpoint_pub = probe.create_publisher(Float64, setpoint_topic, COMMAND_QOS)
        self.commands, self.states = [], []
        probe.create_subscription(ServoCommand, command_topic, self.commands.append,
                                  COMMAND_QOS)
        probe.create_subscription(ControllerState, state_topic, self.states.append,
                                  STATE_QOS)
        pubs = (self.gait_pub, self.measurement_pub, self.setpoint_pub)
        assert harness.spin_until(lambda: all(x.get_subscription_count() > 0 for x in pubs)
                                  and node.count_subscribers(command_topic) > 0
                                  and node.count_subscribers(state_topic) > 0)

    def measurement_message(self, ns, value, **options):
        """Return the unstamped measurement message of the event (``ns``, ``value``)."""
        raise NotImplementedError

    def send(self, events, **options):
        """Publish stamped events, spinning the executor a little after each one.

        Parameters
        ----------
        events : iterable of tuple
            (kind, stamp_ns, value): ``"gait"`` events carry a ``GaitTick``, the others a
            measurement value.
        **options
            Passed to :meth:`measurement_message`.
        """
        from fish_control.controller_node import time_msg

        for kind, ns, value in events:
            if kind == "gait":
                msg = self.GaitState(gait_name="forward_experiment", phase=0.0,
                                     cycle_index=value.cycle_index, period=value.period)
                publisher = self.gait_pub
            else:
                msg = self.measurement_message(ns, value, **options)
                publisher = self.measurement_pub
            msg.header.stamp = time_msg(ns)
            publisher.publish(msg)
            for _ in range(3):
                self.harness.executor.spin_once(timeout_sec=0.002)

    def settle(self, count):
        """Spin until ``count`` commands and states arrived, then 0.1 s more."""
        assert self.harness.spin_until(lambda: len(self.commands) >= count
                                       and len(self.states) >= count)
        self.harness.spin_for(0.1)
