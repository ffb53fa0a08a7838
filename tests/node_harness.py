"""In-process node tests: deliver messages to a node's callbacks, record what it publishes.

The node tests call the nodes' own subscription callbacks with constructed messages and
record what the nodes publish, in the test's process: no message crosses DDS, so what a
node outputs for given inputs does not depend on the machine's load. Shared by every
package's node tests (``tests`` is on pytest's path); nothing here imports rclpy at import
time.
"""


def deliver(node, topic, msg):
    """Hand ``msg`` to the callback of ``node``'s subscription on ``topic``, as its executor would.

    Parameters
    ----------
    node : rclpy.node.Node
        The node under test.
    topic : str
        Topic name, as the node subscribed to it (relative names are taken from the root).
    msg
        The message.
    """
    name = "/" + topic.lstrip("/")
    subscriptions = [s for s in node.subscriptions if s.topic_name == name]
    assert len(subscriptions) == 1, f"{node.get_name()} has no one subscription on {name}"
    subscriptions[0].callback(msg)


def record(node, topic):
    """Return a list that collects every message ``node`` publishes on ``topic``, in order.

    The node's publisher still publishes; the list sees the message objects themselves.
    """
    name = "/" + topic.lstrip("/")
    publishers = [p for p in node.publishers if p.topic_name == name]
    assert len(publishers) == 1, f"{node.get_name()} has no one publisher on {name}"
    publisher = publishers[0]
    published = []
    send = publisher.publish

    def publish(msg):
        published.append(msg)
        send(msg)

    publisher.publish = publish
    return published


class NodeHarness:
    """The nodes under test on a private context and one executor.

    Parameters
    ----------
    domain_id : int
        ROS domain of the private context.

    Attributes
    ----------
    context : rclpy.Context
        The private context.
    executor : rclpy.executors.SingleThreadedExecutor
        Runs the nodes' timers when :class:`SimClock` advances their time.
    nodes : list of rclpy.node.Node
        The nodes made by :meth:`add_node`; :meth:`close` destroys them.
    """

    def __init__(self, domain_id):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add_node(self, node_class, **parameters):
        """Make a node on the private context with parameter overrides, on the executor.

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
        """Destroy the nodes under test, the executor and the private context."""
        import rclpy

        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)
