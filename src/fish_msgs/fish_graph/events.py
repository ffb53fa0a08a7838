"""QoS-event handlers of the stack's publishers and subscriptions.

By default rclpy gives every publisher and every subscription two event handlers
(incompatible QoS, incompatible type). Each one is a waitable that the executor adds to
its wait set on every wake; measured here that costs about 0.02 ms of CPU per handler per
wake, a third of a small node's CPU per message. The stack keeps the handler that catches a
misconfiguration: a subscription's warning about a publisher with incompatible QoS.
Publishers get none, because the subscriber on the other side reports the same mismatch
(``ros2 topic echo`` does too).
"""

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import qos_policy_name_from_kind

PUBLISHER_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)


def subscription_events(node, topic):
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

    def warn(event):
        logger.warning(
            f"a publisher on {topic} offers an incompatible QoS, so nothing from it is "
            f"received (last incompatible policy: "
            f"{qos_policy_name_from_kind(event.last_policy_kind)})")

    return SubscriptionEventCallbacks(incompatible_qos=warn, use_default_callbacks=False)
