"""Simulator node: integrates the fish_sim core and publishes the robot's truth topics.

Two time bases:

- ``publish_clock: false`` (default): the model follows ROS time; every tick integrates the
  fixed steps that ROS time has advanced by, and publishes with ROS-time stamps.
- ``publish_clock: true``: the simulator owns time. A steady-clock timer advances simulated
  time by ``tick`` every ``tick / real_time_factor`` wall seconds and publishes ``/clock``;
  run the other nodes with ``use_sim_time:=true``.

Either way a tick that cannot keep up (more steps due than ``max_catch_up`` allows, or a
late steady timer) is counted as an overrun and reported on ``/diagnostics``.
"""

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, Imu, JointState
from std_srvs.srv import SetBool, Trigger

from fish_graph import topics
from fish_graph.events import StackEvents
from fish_graph.joints import JOINT_NAMES
from fish_graph.node_main import run_node
from fish_graph.params import declare
from fish_graph.qos import COMMAND_QOS, SENSOR_QOS, STATE_QOS
from fish_msgs.msg import ServoCommand
from fish_sim.core import ForceSwitches, load_vehicle, make_model


class Simulator(StackEvents, Node):
    """Integrate the dynamics model under the latest servo command and publish its truth."""

    def __init__(self, **kwargs):
        super().__init__("simulator", **kwargs)
        kind = declare(self, "model", "full", "Model: full, simplified, planar", read_only=True)
        vehicle_path = declare(self, "vehicle", "default", "Vehicle YAML path, or 'default'",
                               read_only=True)
        forces = ForceSwitches(
            lift=declare(self, "lift", True, "Fin and caudal lift on", read_only=True),
            drag=declare(self, "drag", True, "Body and fin drag on", read_only=True),
            buoyancy=declare(self, "buoyancy", True, "Buoyancy on", read_only=True),
            gravity=declare(self, "gravity", True, "Gravity on", read_only=True),
            added_mass=declare(self, "added_mass", "paper", "paper, lamb or none",
                               read_only=True),
        )
        self._model = make_model(kind, load_vehicle(vehicle_path), forces)
        self._dt = declare(self, "step", self._model.default_dt, "Integration step, s",
                           (1e-5, 0.05), read_only=True)
        self._tick = declare(self, "tick", 0.01, "Simulated time per timer tick, s",
                             (1e-3, 0.5), read_only=True)
        self._rate_factor = declare(self, "real_time_factor", 1.0,
                                    "Simulated s per wall s (publish_clock only)",
                                    (0.01, 100.0), read_only=True)
        self._publish_clock = declare(self, "publish_clock", False,
                                      "Own the time base and publish /clock", read_only=True)
        self._max_catch_up = declare(self, "max_catch_up", 0.1,
                                     "Most simulated time one tick may catch up, s",
                                     (0.001, 10.0), read_only=True)
        rates = {
            # Published in this order when due together: the drivers' truth first, so the
            # sensor path is not queued behind the ground-truth messages.
            "pressure": declare(self, "pressure_rate", 50.0, "Truth pressure rate, Hz",
                                (1.0, 1000.0)),
            "imu": declare(self, "imu_rate", 50.0, "Truth IMU rate, Hz", (1.0, 1000.0)),
            "odom": declare(self, "odom_rate", 50.0, "Ground-truth odometry rate, Hz",
                            (1.0, 1000.0)),
            "joints": declare(self, "joint_state_rate", 50.0, "Joint state rate, Hz",
                              (1.0, 1000.0)),
        }
        self._periods = {name: 1.0 / rate for name, rate in rates.items()}
        self._atmosphere = declare(self, "atmospheric_pressure", 101325.0,
                                   "Pressure at the water surface, Pa", (5e4, 2e5))
        self._initial = dict(
            position=declare(self, "initial_position", [0.0, 0.0, 0.0],
                             "Initial position, world ENU, m (z = -depth)"),
            rpy=declare(self, "initial_rpy", [0.0, 0.0, 0.0], "Initial roll, pitch, yaw, rad"),
            velocity=declare(self, "initial_velocity", [0.0, 0.0, 0.0],
                             "Initial body velocity, base_link, m/s"),
            angular_velocity=declare(self, "initial_angular_velocity", [0.0, 0.0, 0.0],
                                     "Initial body angular velocity, base_link, rad/s"),
            joints=declare(self, "initial_joints", [0.0, 0.0, 0.0, 0.0],
                           "Initial servo angles, rad, paper order"),
        )
        for key, length in (("position", 3), ("rpy", 3), ("velocity", 3),
                            ("angular_velocity", 3), ("joints", 4)):
            if len(self._initial[key]) != length or not all(
                    math.isfinite(v) for v in self._initial[key]):
                raise ValueError(f"initial_{key} must be {length} finite numbers")
        thrust = declare(self, "thrust", [0.0, 1.0, 0.0, 0.0],
                         "Simplified model: magnitude N, then body direction x, y, z")
        self._thrust = (thrust[0], np.asarray(thrust[1:4])) if kind == "simplified" else None
        self._frame_world = declare(self, "world_frame", "world", "ENU world frame id")
        self._frame_body = declare(self, "body_frame", "base_link", "Body frame id")
        self._paused = declare(self, "start_paused", False,
                               "Wait for ~/pause(false) before integrating", read_only=True)

        self._command = np.array(self._initial["joints"], dtype=float)
        self._commands_received = 0
        self._overruns = 0
        self._steps = 0
        self._reset_state()

        self._pub = {
            "imu": self.create_publisher(Imu, topics.SIM_IMU, SENSOR_QOS),
            "pressure": self.create_publisher(FluidPressure, topics.SIM_PRESSURE, SENSOR_QOS),
            "odom": self.create_publisher(Odometry, topics.SIM_ODOM, STATE_QOS),
            "joints": self.create_publisher(JointState, topics.JOINT_STATES, STATE_QOS),
        }
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(ServoCommand, topics.SERVO_COMMAND, self._on_command,
                                 COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        if self._publish_clock:
            self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
            self._sim_time = 0.0
            self._timer = self.create_timer(self._tick / self._rate_factor, self._on_tick_sim,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._last_wall = None
        else:
            self._sim_time = None
            self._timer = self.create_timer(self._tick, self._on_tick_ros)
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"{kind} model, step {self._dt * 1e3:.2f} ms, "
            f"{'sim time x' + str(self._rate_factor) if self._publish_clock else 'ROS time'}"
            f"{', paused' if self._paused else ''}")

    # ------------------------------------------------------------------ state
    def _reset_state(self):
        self._state = self._model.initial_state(**self._initial)
        self._t = 0.0  # simulated time since start or reset, s
        self._start_stamp = None
        self._next_publish = dict.fromkeys(self._periods, 0.0)
        self._initial_published = False

    def _on_command(self, message):
        mask = np.asarray(message.mask, dtype=bool)
        angles = np.asarray(message.angle, dtype=float)
        usable = mask & np.isfinite(angles)
        if np.any(mask & ~np.isfinite(angles)):
            self.get_logger().warning("servo command with a non-finite angle ignored",
                                      throttle_duration_sec=5.0)
        self._command[usable] = angles[usable]
        self._commands_received += 1

    def _on_reset(self, request, response):
        self._command = np.array(self._initial["joints"], dtype=float)
        self._reset_state()
        response.success = True
        response.message = "state reset to the initial parameters"
        return response

    def _on_pause(self, request, response):
        self._paused = bool(request.data)
        response.success = True
        response.message = "paused" if self._paused else "running"
        return response

    # ------------------------------------------------------------------ time
    def _on_tick_ros(self):
        now = self.get_clock().now().nanoseconds * 1e-9
        if self._paused:
            self._start_stamp = None
            return
        if self._start_stamp is None:
            self._start_stamp = now - self._t
            if not self._initial_published:
                self._publish(self._t + self._start_stamp)
                self._initial_published = True
            return
        due = now - self._start_stamp - self._t
        if due > self._max_catch_up:
            # Fell behind: drop the backlog, and say so, rather than run ever later.
            self._overruns += 1
            self._start_stamp += due - self._max_catch_up
            due = self._max_catch_up
        self._advance(due, lambda t: t + self._start_stamp)

    def _on_tick_sim(self):
        if self._paused:
            return
        if not self._initial_published:
            # The state at t = 0 starts every topic's schedule (t = 0, period, 2 period ...).
            self._publish(self._t)
            self._initial_published = True
        self._advance(self._tick, lambda t: t)
        self._sim_time = self._t
        self._clock_pub.publish(ClockMsg(clock=Time(seconds=self._t).to_msg()))

    def _advance(self, duration, stamp_of):
        steps = int(duration / self._dt + 1e-9)
        model = self._model
        for _ in range(steps):
            self._state = model.step(self._state, self._t, self._dt, self._command,
                                     thrust=self._thrust)
            self._t += self._dt
            self._steps += 1
            self._publish(stamp_of(self._t))

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamp):
        due = [name for name, t in self._next_publish.items() if self._t >= t - 1e-9]
        if not due:
            return
        header_stamp = Time(seconds=stamp).to_msg()
        model, state = self._model, self._state
        position = model.position(state)
        quaternion = model.quaternion(state)
        velocity, omega = model.body_velocity(state)
        for name in due:
            self._next_publish[name] += self._periods[name] * max(
                1, math.floor((self._t - self._next_publish[name]) / self._periods[name]) + 1)
            if name == "imu":
                self._publish_imu(header_stamp, quaternion, omega)
            elif name == "pressure":
                message = FluidPressure()
                message.header.stamp = header_stamp
                message.header.frame_id = self._frame_body
                depth = max(0.0, -float(position[2]))
                vehicle = model.vehicle
                message.fluid_pressure = (self._atmosphere
                                          + vehicle.water_density * vehicle.gravity * depth)
                message.variance = 0.0
                self._pub["pressure"].publish(message)
            elif name == "odom":
                message = Odometry()
                message.header.stamp = header_stamp
                message.header.frame_id = self._frame_world
                message.child_frame_id = self._frame_body
                p, q = message.pose.pose.position, message.pose.pose.orientation
                p.x, p.y, p.z = (float(v) for v in position)
                q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
                v, w = message.twist.twist.linear, message.twist.twist.angular
                v.x, v.y, v.z = (float(x) for x in velocity)
                w.x, w.y, w.z = (float(x) for x in omega)
                self._pub["odom"].publish(message)
            else:
                message = JointState()
                message.header.stamp = header_stamp
                message.name = list(JOINT_NAMES)
                message.position = [float(v) for v in model.joint_angles(state)]
                message.velocity = [float(v) for v in model.joint_rates(state)]
                self._pub["joints"].publish(message)

    def _publish_imu(self, stamp, quaternion, omega):
        message = Imu()
        message.header.stamp = stamp
        message.header.frame_id = self._frame_body
        o = message.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
        w = message.angular_velocity
        w.x, w.y, w.z = (float(v) for v in omega)
        # What an accelerometer at the base origin reads (+g up at rest), from the core.
        specific = self._model.specific_force(self._state, self._t, self._command,
                                              thrust=self._thrust)
        a = message.linear_acceleration
        a.x, a.y, a.z = (float(v) for v in specific)
        self._pub["imu"].publish(message)

    def _publish_diagnostics(self):
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self._overruns else DiagnosticStatus.OK,
            name="simulator: integration",
            message=f"{self._overruns} overruns" if self._overruns else "keeping up",
            hardware_id="fish_sim",
        )
        status.values = [
            KeyValue(key="simulated_time", value=f"{self._t:.3f}"),
            KeyValue(key="steps", value=str(self._steps)),
            KeyValue(key="overruns", value=str(self._overruns)),
            KeyValue(key="commands_received", value=str(self._commands_received)),
            KeyValue(key="paused", value=str(self._paused)),
        ]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)


def main(args=None):
    """Run the simulator node until SIGINT or SIGTERM."""
    return run_node(Simulator, args)
