"""How the stack's nodes keep executor wakes few: QoS-event handlers, timer-taken topics.

By default rclpy gives every publisher and every subscription two event handlers
(incompatible QoS, incompatible type). Each one is a waitable that the executor adds to
its wait set on every wake; measured here that costs about 0.02 ms of CPU per handler per
wake, a third of a small node's CPU per message. The stack keeps the handler that catches a
misconfiguration: a subscription's warning about a publisher with incompatible QoS.
Publishers get none, because the subscriber on the other side reports the same mismatch
(``ros2 topic echo`` does too). Nodes get both defaults from the :class:`StackEvents`
mixin.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import qos_policy_name_from_kind

if TYPE_CHECKING:
    from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo
    from rclpy.lifecycle import LifecycleNode
    from rclpy.node import Node
    from rclpy.publisher import Publisher
    from rclpy.qos import QoSProfile
    from rclpy.subscription import Subscription

    # The base of the stack's node mixins (here and fish_graph.node_main): their methods
    # call the node class's own, so for the checker a mixin is a node (the lifecycle one,
    # which has both publishers' factories); at run time it has no base.
    NodeMixinBase = LifecycleNode
else:
    NodeMixinBase = object

PUBLISHER_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)


def subscription_events(node: Node, topic: str) -> SubscriptionEventCallbacks:
    """Event callbacks for one subscription: a warning on an incompatible publisher.

    Parameters
    ----------
    node : rclpy.node.Node
        Node whose logger reports the mismatch.
    topic : str
        Topic name as subscribed, for the message.

    Returns
    -------
    rclpy.event_handler.SubscriptionEventCallbacks
        Pass as ``event_callbacks`` to ``create_subscription``.
    """
    logger = node.get_logger()

    def warn(event: QoSRequestedIncompatibleQoSInfo) -> None:
        logger.warning(
            f"a publisher on {topic} offers an incompatible QoS, so nothing from it is "
            f"received (last incompatible policy: "
            f"{qos_policy_name_from_kind(event.last_policy_kind)})"
        )

    return SubscriptionEventCallbacks(incompatible_qos=warn, use_default_callbacks=False)


class StackEvents(NodeMixinBase):
    """Node mixin: the stack's QoS-event handlers by default (``class N(StackEvents, Node)``).

    ``create_publisher`` and a lifecycle node's ``create_lifecycle_publisher`` (which calls
    ``Node.create_publisher`` itself) default to :data:`PUBLISHER_EVENTS`,
    ``create_subscription`` to :func:`subscription_events`; an explicit ``event_callbacks``
    still wins.
    """

    def create_publisher(
        self, *args: Any, event_callbacks: PublisherEventCallbacks | None = None, **kwargs: Any
    ) -> Publisher:
        """``Node.create_publisher`` without QoS-event handlers unless given."""
        return super().create_publisher(
            *args, event_callbacks=event_callbacks or PUBLISHER_EVENTS, **kwargs
        )

    def create_lifecycle_publisher(
        self, *args: Any, event_callbacks: PublisherEventCallbacks | None = None, **kwargs: Any
    ) -> Publisher:
        """``LifecycleNode.create_lifecycle_publisher``, the same default."""
        # LifecycleNode.create_lifecycle_publisher is unannotated; it returns a
        # LifecyclePublisher (a Publisher).
        publisher: Publisher = super().create_lifecycle_publisher(  # type: ignore[no-untyped-call]
            *args, event_callbacks=event_callbacks or PUBLISHER_EVENTS, **kwargs
        )
        return publisher

    def create_subscription(
        self,
        msg_type: Any,
        topic: str,
        *args: Any,
        event_callbacks: SubscriptionEventCallbacks | None = None,
        **kwargs: Any,
    ) -> Subscription:
        """``Node.create_subscription`` with only the incompatible-QoS warning unless given."""
        if event_callbacks is None:
            event_callbacks = subscription_events(self, topic)
        return super().create_subscription(
            msg_type, topic, *args, event_callbacks=event_callbacks, **kwargs
        )


class TakenOnTimer(CallbackGroup):
    """A callback group the executor never waits on: its node takes the messages itself.

    rclpy costs about 1 ms of CPU per executor wake on this class of machine. A subscription
    whose messages are only needed at the node's own tick (the recorder's topics) joins this
    group and is emptied with :func:`take_queued` from that tick, instead of waking the
    executor once per message. Its callback is never run.
    """

    def can_execute(self, entity: Any) -> bool:
        """Never: the executor leaves these entities out of its wait set."""
        return False

    def beginning_execution(self, entity: Any) -> bool:
        """Refuse; not reached, since :meth:`can_execute` is always False."""
        return False

    def ending_execution(self, entity: Any) -> None:
        """Nothing to release."""


def create_taken_subscription(
    node: Node, msg_type: Any, topic: str, qos: QoSProfile, raw: bool = False
) -> Subscription:
    """Subscribe in a :class:`TakenOnTimer` group; empty it with :func:`take_queued`.

    The subscription has no QoS-event handlers: in this group they would never run. Use it
    where the subscriber's QoS is chosen to match every publisher, as the recorder's is.

    Parameters
    ----------
    node : rclpy.node.Node
    msg_type : type
        Message class.
    topic : str
    qos : rclpy.qos.QoSProfile
        Its depth bounds what may queue between two takes.
    raw : bool
        Whether :func:`take_queued` will take serialized bytes (stated for readers only).

    Returns
    -------
    rclpy.subscription.Subscription
    """
    return node.create_subscription(
        msg_type,
        topic,
        _never_called,
        qos,
        raw=raw,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
        callback_group=TakenOnTimer(),
    )


def take_queued(subscription: Subscription, raw: bool = False) -> Iterator[tuple[Any, Any]]:
    """Take every message queued on ``subscription``, oldest first.

    Parameters
    ----------
    subscription : rclpy.subscription.Subscription
        A subscription of a :class:`TakenOnTimer` group.
    raw : bool
        Serialized bytes instead of message objects.

    Yields
    ------
    tuple
        ``(message, info)``; ``info`` is rmw's message info (``source_timestamp``,
        ``received_timestamp`` in ns).
    """
    # Jazzy's Python API has no take outside an executor: this is the call rclpy's own
    # executor and ``rclpy.wait_for_message`` make on the subscription's public handle.
    while (taken := subscription.handle.take_message(subscription.msg_type, raw)) is not None:
        yield taken


def _never_called(message: Any) -> None:
    # A TakenOnTimer subscription's callback: the executor never runs it.
    raise AssertionError("a subscription taken on a timer had its callback run")
