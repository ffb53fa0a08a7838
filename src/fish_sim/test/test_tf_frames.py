"""The simulator's /tf and /tf_static: REP-105's frame tree as TransformStamped messages.

Or, without tf2_msgs, a notice why not.
"""

import importlib.util
import os

import numpy as np
import pytest

from fish_sim.core import load_vehicle
from fish_sim.core.frames import LINK_FRAMES, odom_transform, robot_transforms
from fish_sim.core.links import Links
from graph_helpers import executable, graph_env, graph_probe, process_group

NOTICE = "tf2_msgs is not importable here: /tf is not published"


def test_transforms_become_stamped_messages_parent_to_child(ros):
    from builtin_interfaces.msg import Time

    from fish_sim.tf_frames import transform_stamped

    links = Links(load_vehicle(), gravity=False)
    quaternion = np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    frames = robot_transforms(links, [1.0, 2.0, -0.4], quaternion, [0.1, -0.2, 0.3, -0.3])
    messages = [transform_stamped(f, Time(sec=3, nanosec=20_000_000)) for f in frames]
    assert [(m.header.frame_id, m.child_frame_id) for m in messages] == [
        ("odom", "base_link"),
        *(("base_link", link) for link in LINK_FRAMES),
    ]
    base = messages[0].transform
    assert (base.translation.x, base.translation.y, base.translation.z) == (1.0, 2.0, -0.4)
    assert (base.rotation.z, base.rotation.w) == pytest.approx((np.sin(0.2), np.cos(0.2)))
    fin = messages[-1].transform.rotation
    # The left fin turned by its joint angle about base y.
    assert (fin.y, fin.w) == pytest.approx((np.sin(-0.15), np.cos(-0.15)))
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (3, 20_000_000) for m in messages)


@pytest.mark.slow
def test_the_simulator_publishes_tf_and_the_sensor_frames_or_says_once_why_not(
    ros, domain_id, tmp_path
):
    """``make build`` builds tf2_msgs where the wheels lack it, so /tf is on every install."""
    has_tf2 = importlib.util.find_spec("tf2_msgs") is not None
    if os.environ.get("FISH_REQUIRE_ROS") == "1":
        assert has_tf2, "tools/setup.sh builds tf2_msgs where the distribution has none"
    env = graph_env(domain_id, tmp_path / "ros_home")
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        static, dynamic, description, odometry = [], [], [], []
        from std_msgs.msg import String

        from fish_graph.qos import TF_STATIC_QOS as LATCHED

        probe.node.create_subscription(String, "/robot_description", description.append, LATCHED)
        if has_tf2:
            from tf2_msgs.msg import TFMessage

            from fish_graph.qos import STATE_QOS, TF_STATIC_QOS

            probe.node.create_subscription(TFMessage, "/tf_static", static.append, TF_STATIC_QOS)
            probe.node.create_subscription(TFMessage, "/tf", dynamic.append, STATE_QOS)
            from nav_msgs.msg import Odometry

            probe.node.create_subscription(Odometry, "/sim/odom", odometry.append, STATE_QOS)
        group.start("simulator", [executable("fish_sim", "simulator")])
        # Up once the odometry flows; by then the start-up notices are out.
        assert probe.spin_until(
            lambda: "/sim/odom" in dict(probe.node.get_topic_names_and_types()), 30
        )
        probe.spin_for(1.0)
        if has_tf2:
            assert probe.spin_until(
                lambda: static and len(dynamic) > 20 and len(odometry) > 20, 10.0
            )
        assert probe.spin_until(lambda: description, 10.0)
        topics = dict(probe.node.get_topic_names_and_types())
        log = group.log("simulator")
    # The URDF of the simulator's own vehicle, for a reader that comes later too.
    from fish_sim.urdf import robot_urdf

    assert description[0].data == robot_urdf(load_vehicle())
    if has_tf2:
        assert topics.get("/tf") == ["tf2_msgs/msg/TFMessage"]
        assert topics.get("/tf_static") == ["tf2_msgs/msg/TFMessage"]
        assert NOTICE not in log
        # REP-105's map -> odom and the sensors' frames at the body frame, all identities
        # stamped at the run's start, heard although published before the subscriber
        # matched (transient local, as tf2's static broadcaster).
        assert [(t.header.frame_id, t.child_frame_id) for t in static[0].transforms] == [
            ("map", "odom"),
            ("base_link", "imu_link"),
            ("base_link", "pressure_link"),
        ]
        for t in static[0].transforms:
            r, p = t.transform.rotation, t.transform.translation
            assert (r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.0, 1.0)
            assert (p.x, p.y, p.z) == (0.0, 0.0, 0.0)
            assert (t.header.stamp.sec, t.header.stamp.nanosec) == (0, 0)
        # The truth as perfect odometry, odom -> base_link, and the joints.
        assert [(t.header.frame_id, t.child_frame_id) for t in dynamic[-1].transforms] == [
            ("odom", "base_link"),
            *(("base_link", link) for link in LINK_FRAMES),
        ]
        # odom -> base_link is /sim/odom's pose (in map; map -> odom is the identity).
        poses = {(m.header.stamp.sec, m.header.stamp.nanosec): m.pose.pose for m in odometry}
        matched = 0
        for message in dynamic:
            body = message.transforms[0]
            pose = poses.get((body.header.stamp.sec, body.header.stamp.nanosec))
            if pose is None:
                continue
            matched += 1
            t, q = body.transform.translation, body.transform.rotation
            assert (t.x, t.y, t.z) == (pose.position.x, pose.position.y, pose.position.z)
            o = pose.orientation
            assert (q.x, q.y, q.z, q.w) == (o.x, o.y, o.z, o.w)
        assert matched > 10
        assert all(m.header.frame_id == "map" for m in odometry)
    else:
        assert "/tf" not in topics
        assert log.count(NOTICE) == 1, log


def test_map_to_odom_is_the_identity():
    transform = odom_transform()
    assert (transform.parent, transform.child) == ("map", "odom")
    assert transform.translation == pytest.approx([0.0, 0.0, 0.0])
    assert transform.rotation == pytest.approx([0.0, 0.0, 0.0, 1.0])


@pytest.mark.slow
def test_without_publish_odom_tf_the_simulator_leaves_map_to_base_link_to_an_estimator(
    ros, domain_id, tmp_path
):
    from tf2_msgs.msg import TFMessage

    from fish_graph.qos import STATE_QOS, TF_STATIC_QOS

    env = graph_env(domain_id, tmp_path / "ros_home")
    with process_group(env, tmp_path) as group, graph_probe(domain_id) as probe:
        static, dynamic = [], []
        probe.node.create_subscription(TFMessage, "/tf_static", static.append, TF_STATIC_QOS)
        probe.node.create_subscription(TFMessage, "/tf", dynamic.append, STATE_QOS)
        group.start(
            "simulator",
            [executable("fish_sim", "simulator"), "--ros-args", "-p", "publish_odom_tf:=false"],
        )
        assert probe.spin_until(lambda: static and len(dynamic) > 3, 30.0), group.log_tail(
            "simulator"
        )
    # The joints' and sensors' transforms stay; map -> odom -> base_link is the estimator's.
    for message in dynamic:
        assert [(t.header.frame_id, t.child_frame_id) for t in message.transforms] == [
            ("base_link", link) for link in LINK_FRAMES
        ]
    assert [(t.header.frame_id, t.child_frame_id) for t in static[0].transforms] == [
        ("base_link", "imu_link"),
        ("base_link", "pressure_link"),
    ]
