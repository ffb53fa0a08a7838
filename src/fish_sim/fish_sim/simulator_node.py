"""Simulator node: integrates the fish_sim core and publishes the robot's truth topics.

Three time bases:

- ``publish_clock: false`` (default): the model follows ROS time; every tick integrates the
  fixed steps that ROS time has advanced by, and publishes with ROS-time stamps.
- ``publish_clock: true``, ``lockstep: true`` (the default with ``publish_clock``): the
  simulator owns time and waits for the software under test, so a run does not depend on
  the machine's speed. Tick ``k`` is at ``t_k = k tick`` (exact integer-ns stamps; the tick
  must be a whole number of integration steps). Per tick it publishes the truth due at
  ``t_k`` and then ``/clock = t_k``, and awaits the ``servo_command`` stamped exactly
  ``t_k`` (its ``header.stamp``); that command holds over ``[t_k, t_{k+1})`` (zero-order
  hold), the model is integrated to ``t_{k+1}``, and tick ``k + 1`` is published at once
  (``real_time_factor: 0``, unpaced) or at its wall instant (paced, steady clock). Commands
  stamped before the awaited tick are stale (counted, ignored); a command for a later tick
  is kept until that tick. Tick 0 is published at ``~/pause(false)`` (or at start when not
  ``start_paused``). After the tick at ``end_time`` (if > 0) it stops advancing. A wait
  longer than ``lockstep_timeout`` (wall s) is reported on ``/diagnostics`` (WARN, naming
  the awaited stamp) and logged once; the simulator keeps waiting, never advances without
  the command. The bookkeeping is :class:`fish_sim.core.lockstep.Lockstep`.
- ``publish_clock: true``, ``lockstep: false``: free-running. A steady-clock timer advances
  simulated time by ``tick`` every ``tick / real_time_factor`` wall seconds and publishes
  ``/clock``, whether or not commands come.

Frames follow REP-105 (https://www.ros.org/reps/rep-0105.html), ENU: ``/sim/odom`` is the
truth in ``map`` (``world_frame``; the truth does not drift) with ``child_frame_id``
``base_link``. The simulator is a perfect odometry source: ``map -> odom`` is the identity on
``/tf_static`` (stamped at t = 0, as the sensors' frames ``imu_link`` and ``pressure_link``
under ``base_link``), and the body pose is ``odom -> base_link`` on ``/tf`` with the links at
the joint angles. ``publish_odom_tf: false`` leaves ``map -> odom`` and ``odom -> base_link``
to a state estimator (the fish_control estimator's fixes and odometry); the joints' and the
sensors' transforms stay.

Run the other nodes with ``use_sim_time:=true`` when the simulator owns ``/clock``. Outside
lockstep a tick that cannot keep up (more steps due than ``max_catch_up`` allows, or a late
steady timer) is counted as an overrun and reported on ``/diagnostics``; paced lockstep
counts a tick more than ``max_catch_up`` behind its wall instant the same way.
"""

import math

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, Imu, JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from fish_graph import topics
from fish_graph.events import StackEvents
from fish_graph.hydrostatics import ATM_PA, absolute_pressure
from fish_graph.joints import JOINT_NAMES
from fish_graph.lockstep_report import NOTHING, LockstepReporter
from fish_graph.node_main import run_node
from fish_graph.params import declare
from fish_graph.qos import (
    CLOCK_QOS,
    COMMAND_QOS,
    LOCKSTEP_QOS,
    OUTPUT_QOS,
    SENSOR_PUBLISH_QOS,
    STATE_QOS,
    TF_STATIC_QOS,
)
from fish_graph.stamps import NS_PER_S, stamp_text
from fish_msgs.msg import ServoCommand
from fish_sim.core import ForceSwitches, load_vehicle, make_model
from fish_sim.core.frames import (
    BASE_FRAME,
    MAP_FRAME,
    ODOM_FRAME,
    joint_transforms,
    odom_transform,
    robot_transforms,
    sensor_transforms,
)
from fish_sim.core.links import Links
from fish_sim.core.lockstep import Lockstep, compiled_tick_refusal, steps_per_tick
from fish_sim.tf_frames import transform_stamped
from fish_sim.urdf import robot_urdf

