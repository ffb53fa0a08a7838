"""The robot's frame tree as ``geometry_msgs/TransformStamped`` messages, for ``/tf``.

The frames are REP-105's (https://www.ros.org/reps/rep-0105.html, :mod:`fish_sim.core.frames`).
On ``/tf``: ``odom -> base_link`` (the truth as perfect odometry, unless a state estimator
takes the chain from ``map`` over) and the links at the joint angles,
:func:`fish_sim.core.frames.robot_transforms` (the simulator's own kinematics), so that RViz
draws the robot's frames. On ``/tf_static``: ``map -> odom``
(:func:`fish_sim.core.frames.odom_transform`, the identity, with the truth as odometry) and
the sensors' fixed frames (:func:`fish_sim.core.frames.sensor_transforms`). A distribution has
``tf2_msgs``; where the PyPI wheels lack it, ``tools/setup.sh`` builds it from its
definition (``tools/interfaces``).
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped

from fish_sim.core.frames import Transform


def transform_stamped(transform: Transform, stamp: Time) -> TransformStamped:
    """Return one transform as a message: ``header.frame_id`` the parent, at ``stamp``."""
    message = TransformStamped()
    message.header.stamp = stamp
    message.header.frame_id = transform.parent
    message.child_frame_id = transform.child
    t, q = message.transform.translation, message.transform.rotation
    t.x, t.y, t.z = (float(v) for v in transform.translation)
    q.x, q.y, q.z, q.w = (float(v) for v in transform.rotation)
    return message
