"""Path follower node: waypoints as a ROS 2 action, heading and depth setpoints per gait cycle.

``ros2 run fish_control path_follower`` serves the action ``follow_waypoints``
(``fish_msgs/action/FollowWaypoints``: waypoints in the map frame, world ENU, m, z =
-depth, and an acceptance radius). While a goal runs, at every gait-cycle boundary (a new
``cycle_index`` on ``gait_state``, the moment the paper's cycle-averaged loops act, section
6.2) it takes the latest position estimate (``nav_msgs/Odometry`` on ``odometry/filtered``,
robot_localization's topic), asks the line-of-sight guidance
(:class:`fish_control.core.guidance.LineOfSight`) for a heading and a depth, and publishes
them on ``heading_setpoint`` and ``depth_setpoint`` (``std_msgs/Float64``, ENU yaw rad and
m positive down), which the heading and depth controllers follow; the feedback carries the
waypoint it heads for, the distance to it and the cross-track error.

The goal ends reached when the last waypoint is; aborted, with the reason, when the estimate
is older than ``estimate_timeout`` s of the node clock at a cycle boundary (or none has come
within that time of the goal) or a new goal takes over; canceled on request, and then the
depth setpoint holds the depth of that moment (the fish stops diving or climbing; its
heading setpoint stays). A goal without waypoints,
or with a non-finite one or a non-positive radius, is rejected.
"""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64

from fish_control.core.guidance import LineOfSight
from fish_graph import topics
from fish_graph.lockstep_report import LockstepReporter
from fish_graph.node_main import run_node
from fish_graph.params import declare, declare_list
from fish_graph.qos import COMMAND_QOS, LOCKSTEP_QOS, OUTPUT_QOS, PROGRESS_QOS
from fish_graph.stamps import header_stamp_ns, ns_to_seconds, time_msg
from fish_graph.take import take_waiting
from fish_msgs.action import FollowWaypoints
from fish_msgs.msg import GaitState, LockstepProgress

__all__ = ["PathFollower"]

ESTIMATE_TOPIC = topics.ODOMETRY_FILTERED
ACTION = "follow_waypoints"


def goal_problem(waypoints: list[Point], acceptance_radius: float) -> str | None:
    """Return why a goal cannot be followed, or None."""
    if not waypoints:
        return "no waypoints"
    if not all(math.isfinite(v) for p in waypoints for v in (p.x, p.y, p.z)):
        return "a waypoint is not finite"
    if not (math.isfinite(acceptance_radius) and acceptance_radius > 0.0):
        return f"acceptance_radius must be positive, got {acceptance_radius}"
    return None