BACKENDS = ("numpy", "jax")


class Simulator(StackEvents, Node):
    """Integrate the dynamics model under the latest servo command and publish its truth."""

    def __init__(self, **kwargs):
        super().__init__("simulator", **kwargs)
        kind = self._declare_model()
        lockstep_timeout, end_time = self._declare_timing()
        self._declare_outputs()
        self._declare_initial_state(kind)
        self._paused = declare(
            self,
            "start_paused",
            False,
            "Wait for ~/pause(false) before integrating",
            read_only=True,
        )
        backend = declare(
            self,
            "backend",
            "numpy",
            "Integrator of a lockstep tick: numpy, or jax (the full model's "
            "compiled step: a tenth of numpy's CPU per tick, after JAX's "
            "import and compile at start-up)",
            read_only=True,
        )
        self._check_time_base(kind, backend, lockstep_timeout, end_time)
        self._command = np.array(self._initial["joints"], dtype=float)
        self._commands_received = 0
        self._overruns = 0
        self._steps = 0
        self._reset_state()
        self._compiled_steps = self._compile_tick() if backend == "jax" else None

        self._create_outputs()
        self._create_time_base()
        self._log_start(kind, backend, end_time)

    # ------------------------------------------------------------------ set-up
    def _declare_model(self) -> str:
        """Declare the model, vehicle and force switches; build the model; return its kind."""
        kind = declare(self, "model", "full", "Model: full, simplified, planar", read_only=True)
        vehicle_path = declare(
            self, "vehicle", "default", "Vehicle YAML path, or 'default'", read_only=True
        )
        forces = ForceSwitches(
            lift=declare(self, "lift", True, "Fin and caudal lift on", read_only=True),
            drag=declare(self, "drag", True, "Body and fin drag on", read_only=True),
            buoyancy=declare(self, "buoyancy", True, "Buoyancy on", read_only=True),
            gravity=declare(self, "gravity", True, "Gravity on", read_only=True),
            added_mass=declare(self, "added_mass", "paper", "paper, lamb or none", read_only=True),
        )
        self._model = make_model(kind, load_vehicle(vehicle_path), forces)
        return kind

    def _declare_timing(self) -> tuple[float, float]:
        """Declare the step, tick and time base; return the lockstep timeout and end time, s."""
        self._dt = declare(
            self,
            "step",
            self._model.default_dt,
            "Integration step, s",
            (1e-5, 0.05),
            read_only=True,
        )
        self._tick = declare(
            self, "tick", 0.01, "Simulated time per timer tick, s", (1e-3, 0.5), read_only=True
        )
        self._publish_clock = declare(
            self, "publish_clock", False, "Own the time base and publish /clock", read_only=True
        )
        self._lockstep_on = declare(
            self,
            "lockstep",
            self._publish_clock,
            "Await the servo command stamped at each tick before "
            "integrating it (needs publish_clock)",
            read_only=True,
        )
        self._rate_factor = declare(
            self,
            "real_time_factor",
            1.0,
            "Simulated s per wall s (publish_clock only); "
            "0: unpaced, as fast as the lockstep loop goes",
            (0.0, 100.0),
            read_only=True,
        )
        lockstep_timeout = declare(
            self,
            "lockstep_timeout",
            10.0,
            "Wall time a lockstep wait may last before it is reported, s",
            (1e-3, 3600.0),
            read_only=True,
        )
        end_time = declare(
            self,
            "end_time",
            0.0,
            "Lockstep: stop advancing after the tick at this time, s; 0: never",
            (0.0, 1e7),
            read_only=True,
        )
        self._max_catch_up = declare(
            self,
            "max_catch_up",
            0.1,
            "Most simulated time one tick may catch up, s",
            (0.001, 10.0),
            read_only=True,
        )
        return lockstep_timeout, end_time

    def _declare_outputs(self) -> None:
        """Declare the truth's publication rates, the atmosphere and the frames."""
        rates = {
            # Published in this order when due together: the drivers' truth first, so the
            # sensor path is not queued behind the ground-truth messages.
            "pressure": declare(
                self, "pressure_rate", 50.0, "Truth pressure rate, Hz", (1.0, 1000.0)
            ),
            "imu": declare(self, "imu_rate", 50.0, "Truth IMU rate, Hz", (1.0, 1000.0)),
            "odom": declare(
                self, "odom_rate", 50.0, "Ground-truth odometry rate, Hz", (1.0, 1000.0)
            ),
            "joints": declare(
                self, "joint_state_rate", 50.0, "Joint state rate, Hz", (1.0, 1000.0)
            ),
        }
        self._periods = {name: 1.0 / rate for name, rate in rates.items()}
        self._atmosphere = declare(
            self, "atmospheric_pressure", ATM_PA, "Pressure at the water surface, Pa", (5e4, 2e5)
        )
        # REP-105 frames (fish_sim.core.frames): /sim/odom is the truth in the world-fixed
        # frame, and the truth is also the odometry, so map -> odom is the identity.
        self._frame_world = declare(
            self,
            "world_frame",
            MAP_FRAME,
            "REP-105 world-fixed ENU frame id (map): /sim/odom's header.frame_id",
            read_only=True,
        )
        self._frame_odom = declare(
            self,
            "odom_frame",
            ODOM_FRAME,
            "REP-105 odometry frame id; world_frame -> odom_frame is the identity on "
            "/tf_static (with publish_odom_tf)",
            read_only=True,
        )
        self._frame_body = declare(self, "body_frame", BASE_FRAME, "Body frame id", read_only=True)
        self._publish_odom_tf = declare(
            self,
            "publish_odom_tf",
            True,
            "Publish the truth body pose as odom_frame -> body_frame on /tf and "
            "world_frame -> odom_frame as the identity on /tf_static (the simulator as a "
            "perfect odometry source); false leaves both to a state estimator, the joints' "
            "and sensors' transforms stay",
            read_only=True,
        )

    def _declare_initial_state(self, kind: str) -> None:
        """Declare the initial state (checked) and the simplified model's thrust."""
        self._initial = dict(
            position=declare(
                self,
                "initial_position",
                [0.0, 0.0, -1.0],
                "Initial position of the body's centre, map ENU, m (z = "
                "-depth; the default, 1 m deep, is a scenario's: the whole hull "
                "in the water)",
            ),
            rpy=declare(self, "initial_rpy", [0.0, 0.0, 0.0], "Initial roll, pitch, yaw, rad"),
            velocity=declare(
                self, "initial_velocity", [0.0, 0.0, 0.0], "Initial body velocity, base_link, m/s"
            ),
            angular_velocity=declare(
                self,
                "initial_angular_velocity",
                [0.0, 0.0, 0.0],
                "Initial body angular velocity, base_link, rad/s",
            ),
            joints=declare(
                self,
                "initial_joints",
                [0.0, 0.0, 0.0, 0.0],
                "Initial servo angles, rad, paper order",
            ),
        )
        for key, length in (
            ("position", 3),
            ("rpy", 3),
            ("velocity", 3),
            ("angular_velocity", 3),
            ("joints", 4),
        ):
            if len(self._initial[key]) != length or not all(
                math.isfinite(v) for v in self._initial[key]
            ):
                raise ValueError(f"initial_{key} must be {length} finite numbers")
        thrust = declare(
            self,
            "thrust",
            [0.0, 1.0, 0.0, 0.0],
            "Simplified model: magnitude N, then body direction x, y, z",
        )
        self._thrust = (thrust[0], np.asarray(thrust[1:4])) if kind == "simplified" else None

    def _check_time_base(
        self, kind: str, backend: str, lockstep_timeout: float, end_time: float
    ) -> None:
        """Refuse an impossible time base or backend; set up the lockstep bookkeeping."""
        if self._lockstep_on and not self._publish_clock:
            raise ValueError("lockstep needs publish_clock: true (the simulator owns /clock)")
        if self._publish_clock and not self._lockstep_on and self._rate_factor == 0:
            raise ValueError(
                "real_time_factor 0 (unpaced) needs lockstep: a free-running "
                "clock has no pace of its own"
            )
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        refusal = compiled_tick_refusal(kind, self._lockstep_on)
        if backend == "jax" and refusal:
            raise ValueError(
                f"backend jax integrates the full model's lockstep ticks; this "
                f"simulator runs {refusal}"
            )
        if self._lockstep_on:
            # Refuses a tick that is not a whole number of steps: the stamps would drift.
            self._steps_per_tick = steps_per_tick(self._tick, self._dt)
            self._step_ns = round(self._dt * NS_PER_S)
            self._lockstep = Lockstep(
                self._steps_per_tick * self._step_ns,
                round(lockstep_timeout * NS_PER_S),
                round(end_time * NS_PER_S),
                self._rate_factor,
                round(self._max_catch_up * NS_PER_S),
            )
        else:
            self._lockstep = None
            if end_time > 0:
                self.get_logger().warning("end_time is used in lockstep only; ignored")

    def _create_outputs(self) -> None:
        """Create the truth's publishers, the URDF, /tf and /tf_static, the command input."""
        self._pub = {
            "imu": self.create_publisher(Imu, topics.SIM_IMU, SENSOR_PUBLISH_QOS),
            "pressure": self.create_publisher(
                FluidPressure, topics.SIM_PRESSURE, SENSOR_PUBLISH_QOS
            ),
            "odom": self.create_publisher(Odometry, topics.SIM_ODOM, OUTPUT_QOS),
            "joints": self.create_publisher(JointState, topics.JOINT_STATES, OUTPUT_QOS),
        }
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        # The robot's URDF from the same vehicle, once, kept for later readers (RViz,
        # Foxglove, robot_state_publisher's readers take it so).
        self._description = self.create_publisher(String, topics.ROBOT_DESCRIPTION, TF_STATIC_QOS)
        self._description.publish(String(data=robot_urdf(self._model.vehicle)))
        if self._lockstep is not None:
            LockstepReporter(self, self._lockstep_awaited, self._diagnostics)
        self._tf = None
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.get_logger().info(
                "tf2_msgs is not importable here: /tf is not published "
                "(the live view and `fish bag scene` carry the frames)"
            )
        else:
            # The frame tree with the odometry, from the links' kinematics (RViz reads /tf).
            self._tf = (
                TFMessage,
                self.create_publisher(TFMessage, topics.TF, STATE_QOS),
                Links(self._model.vehicle, gravity=False),
            )
            # map -> odom and the sensors' fixed frames, once, kept for every later reader
            # (as tf2's static broadcaster offers them: reliable, transient local, the last
            # message).
            self._tf_static = self.create_publisher(TFMessage, topics.TF_STATIC, TF_STATIC_QOS)
            # Stamped at simulated t = 0, the run's start (a static transform holds at any
            # time; a wall stamp would make two runs' recordings differ).
            static = sensor_transforms(self._frame_body)
            if self._publish_odom_tf:  # else the estimator's
                static.insert(0, odom_transform(self._frame_world, self._frame_odom))
            self._tf_static.publish(
                TFMessage(transforms=[transform_stamped(f, TimeMsg()) for f in static])
            )
        # In lockstep a command sent before the two nodes matched must still arrive.
        commands = self.create_subscription(
            ServoCommand,
            topics.SERVO_COMMAND,
            self._on_command,
            LOCKSTEP_QOS if self._lockstep_on else COMMAND_QOS,
        )
        # As resolved (remapped to the servo driver's read-back in hardware in the loop).
        self._command_topic = commands.topic_name.lstrip("/")
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)

    def _create_time_base(self) -> None:
        """Create /clock and the timers of the time base: lockstep, free-running or ROS time."""
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self._lockstep is not None:
            self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
            # One-shot: re-armed with the wall time until each paced tick is due.
            self._pace_timer = self.create_timer(
                1.0, self._on_pace_timer, clock=self._steady, autostart=False
            )
            if not self._paused:
                # Tick 0 from the first executor pass, once the node is spinning.
                self._start_timer = self.create_timer(0.0, self._on_start, clock=self._steady)
        elif self._publish_clock:
            self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
            self._sim_time = 0.0
            self._timer = self.create_timer(
                self._tick / self._rate_factor,
                self._on_tick_sim,
                clock=Clock(clock_type=ClockType.STEADY_TIME),
            )
            self._last_wall = None
        else:
            self._sim_time = None
            self._timer = self.create_timer(self._tick, self._on_tick_ros)
        self.create_timer(1.0, self._publish_diagnostics, clock=self._steady)

    def _log_start(self, kind: str, backend: str, end_time: float) -> None:
        """Log the model, backend and time base once."""
        if self._lockstep is not None:
            pace = f"x{self._rate_factor}" if self._rate_factor else "unpaced"
            time_base = (
                f"lockstep sim time {pace}, tick {self._tick * 1e3:.2f} ms"
                f"{f', end {end_time} s' if end_time else ''}"
            )
        elif self._publish_clock:
            time_base = f"sim time x{self._rate_factor}"
        else:
            time_base = "ROS time"
        self.get_logger().info(
            f"{kind} model ({backend}), step {self._dt * 1e3:.2f} ms, {time_base}"
            f"{', paused' if self._paused else ''}"
        )

    # ------------------------------------------------------------------ state
    def _reset_state(self):
        self._state = self._model.initial_state(**self._initial)
        self._t = 0.0  # simulated time since start or reset, s
        self._step_index = 0  # integration steps since start or reset (lockstep)
        self._start_stamp = None
        self._next_publish = dict.fromkeys(self._periods, 0.0)
        self._initial_published = False

    def _on_command(self, message):
        self._commands_received += 1
        if self._lockstep is None:
            self._apply_command(message)
            return
        stamp_ns = message.header.stamp.sec * NS_PER_S + message.header.stamp.nanosec
        if not self._lockstep.offer(stamp_ns, message) and not self._lockstep.finished:
            self.get_logger().warning(
                f"stale servo_command stamped {stamp_text(stamp_ns)} s ignored (awaiting "
                f"{stamp_text(self._lockstep.stamp_ns)} s)",
                throttle_duration_sec=5.0,
            )
        self._run_lockstep()

    def _apply_command(self, message):
        mask = np.asarray(message.mask, dtype=bool)
        angles = np.asarray(message.angle, dtype=float)
        usable = mask & np.isfinite(angles)
        if np.any(mask & ~np.isfinite(angles)):
            self.get_logger().warning(
                "servo command with a non-finite angle ignored", throttle_duration_sec=5.0
            )
        self._command[usable] = angles[usable]

    def _on_reset(self, request, response):
        self._command = np.array(self._initial["joints"], dtype=float)
        self._reset_state()
        if self._lockstep is not None:
            # Time starts again at 0 (as in the other modes): kept commands are dropped.
            self._pace_timer.cancel()
            self._lockstep.restart()
            if not self._paused:
                self._lockstep.begin(self._wall_ns())
                self._run_lockstep()
        response.success = True
        response.message = "state reset to the initial parameters"
        return response

    def _on_pause(self, request, response):
        self._paused = bool(request.data)
        if self._lockstep is not None:
            if self._paused:
                self._lockstep.pause()
                self._pace_timer.cancel()
            elif self._lockstep.phase == "idle":
                self._lockstep.begin(self._wall_ns())
            else:
                self._lockstep.resume(self._wall_ns())
            self._run_lockstep()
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
                self._publish(Time(seconds=self._t + self._start_stamp).to_msg())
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
            self._publish(Time(seconds=self._t).to_msg())
            self._initial_published = True
        self._advance(self._tick, lambda t: t)
        self._sim_time = self._t
        self._clock_pub.publish(ClockMsg(clock=Time(seconds=self._t).to_msg()))

    def _wall_ns(self):
        return self._steady.now().nanoseconds

    def _on_start(self):
        self.destroy_timer(self._start_timer)
        if not self._paused and self._lockstep.phase == "idle":
            self._lockstep.begin(self._wall_ns())
            self._run_lockstep()

    def _on_pace_timer(self):
        self._pace_timer.cancel()
        self._run_lockstep()

    def _run_lockstep(self):
        """Publish due ticks and integrate awaited commands until the loop has to wait.

        Event-driven: called on a command, at un-pause, reset and start, and when a paced
        tick's wall instant comes; it returns when the awaited command is missing, the next
        tick is not yet due (the pace timer is armed for it), or the loop is paused or done.
        """
        lockstep = self._lockstep
        while True:
            delay = lockstep.delay_ns(self._wall_ns())
            if delay is not None and delay > 0:
                self._pace_timer.timer_period_ns = delay
                self._pace_timer.reset()
                return
            if delay == 0:
                self._publish_tick()
                continue
            stalled, awaited = lockstep.stalled, lockstep.awaited_ns
            commands = lockstep.take(self._wall_ns())
            if commands is None:
                return
            if stalled:
                self.get_logger().info(
                    f"servo_command stamped {stamp_text(awaited)} s came; lockstep goes on"
                )
            for message in commands:
                self._apply_command(message)
            self._integrate_tick()

    def _publish_tick(self):
        """Publish the tick: ``/clock``, then the truth due at its stamp.

        The clock first: the gait generator's command for this tick needs only the clock
        (and the progress of the tick before), so it is computed while the truth goes out.
        """
        stamp_ns = self._lockstep.stamp_ns
        self._clock_pub.publish(ClockMsg(clock=Time(nanoseconds=stamp_ns).to_msg()))
        self._publish(Time(nanoseconds=stamp_ns).to_msg())
        self._lockstep.published(self._wall_ns())
        if self._lockstep.finished:
            self.get_logger().info(
                f"end_time reached: tick {stamp_text(stamp_ns)} s published; "
                "the simulator no longer advances"
            )

    def _compile_tick(self):
        """Return the compiled tick (JAX imported, the step traced and compiled now).

        Done at start-up, so that the first tick does not wait seconds for the compile and
        pass for a stalled loop.
        """
        from fish_sim.core.compiled import compiled_held_steps

        self.get_logger().info(
            "backend jax: compiling the step (seconds the first time on "
            "this machine, then from JAX's persistent cache)"
        )
        compiled_held_steps(self._model, self._state[None], self._held_commands(), self._dt)
        return compiled_held_steps

    def _held_commands(self):
        """Return the servo command held over each step of a tick, shape (steps, 1, 4)."""
        return np.broadcast_to(self._command, (self._steps_per_tick, 1, 4))

    def _integrate_tick(self):
        """Integrate from the tick published last to the next one under the held command.

        Time is counted in steps (``t = n step``, stamps ``n step_ns``), so neither drifts.
        Truth due between two ticks is published as it falls due; the truth at the next
        tick is published with that tick. With ``backend: jax`` the tick's steps are one
        compiled call, which agrees with numpy's steps to rounding (1e-15 relative).
        """
        if self._compiled_steps is not None:
            states = self._compiled_steps(
                self._model, self._state[None], self._held_commands(), self._dt
            )[:, 0]
        else:
            states = self._numpy_tick()
        for i, state in enumerate(states):
            self._state = state
            self._step_index += 1
            self._t = self._step_index * self._dt
            self._steps += 1
            if i < self._steps_per_tick - 1:
                self._publish(Time(nanoseconds=self._step_index * self._step_ns).to_msg())

    def _numpy_tick(self):
        """Return the states at the ends of the tick's steps, integrated with numpy."""
        states, state = [], self._state
        for i in range(self._steps_per_tick):
            state = self._model.step(
                state,
                (self._step_index + i) * self._dt,
                self._dt,
                self._command,
                thrust=self._thrust,
            )
            states.append(state)
        return states

    def _advance(self, duration, stamp_of):
        steps = int(duration / self._dt + 1e-9)
        model = self._model
        for _ in range(steps):
            self._state = model.step(
                self._state, self._t, self._dt, self._command, thrust=self._thrust
            )
            self._t += self._dt
            self._steps += 1
            self._publish(Time(seconds=stamp_of(self._t)).to_msg())

    # ------------------------------------------------------------------ outputs
    def _publish(self, header_stamp):
        """Publish the truth topics due at the current time, stamped ``header_stamp``."""
        due = [name for name, t in self._next_publish.items() if self._t >= t - 1e-9]
        if not due:
            return
        model, state = self._model, self._state
        position = model.position(state)
        quaternion = model.quaternion(state)
        velocity, omega = model.body_velocity(state)
        for name in due:
            self._next_publish[name] += self._periods[name] * max(
                1, math.floor((self._t - self._next_publish[name]) / self._periods[name]) + 1
            )
            if name == "imu":
                self._publish_imu(header_stamp, quaternion, omega)
            elif name == "pressure":
                self._publish_pressure(header_stamp, position)
            elif name == "odom":
                self._publish_odom(header_stamp, position, quaternion, velocity, omega)
            else:
                self._publish_joints(header_stamp)

    def _publish_pressure(self, stamp, position):
        message = FluidPressure()
        message.header.stamp = stamp
        message.header.frame_id = self._frame_body
        vehicle = self._model.vehicle
        message.fluid_pressure = float(
            absolute_pressure(
                -float(position[2]), vehicle.water_density, vehicle.gravity, self._atmosphere
            )
        )
        message.variance = 0.0
        self._pub["pressure"].publish(message)

    def _publish_odom(self, stamp, position, quaternion, velocity, omega):
        message = Odometry()
        message.header.stamp = stamp
        message.header.frame_id = self._frame_world
        message.child_frame_id = self._frame_body
        p, q = message.pose.pose.position, message.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in position)
        q.x, q.y, q.z, q.w = (float(v) for v in quaternion)
        v, w = message.twist.twist.linear, message.twist.twist.angular
        v.x, v.y, v.z = (float(x) for x in velocity)
        w.x, w.y, w.z = (float(x) for x in omega)
        self._pub["odom"].publish(message)
        if self._tf is not None:
            self._publish_tf(stamp, position, quaternion)

    def _publish_joints(self, stamp):
        model, state = self._model, self._state
        message = JointState()
        message.header.stamp = stamp
        message.name = list(JOINT_NAMES)
        message.position = [float(v) for v in model.joint_angles(state)]
        message.velocity = [float(v) for v in model.joint_rates(state)]
        if hasattr(model, "joint_torques"):
            # The servos' torques, N m (full and planar models; the simplified model has no
            # shape dynamics, so its effort stays empty).
            torque = model.joint_torques(state, self._command)[0]
            message.effort = [float(v) for v in torque]
        self._pub["joints"].publish(message)

    def _publish_tf(self, stamp, position, quaternion):
        message_type, publisher, links = self._tf
        joints = self._model.joint_angles(self._state)
        if self._publish_odom_tf:
            frames = robot_transforms(
                links, position, quaternion, joints, self._frame_odom, self._frame_body
            )
        else:
            frames = joint_transforms(links, joints, self._frame_body)
        publisher.publish(message_type(transforms=[transform_stamped(f, stamp) for f in frames]))

    def _publish_imu(self, stamp, quaternion, omega):
        message = Imu()
        message.header.stamp = stamp
        message.header.frame_id = self._frame_body
        o = message.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
        w = message.angular_velocity
        w.x, w.y, w.z = (float(v) for v in omega)
        # What an accelerometer at the base origin reads (+g up at rest), from the core.
        specific = self._model.specific_force(
            self._state, self._t, self._command, thrust=self._thrust
        )
        a = message.linear_acceleration
        a.x, a.y, a.z = (float(v) for v in specific)
        self._pub["imu"].publish(message)

    def _lockstep_awaited(self):
        """Return what the loop waits for now, and the stamp of the tick it stands at."""
        lockstep = self._lockstep
        awaited = lockstep.awaited_ns
        if lockstep.finished:
            what = f"{NOTHING}: end_time reached at {stamp_text(lockstep.stamp_ns)} s"
        elif self._paused:
            what = "~/pause(false) (paused)"
        elif awaited is None:
            what = f"the wall instant of the tick at {stamp_text(lockstep.stamp_ns)} s (paced)"
        else:
            what = f"{self._command_topic} stamped {stamp_text(awaited)} s"
        return what, lockstep.stamp_ns

    def _publish_diagnostics(self):
        """Publish the integration status; in lockstep, check the wait for a stall first."""
        lockstep = self._lockstep
        overruns = self._overruns if lockstep is None else lockstep.overruns
        level = DiagnosticStatus.WARN if overruns else DiagnosticStatus.OK
        text = f"{overruns} overruns" if overruns else "keeping up"
        values = {
            "simulated_time": f"{self._t:.3f}",
            "steps": str(self._steps),
            "overruns": str(overruns),
            "commands_received": str(self._commands_received),
            "paused": str(self._paused),
            "lockstep": str(lockstep is not None),
        }
        if lockstep is not None:
            wall_ns = self._wall_ns()
            awaited = lockstep.awaited_ns
            if lockstep.check_wait(wall_ns):
                self.get_logger().warning(
                    f"waiting for {self._command_topic} stamped {stamp_text(awaited)} s for over "
                    f"{lockstep.timeout_ns / NS_PER_S:g} s; still waiting"
                )
            if lockstep.stalled:
                level = DiagnosticStatus.WARN
                text = (
                    f"waiting for {self._command_topic} stamped {stamp_text(awaited)} s for "
                    f"{lockstep.waited_ns(wall_ns) / NS_PER_S:.1f} s"
                )
            elif lockstep.finished:
                text = (
                    f"end_time reached: stopped at {stamp_text(lockstep.stamp_ns)} s"
                    f"{f', {overruns} overruns' if overruns else ''}"
                )
            values.update(
                {
                    "awaited_stamp": "none" if awaited is None else stamp_text(awaited),
                    "ticks": str(lockstep.ticks),
                    "stale_commands": str(lockstep.stale),
                    "stalls": str(lockstep.stalls),
                    "longest_wait": f"{lockstep.longest_wait_ns / NS_PER_S:.3f}",
                    "finished": str(lockstep.finished),
                }
            )
        status = DiagnosticStatus(
            level=level, name="simulator: integration", message=text, hardware_id="fish_sim"
        )
        status.values = [KeyValue(key=key, value=value) for key, value in values.items()]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(message)


def main(args=None):
    """Run the simulator node until SIGINT or SIGTERM."""
    return run_node(Simulator, args)
