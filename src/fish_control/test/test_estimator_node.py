"""estimator node: the compass, depth and late acoustic fixes in, odometry/filtered out.

Messages with synthetic stamps go straight to the node's callbacks (node_harness.deliver);
what it publishes is recorded. The fish swims east at 0.25 m/s while the node is told 0.2:
the fixes, each arriving 1.3 s after its ping, pull the estimate onto the truth and the
correction state learns the missing 0.05 m/s.
"""

import math

import numpy as np
import pytest

from fish_graph import topics
from node_harness import deliver, record

pytestmark = pytest.mark.ros

SPEED = 0.25  # m/s, the truth


def _stamp(message, t):
    from builtin_interfaces.msg import Time

    message.header.stamp = Time(sec=int(t), nanosec=round((t - int(t)) * 1e9))
    return message


def _imu(t, yaw=0.0):
    from sensor_msgs.msg import Imu

    message = _stamp(Imu(), t)
    message.orientation.z, message.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    message.orientation_covariance = [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 3e-4]
    return message


def _fix(t, x, y):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    message = _stamp(PoseWithCovarianceStamped(), t)
    message.header.frame_id = "map"
    message.pose.pose.position.x, message.pose.pose.position.y = x, y
    covariance = [0.0] * 36
    covariance[0] = covariance[7] = 0.3**2
    message.pose.covariance = covariance
    return message


def test_fixes_pull_the_estimate_onto_the_truth_and_the_speed_error_is_learnt(harness):
    from fish_control.estimator_node import ODOMETRY_TOPIC, Estimator
    from fish_msgs.msg import Depth

    node = harness.add_node(
        Estimator, cruise_speed=0.2, initial_position=[1.0, -1.0], initial_position_std=2.0
    )
    published = record(node, ODOMETRY_TOPIC)
    rng = np.random.default_rng(1)
    deliver(node, topics.DEPTH, _stamp(Depth(depth=0.4, variance=1e-4), 0.0))
    late = []
    for k in range(8 * 120):  # the compass at 8 Hz for 120 s
        t = k / 8.0
        deliver(node, topics.IMU, _imu(t))
        if k % 8 == 0:  # a ping each second, its fix 1.3 s later
            late.append((t + 1.3, _fix(t, SPEED * t + rng.normal(0, 0.3), rng.normal(0, 0.3))))
        while late and late[0][0] <= t:
            deliver(node, "acoustic_fix", late.pop(0)[1])
    last = published[-1]
    t = 119 * 1.0 + 7 / 8.0
    assert last.header.frame_id == "map" and last.child_frame_id == "base_link"
    p = last.pose.pose.position
    sigma_x = math.sqrt(last.pose.covariance[0])
    assert abs(p.x - SPEED * t) < 3 * sigma_x and sigma_x < 0.3
    assert abs(p.y) < 3 * math.sqrt(last.pose.covariance[7])
    assert p.z == pytest.approx(-0.4) and last.pose.covariance[14] == pytest.approx(1e-4)
    assert last.twist.twist.linear.x == pytest.approx(SPEED, abs=0.02)
    assert last.pose.covariance[35] == pytest.approx(3e-4)  # the compass's yaw variance
    assert node._estimator.filter.accepted > 100


def test_an_outlier_fix_is_refused_and_counted(harness):
    from fish_control.estimator_node import Estimator

    node = harness.add_node(Estimator, cruise_speed=0.25, initial_position_std=0.5)
    for k in range(40):
        deliver(node, topics.IMU, _imu(k / 8.0))
    deliver(node, "acoustic_fix", _fix(4.0, 50.0, 0.0))
    sent = record(node, topics.DIAGNOSTICS)
    node._publish_diagnostics()
    status = {kv.key: kv.value for kv in sent[-1].status[0].values}
    assert status["fixes_rejected_outliers"] == "1" and status["fixes_taken"] == "0"


def test_on_tf_map_to_odom_and_odom_to_base_link_compose_to_the_estimate(harness):
    from fish_control.estimator_node import ODOMETRY_TOPIC, Estimator
    from fish_msgs.msg import Depth

    try:
        import tf2_msgs.msg  # noqa: F401
    except ImportError:
        # Said once, at start; the estimate still goes out on odometry/filtered.
        node = harness.add_node(Estimator, publish_tf=True)
        assert node._tf is None
        assert not any(p.topic_name == "/tf" for p in node.publishers)
        published = record(node, ODOMETRY_TOPIC)
        deliver(node, topics.IMU, _imu(0.0, yaw=0.3))
        assert len(published) == 1
        return
    node = harness.add_node(
        Estimator, publish_tf=True, cruise_speed=0.2, initial_position=[2.0, 3.0]
    )
    transforms = record(node, "/tf")
    estimates = record(node, ODOMETRY_TOPIC)
    deliver(node, topics.DEPTH, _stamp(Depth(depth=0.4), 0.0))
    for k in range(41):  # 5 s east at 8 Hz, then a fix 1 m ahead of the estimate
        deliver(node, topics.IMU, _imu(k / 8.0, yaw=0.3))
    deliver(node, "acoustic_fix", _fix(5.0, 2.0 + 1.0 * math.cos(0.3) + 1.0, 3.0 + 0.3))
    deliver(node, topics.IMU, _imu(41 / 8.0, yaw=0.3))

    def tree(message):
        return {(t.header.frame_id, t.child_frame_id): t.transform for t in message.transforms}

    for message, estimate in zip(transforms, estimates, strict=True):
        frames = tree(message)
        assert set(frames) == {("map", "odom"), ("odom", "base_link")}
        offset, body = frames[("map", "odom")], frames[("odom", "base_link")]
        assert (offset.rotation.x, offset.rotation.y, offset.rotation.z) == (0.0, 0.0, 0.0)
        assert body.rotation.z == pytest.approx(math.sin(0.15))
        p = estimate.pose.pose.position
        composed = [getattr(offset.translation, a) + getattr(body.translation, a) for a in "xyz"]
        assert composed == pytest.approx([p.x, p.y, p.z], abs=1e-12)
    first, before, after = (tree(transforms[k]) for k in (0, -2, -1))
    # At the start map -> odom is the identity and the body sits at the first estimate.
    t = first[("odom", "base_link")].translation
    assert (t.x, t.y, t.z) == pytest.approx((2.0, 3.0, -0.4))
    assert first[("map", "odom")].translation.x == 0.0
    # The fix moved the estimate: all of it went into map -> odom, none into the odometry.
    assert estimates[-1].pose.pose.position.x - estimates[-2].pose.pose.position.x > 0.3

    def xy(frames, key):
        return np.array([frames[key].translation.x, frames[key].translation.y])

    step = np.linalg.norm(xy(after, ("odom", "base_link")) - xy(before, ("odom", "base_link")))
    assert step == pytest.approx(0.2 / 8.0, rel=0.2)
    assert np.linalg.norm(xy(after, ("map", "odom")) - xy(before, ("map", "odom"))) > 0.3
