"""State estimator node: where the fish is, from its compass, its depth gauge and acoustic fixes.

``ros2 run fish_control estimator`` runs the position filter of
:mod:`fish_control.core.position_filter` on the robot's own measurements:

* ``imu`` (``sensor_msgs/Imu``, the compass driver's attitude, ENU): each message
  dead-reckons the estimate to its stamp along the previous message's yaw (the inputs held
  over the interval, as the filter assumes), at the gait's cycle-averaged forward speed
  ``cruise_speed`` (m/s; the filter's correction state learns what it gets wrong);
* ``acoustic_fix`` (``geometry_msgs/PoseWithCovarianceStamped``, the USBL driver's, map
  frame, stamped with the ping time): a fix, taken at its own time however late it arrives;
* ``depth`` (``fish_msgs/Depth``, m positive down): the estimate's z (-depth) and its
  variance, measured directly.

It publishes, at every compass message, ``nav_msgs/Odometry`` on ``odometry/filtered``
(robot_localization's topic and conventions, REP-105): ``header.frame_id`` the map frame,
``child_frame_id`` ``base_link``, the pose (x, y from the filter, z = -depth, the compass's
orientation) with its 6 x 6 covariance (x, y and their cross term from the filter, z from
the depth's variance, the rotations from the compass's), and the twist in ``base_link``
(forward speed ``cruise_speed`` plus the correction, with its variance). A fix refused by
the filter (an outlier beyond the gate, one older than the history) is counted on
``/diagnostics``, as are those taken.

With ``publish_tf`` it owns the REP-105 chain on ``/tf`` (robot_localization's two-filter
pattern, :mod:`fish_control.core.estimator`): ``odom -> base_link`` is its dead-reckoned
odometry, continuous, and ``map -> odom`` the fixes' correction, so that the two compose to
the estimate. The simulator then publishes neither (``publish_odom_tf: false``).
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu

from fish_control.core.estimator import EstimatorSettings, PositionEstimator
from fish_control.core.position_filter import FilterSettings
from fish_control.core.stamp_merge import CountedArrivals, StampMerge
from fish_graph import topics
from fish_graph.lockstep_report import LockstepReporter
from fish_graph.node_main import run_node
from fish_graph.params import declare
from fish_graph.qos import LOCKSTEP_QOS, OUTPUT_QOS, PROGRESS_QOS, SENSOR_QOS, STATE_QOS
from fish_graph.rotations import yaw_from_quaternion
from fish_graph.stamps import header_stamp_ns, ns_to_seconds, time_msg
from fish_graph.take import take_waiting
from fish_msgs.msg import Depth, LockstepProgress

__all__ = ["Estimator"]

#: Lockstep: the role of each source, its default driver and what it measures.
LOCKSTEP_ROLES = (
    ("compass", "hmr3300_driver", "compass (imu)"),
    ("depth", "pdcr4010_driver", "depth gauge (depth)"),
    ("fix", "usbl_driver", "acoustic fixes (acoustic_fix)"),
)
#: Lockstep: the order of one stamp's readings, as the headless loop takes a tick's.
COMPASS_RANK, DEPTH_RANK, FIX_RANK = 0, 1, 2
ODOMETRY_TOPIC = topics.ODOMETRY_FILTERED
FIX_TOPIC = topics.ACOUSTIC_FIX


class Estimator(Node):
    """The position filter on the compass, depth and acoustic fixes; see the module docstring.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("estimator", **kwargs)
        self._sources: dict[str, str] = {}
        self._estimator = PositionEstimator(self._declare_settings())
        d = self._declare
        self._map_frame = d("map_frame", "map", "Frame of the estimate (REP-105)")
        self._body_frame = d("body_frame", "base_link", "Body frame (REP-105)")
        self._odom_frame = d("odom_frame", "odom", "Odometry frame of /tf (REP-105)")
        self._tf = self._create_tf(
            d(
                "publish_tf",
                False,
                "Publish map_frame -> odom_frame (the fixes' correction) and odom_frame -> "
                "body_frame (the dead-reckoned odometry) on /tf; set the simulator's "
                "publish_odom_tf false",
            )
        )
        self._depth_variance = 1e6  # m^2, until a depth reading
        self._imu: Imu | None = None  # the latest compass message taken
        self._merge = self._declare_lockstep()
        inputs = LOCKSTEP_QOS if self._merge is not None else SENSOR_QOS
        self._odometry = self.create_publisher(Odometry, ODOMETRY_TOPIC, OUTPUT_QOS)
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        # By role: a source's progress takes what its subscription holds first.
        self._inputs = {
            "compass": (
                self._on_imu,
                self.create_subscription(Imu, topics.IMU, self._on_imu, inputs),
            ),
            "depth": (
                self._on_depth,
                self.create_subscription(Depth, topics.DEPTH, self._on_depth, inputs),
            ),
            "fix": (
                self._on_fix,
                self.create_subscription(
                    PoseWithCovarianceStamped, FIX_TOPIC, self._on_fix, inputs
                ),
            ),
        }
        if self._merge is not None:
            self._create_lockstep_io()
        self.create_timer(
            1.0, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _declare_settings(self) -> EstimatorSettings:
        """Declare the filter's start and noise parameters; return the settings they give."""
        d = self._declare
        start_from = EstimatorSettings()
        self._speed = d(
            "cruise_speed",
            start_from.cruise_speed,
            "The gait's cycle-averaged forward speed, m/s (0: unknown, learnt from the fixes)",
            (0.0, 5.0),
        )
        start = d(
            "initial_position",
            list(start_from.initial_position),
            "First estimate of x, y, map ENU, m",
        )
        position_std = d(
            "initial_position_std",
            start_from.initial_position_std,
            "Its standard deviation, m",
            (1e-3, 1e4),
        )
        speed_std = d(
            "initial_speed_std",
            start_from.initial_speed_std,
            "Standard deviation of the speed's correction before any fix, m/s",
            (1e-4, 10.0),
        )
        return EstimatorSettings(
            cruise_speed=self._speed,
            initial_position=(float(start[0]), float(start[1])),
            initial_position_std=position_std,
            initial_speed_std=speed_std,
            filter=self._declare_noise(),
        )

    def _declare_noise(self) -> FilterSettings:
        """Declare the filter's noise model and memory; return the settings."""
        d = self._declare
        noise = FilterSettings()
        yaw_std = d(
            "yaw_std_deg",
            math.degrees(noise.sigma_psi),
            "The compass's yaw error, deg (the HMR3300's heading accuracy)",
            (0.01, 45.0),
        )
        return FilterSettings(
            sigma_psi=math.radians(yaw_std),
            sigma_u=d(
                "speed_noise", noise.sigma_u, "Error of the cycle-averaged speed, m/s", (0.0, 10.0)
            ),
            q_current=d(
                "current_noise", noise.q_current, "Current random walk, m^2/s^3", (0.0, 10.0)
            ),
            q_bias=d(
                "speed_bias_noise",
                noise.q_bias,
                "Speed correction random walk, m^2/s^3",
                (0.0, 10.0),
            ),
            drift_std=d(
                "drift_std",
                noise.drift_std,
                "Stationary standard deviation of the drift angle (course - heading), rad",
                (1e-4, 1.5),
            ),
            drift_time=d(
                "drift_time",
                noise.drift_time,
                "Correlation time of the drift angle, s",
                (0.01, 1e4),
            ),
            gate=d(
                "fix_gate",
                noise.gate,
                "Largest normalised innovation squared "
                "of a fix taken (chi^2, 2 degrees of freedom)",
                (1.0, 1e6),
            ),
            history=d(
                "fix_history", noise.history, "Fixes older than this are refused, s", (1.0, 3600.0)
            ),
        )

    def _declare(
        self,
        name: str,
        default: Any,
        description: str,
        value_range: tuple[float, float] | None = None,
    ) -> Any:
        return declare(
            self, name, default, description + " [read at start]", value_range, read_only=True
        )

    def _create_tf(self, wanted: bool) -> Any:
        """Return the ``/tf`` publisher and message class, or None (off, or no tf2_msgs)."""
        if not wanted:
            return None
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.get_logger().info(
                "tf2_msgs is not importable here: the estimate is not published on /tf "
                "(odometry/filtered and the live view carry it)"
            )
            return None
        return TFMessage, self.create_publisher(TFMessage, topics.TF, STATE_QOS)

    def _publish_tf(self, message: Odometry) -> None:
        """Publish ``map -> odom`` and ``odom -> base_link``, composing to the estimate."""
        from geometry_msgs.msg import TransformStamped

        tf_message, publisher = self._tf
        offset, odometry = self._estimator.map_to_odom(), self._estimator.odometry()
        assert offset is not None and odometry is not None  # as the estimate published
        transforms = []
        for parent, child, translation in (
            (self._map_frame, self._odom_frame, offset),
            (self._odom_frame, self._body_frame, odometry),
        ):
            transform = TransformStamped()
            transform.header.stamp = message.header.stamp
            transform.header.frame_id, transform.child_frame_id = parent, child
            t = transform.transform.translation
            t.x, t.y, t.z = (float(v) for v in translation)
            transforms.append(transform)
        transforms[0].transform.rotation.w = 1.0  # both frames take the compass's yaw
        transforms[1].transform.rotation = message.pose.pose.orientation
        publisher.publish(tf_message(transforms=transforms))

    # ------------------------------------------------------------------ lockstep
    def _declare_lockstep(self) -> StampMerge | None:
        """Declare lockstep and its three sources; return their merge (None: real time)."""
        lockstep = declare(
            self,
            "lockstep",
            False,
            "Lockstep simulated time: take the readings in stamp order behind the three "
            "sources' progress and publish this node's progress on ~/lockstep_progress",
            read_only=True,
        )
        for role, default, what in LOCKSTEP_ROLES:
            self._sources[role] = declare(
                self,
                f"lockstep_{role}_source",
                default,
                f"Lockstep: the driver node of the {what}",
                read_only=True,
            )
        return StampMerge(self._sources.values()) if lockstep else None

    def _create_lockstep_io(self) -> None:
        """Subscribe to the sources' progress; create this node's."""
        self._progress = self.create_publisher(
            LockstepProgress, topics.lockstep_progress(self.get_name()), PROGRESS_QOS
        )
        self._reported: int | None = None
        self._fix_arrivals = CountedArrivals()
        for source in set(self._sources.values()):
            self.create_subscription(
                LockstepProgress,
                topics.lockstep_progress(source),
                lambda message, source=source: self._on_progress(source, message),
                PROGRESS_QOS,
            )
        LockstepReporter(self, self._lockstep_awaited)

    def _on_progress(self, source: str, message: LockstepProgress) -> None:
        for role, name in self._sources.items():
            if name == source:  # what it sent before this progress
                callback, subscription = self._inputs[role]
                for waiting in take_waiting(subscription):
                    callback(waiting)
        stamp = header_stamp_ns(message)
        if source == self._sources["fix"]:
            self._place_fixes(self._fix_arrivals.progress(stamp, message.published))
        else:
            self._take(self._merge.advance(source, stamp))

    def _place_fixes(self, placed: list[tuple[int, list[Any]]]) -> None:
        """Take the fixes at the USBL progress that counts them; advance past each.

        A fix arrives when the system sends it (the first truth at or after its ping plus
        the travel and processing); the estimate takes it at that progress, at its own
        ping time.
        """
        released: list[tuple[int, Any]] = []
        for stamp, fixes in placed:
            for fix in fixes:
                self._merge.push(stamp, FIX_RANK, fix)
            released += self._merge.advance(self._sources["fix"], stamp)
        self._take(released)  # the progress too: it may move with nothing released

    def _lockstep_awaited(self) -> tuple[str, int | None]:
        """Return what the next estimate waits for, and the progress made so far."""
        progress = self._merge.sources
        behind = min(progress, key=lambda name: -1 if progress[name] is None else progress[name])
        return f"{topics.lockstep_progress(behind)} (from {behind})", self._merge.progress_ns

    def _take(self, released: list[tuple[int, Any]]) -> None:
        """Take released readings in order; publish the estimate after each stamp's last."""
        for index, (stamp, message) in enumerate(released):
            if isinstance(message, Imu):
                self._take_imu(message)
            elif isinstance(message, Depth):
                self._take_depth(message)
            else:
                self._take_fix(message)
            last_of_stamp = index + 1 == len(released) or released[index + 1][0] != stamp
            if last_of_stamp and self._imu is not None:
                self._publish(self._imu, stamp)
        progress = self._merge.progress_ns
        if progress is not None and progress != self._reported:
            self._reported = progress
            out = LockstepProgress(node=self.get_name())
            out.header.stamp = time_msg(progress)
            self._progress.publish(out)

    # ------------------------------------------------------------------ inputs
    def _on_imu(self, message: Imu) -> None:
        if self._merge is None:
            if self._take_imu(message):
                self._publish(message, header_stamp_ns(message))
        else:
            self._merge.push(header_stamp_ns(message), COMPASS_RANK, message)

    def _on_depth(self, message: Depth) -> None:
        if self._merge is None:
            self._take_depth(message)
        else:
            self._merge.push(header_stamp_ns(message), DEPTH_RANK, message)

    def _on_fix(self, message: PoseWithCovarianceStamped) -> None:
        if self._merge is None:
            self._take_fix(message)
        else:
            self._place_fixes(self._fix_arrivals.message(message))

    def _take_imu(self, message: Imu) -> bool:
        q = message.orientation
        yaw = yaw_from_quaternion([q.x, q.y, q.z, q.w])
        taken = self._estimator.compass(ns_to_seconds(header_stamp_ns(message)), yaw)
        if taken:
            self._imu = message
        return taken

    def _take_depth(self, message: Depth) -> None:
        if math.isfinite(message.depth):
            self._estimator.depth_reading(message.depth)
            self._depth_variance = float(message.variance)

    def _take_fix(self, message: PoseWithCovarianceStamped) -> None:
        p = message.pose.pose.position
        c = message.pose.covariance
        self._estimator.fix(
            ns_to_seconds(header_stamp_ns(message)), [p.x, p.y], [[c[0], c[1]], [c[6], c[7]]]
        )

    # ------------------------------------------------------------------ outputs
    def _publish(self, imu: Imu, stamp_ns: int) -> None:
        """Publish the estimate stamped ``stamp_ns``, the orientation of ``imu``."""
        estimate = self._estimator.filter
        assert estimate is not None  # started by the compass reading taken
        mean, cov = estimate.mean, estimate.covariance
        message = Odometry()
        message.header.stamp = time_msg(stamp_ns)
        message.header.frame_id = self._map_frame
        message.child_frame_id = self._body_frame
        pose = message.pose
        pose.pose.position.x, pose.pose.position.y = float(mean[0]), float(mean[1])
        pose.pose.position.z = -(self._estimator.depth or 0.0)
        pose.pose.orientation = imu.orientation
        covariance = [0.0] * 36
        covariance[0], covariance[1] = float(cov[0, 0]), float(cov[0, 1])
        covariance[6], covariance[7] = float(cov[1, 0]), float(cov[1, 1])
        covariance[14] = self._depth_variance
        for axis in range(3):  # roll, pitch, yaw: the compass's
            covariance[21 + 7 * axis] = float(imu.orientation_covariance[4 * axis])
        pose.covariance = covariance
        message.twist.twist.linear.x = self._estimator.forward_speed()
        twist_covariance = [0.0] * 36
        twist_covariance[0] = float(cov[2, 2] + estimate.settings.sigma_u**2)
        message.twist.covariance = twist_covariance
        self._odometry.publish(message)
        if self._tf is not None:
            self._publish_tf(message)

    def _publish_diagnostics(self) -> None:
        estimate = self._estimator.filter
        status = DiagnosticStatus(
            name=f"{self.get_name()}: position filter", hardware_id=self.get_name()
        )
        if estimate is None:
            status.level, status.message = DiagnosticStatus.WARN, "no compass message yet"
            counts = (0, 0, 0)
        else:
            counts = (estimate.accepted, estimate.rejected_outliers, estimate.rejected_late)
            status.level = DiagnosticStatus.OK
            status.message = f"{counts[0]} fixes taken"
        status.values = [
            KeyValue(key=k, value=str(v))
            for k, v in zip(
                ("fixes_taken", "fixes_rejected_outliers", "fixes_rejected_late"),
                counts,
                strict=True,
            )
        ]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)


def main(args: Any = None) -> int:
    """Run the estimator until SIGINT or SIGTERM."""
    return run_node(Estimator, args)