class PathFollower(Node):
    """Serves ``follow_waypoints``; see the module docstring.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("path_follower", **kwargs)
        self._lookahead = declare(
            self,
            "lookahead",
            1.0,
            "Line-of-sight lookahead distance, m (about two body lengths)",
            (0.05, 100.0),
        )
        self._timeout = declare(
            self,
            "estimate_timeout",
            5.0,
            "A goal aborts when the estimate is older than this at a "
            "cycle boundary, s (node clock)",
            (0.1, 3600.0),
        )
        self._reported_ns: int | None = None
        self._setpoints_sent = 0  # heading and depth pairs (the lockstep progress counts them)
        self._last_heading: float | None = None
        self._guidance: LineOfSight | None = None  # the running goal's
        self._mission: LineOfSight | None = self._declare_mission()
        self._declare_lockstep()
        inputs = LOCKSTEP_QOS if self._lockstep else COMMAND_QOS
        self._heading = self.create_publisher(Float64, topics.HEADING_SETPOINT, OUTPUT_QOS)
        self._depth = self.create_publisher(Float64, topics.DEPTH_SETPOINT, OUTPUT_QOS)
        self._estimates_subscription = self.create_subscription(
            Odometry, ESTIMATE_TOPIC, self._on_estimate, inputs
        )
        self.create_subscription(GaitState, topics.GAIT_STATE, self._on_gait_state, inputs)
        self._estimate: tuple[float, tuple[float, float, float]] | None = None
        self._cycle: int | None = None
        self._goal: Any = None  # the running goal's handle
        self._finished: Future | None = None
        if self._lockstep:
            self._create_lockstep_io()
        # Its own group: a goal's execution waits (awaits) for the cycle boundaries that
        # the subscriptions above deliver.
        self._server = ActionServer(
            self,
            FollowWaypoints,
            ACTION,
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            cancel_callback=lambda goal: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup(),
        )

    def _declare_lockstep(self) -> None:
        """Declare lockstep and the node whose progress covers the estimates."""
        self._lockstep = declare(
            self,
            "lockstep",
            False,
            "Lockstep simulated time: act on a gait state once lockstep_source's progress "
            "has passed it, and publish this node's progress on ~/lockstep_progress",
            read_only=True,
        )
        self._source = declare(
            self,
            "lockstep_source",
            "estimator",
            "Lockstep: the node whose progress covers the estimates",
            read_only=True,
        )

    def _declare_mission(self) -> LineOfSight | None:
        """Declare the waypoints followed from the start; return their guidance (or None)."""
        flat = declare_list(
            self,
            "mission_waypoints",
            "Waypoints followed from the first gait state without a goal, [x1, y1, z1, x2, "
            "...] (map ENU, m, z = -depth); empty: only follow_waypoints goals",
        )
        radius = declare(
            self,
            "mission_acceptance_radius",
            0.5,
            "Acceptance radius of mission_waypoints, m",
            (1e-3, 100.0),
            read_only=True,
        )
        if not flat:
            return None
        if len(flat) % 3 or not all(isinstance(v, (int, float)) for v in flat):
            raise ValueError(f"mission_waypoints must be x, y, z triples, got {flat!r}")
        points = [flat[i : i + 3] for i in range(0, len(flat), 3)]
        return LineOfSight(points, radius, self._lookahead)

    def _create_lockstep_io(self) -> None:
        """Create this node's progress and the subscription to its source's."""
        self._progress = self.create_publisher(
            LockstepProgress, topics.lockstep_progress(self.get_name()), PROGRESS_QOS
        )
        self.create_subscription(
            LockstepProgress,
            topics.lockstep_progress(self._source),
            self._on_progress,
            PROGRESS_QOS,
        )
        self._source_ns: int | None = None
        self._held: list[GaitState] = []  # gait states the estimates do not cover yet
        self._estimates: list[tuple[int, tuple[float, float, float]]] = []
        LockstepReporter(self, self._lockstep_awaited)

    def _on_progress(self, message: LockstepProgress) -> None:
        for waiting in take_waiting(self._estimates_subscription):  # sent before it
            self._on_estimate(waiting)
        self._source_ns = header_stamp_ns(message)
        self._release()

    def _lockstep_awaited(self) -> tuple[str, int | None]:
        """Return what the next setpoints wait for, and the progress made so far."""
        after = "" if self._source_ns is None else f" after {self._source_ns * 1e-9:.3f} s"
        waiting = f"{topics.lockstep_progress(self._source)}{after} (from {self._source})"
        return waiting, self._reported_ns

    def _release(self) -> None:
        """Act on the held gait states the estimates cover, then report the progress."""
        progressed = False
        while self._held and self._source_ns is not None:
            stamp = header_stamp_ns(self._held[0])
            if stamp > self._source_ns:
                break
            # The estimate of the boundary: the latest one stamped at or before it.
            covered = [e for e in self._estimates if e[0] <= stamp]
            if covered:
                self._estimate = (covered[-1][0] * 1e-9, covered[-1][1])
                self._estimates = self._estimates[len(covered) - 1 :]
            self._act_on_gait_state(self._held.pop(0))
            self._reported_ns = stamp
            progressed = True
        if progressed:
            out = LockstepProgress(node=self.get_name(), published=self._setpoints_sent)
            out.header.stamp = time_msg(self._reported_ns)
            self._progress.publish(out)

    # ------------------------------------------------------------------ the action
    def _on_goal(self, request: Any) -> GoalResponse:
        problem = goal_problem(list(request.waypoints), request.acceptance_radius)
        if problem is not None:
            self.get_logger().warning(f"goal rejected: {problem}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _execute(self, goal: Any) -> Any:
        self._mission = None  # a goal takes over from the start-up mission
        if self._goal is not None:
            self._end(False, "preempted by a new goal", aborted=True)
        request = goal.request
        self._guidance = LineOfSight(
            [[p.x, p.y, p.z] for p in request.waypoints],
            request.acceptance_radius,
            self._lookahead,
        )
        self._goal = goal
        self._goal_started = self.get_clock().now().nanoseconds * 1e-9
        self._finished = Future()
        count = len(request.waypoints)
        self.get_logger().info(f"following {count} waypoint{'' if count == 1 else 's'}")
        result = await self._finished
        return result

    def _end(
        self, reached: bool, reason: str, aborted: bool = False, canceled: bool = False
    ) -> None:
        goal, self._goal = self._goal, None
        if goal is None or self._finished is None:
            return
        if canceled:
            goal.canceled()
        elif aborted:
            goal.abort()
        else:
            goal.succeed()
        result = FollowWaypoints.Result(
            reached=reached, reason=reason, waypoints_reached=self._guidance.target
        )
        log = self.get_logger().warning if aborted else self.get_logger().info
        log(f"goal ended: {reason}")
        self._finished.set_result(result)

    # ------------------------------------------------------------------ inputs
    def _on_estimate(self, message: Odometry) -> None:
        p = message.pose.pose.position
        if self._lockstep:
            self._estimates.append((header_stamp_ns(message), (p.x, p.y, p.z)))
        else:
            self._estimate = (ns_to_seconds(header_stamp_ns(message)), (p.x, p.y, p.z))

    def _on_gait_state(self, message: GaitState) -> None:
        if self._lockstep:
            self._held.append(message)
            self._release()
        else:
            self._act_on_gait_state(message)

    def _act_on_gait_state(self, message: GaitState) -> None:
        cycle = int(message.cycle_index)
        if cycle == self._cycle:
            return
        self._cycle = cycle
        if self._goal is not None:
            self._at_cycle_boundary()
        elif self._mission is not None:
            self._mission_boundary()

    def _mission_boundary(self) -> None:
        """Set the mission's setpoints from the estimate of this boundary."""
        if self._estimate is None:
            return
        out = self._mission.update(self._estimate[1])
        if out.done:
            self.get_logger().info(f"mission: all {out.waypoint} waypoints reached")
            self._mission = None
            return
        self._send_setpoints(out.heading, out.depth)

    def _send_setpoints(self, heading: float, depth: float) -> None:
        """Publish a heading (rad) and a depth (m) setpoint; count the pair (the progress)."""
        self._heading.publish(Float64(data=heading))
        self._depth.publish(Float64(data=depth))
        self._setpoints_sent += 1
        self._last_heading = heading

    def _at_cycle_boundary(self) -> None:
        if self._goal.is_cancel_requested:
            if self._estimate is not None and self._last_heading is not None:
                # Hold this depth; the heading setpoint stays (sent again: one of each).
                self._send_setpoints(self._last_heading, -self._estimate[1][2])
            self._end(False, "canceled", canceled=True)
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        if self._estimate is None and now - self._goal_started < self._timeout:
            return  # none yet (a graph that is starting): wait for the first, as for a late one
        if self._estimate is None or now - self._estimate[0] > self._timeout:
            age = "none" if self._estimate is None else f"{now - self._estimate[0]:.1f} s old"
            self._end(False, f"no position estimate on {ESTIMATE_TOPIC} ({age})", aborted=True)
            return
        out = self._guidance.update(self._estimate[1])
        if out.done:
            self._end(True, "reached")
            return
        self._send_setpoints(out.heading, out.depth)
        self._goal.publish_feedback(
            FollowWaypoints.Feedback(
                current_waypoint=out.waypoint,
                distance=out.distance,
                cross_track_error=out.cross_track,
            )
        )


def main(args: Any = None) -> int:
    """Run the path follower until SIGINT or SIGTERM."""
    return run_node(PathFollower, args)
