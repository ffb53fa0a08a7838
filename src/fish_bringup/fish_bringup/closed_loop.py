"""The ROS graph's closed loop, in-process: gait, sensors in the loop, cycle-averaged control.

A closed-loop scenario (``gait`` + ``controllers``) runs here without ROS: the gait scheduler
of fish_control produces the servo command at ``sensors.command_rate``, the sensors are
sampled at their device rates through the fish_drivers emulators and parsers (or ideally),
and the cycle-averaged controllers are updated once per gait cycle, as the ROS graph does.
:func:`fish_bringup.runner.run_scenario` asks :meth:`ClosedLoop.command` for the servo
command at every integration step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from fish_control.core.controllers import ControllerOutput, DepthController, HeadingController
from fish_control.core.gaits import Gait, GaitScheduler, make_gait
from fish_drivers.core.hmr3300 import HeadingRecord, HMR3300Framer
from fish_drivers.core.hmr3300_emulator import HMR3300Emulator
from fish_drivers.core.pdcr4010 import PDCR4010Framer
from fish_drivers.core.pdcr4010_emulator import PDCR4010Emulator

if TYPE_CHECKING:
    from fish_bringup.scenario import Scenario, Sensors


def build_gait(gait: Any) -> Gait:
    """Return the fish_control ``Gait`` of a scenario's ``gait`` entry.

    Parameters
    ----------
    gait : fish_bringup.scenario.Gait
        ``name``, and ``amplitudes`` (a1, a2) rad and ``frequency`` w rad/s or None for the
        gait factory's defaults (the paper's simulation values).
    """
    params = {}
    if gait.amplitudes is not None:
        params["a1"], params["a2"] = gait.amplitudes
    if gait.frequency is not None:
        params["w"] = gait.frequency
    return make_gait(gait.name, **params)


class _SensorInTheLoop:
    """Common part of the sensors in the loop: an ideal one reads the truth at its rate.

    Parameters
    ----------
    sensors : fish_bringup.scenario.Sensors
        The scenario's sensor section (``model``: ``"ideal"`` or the emulated devices).
    rate : float
        Sample rate, Hz.
    """

    def __init__(self, sensors: Sensors, rate: float) -> None:
        self.ideal = sensors.model == "ideal"
        self.period = 1.0 / rate
        self._next = 0

    def _ideal_samples(self, t: float, value: float) -> list[float]:
        """Return ``value`` once per sample instant ``k * period`` in (previous call, t]."""
        out = []
        while self._next * self.period <= t + 1e-9:
            out.append(float(value))
            self._next += 1
        return out


class CompassInTheLoop(_SensorInTheLoop):
    """HMR3300 in the loop: truth -> (device bytes -> driver parser) -> ENU yaw, rad."""

    def __init__(self, sensors: Sensors) -> None:
        super().__init__(sensors, sensors.compass_rate)
        if not self.ideal:
            scale = sensors.compass_noise
            self._device = HMR3300Emulator(rate_hz=sensors.compass_rate,
                                           heading_noise_deg=scale,
                                           tilt_noise_deg=0.4 * scale, seed=sensors.seed)
            self._parser = HMR3300Framer()

    def samples(self, t: float, rpy: Sequence[float]) -> list[float]:
        """Return the yaw readings, rad, that the driver publishes in (previous call, t]."""
        if self.ideal:
            return self._ideal_samples(t, rpy[2])
        self._device.set_orientation_rpy(*[float(x) for x in rpy])
        records = self._parser.feed(self._device.output(t), t)
        return [r.rpy()[2] for r in records if isinstance(r, HeadingRecord)]


class DepthSensorInTheLoop(_SensorInTheLoop):
    """PDCR4010 in the loop: truth depth -> (bridge bytes -> driver parser) -> depth, m."""

    def __init__(self, sensors: Sensors) -> None:
        super().__init__(sensors, sensors.pressure_rate)
        if not self.ideal:
            self._device = PDCR4010Emulator(rate_hz=sensors.pressure_rate,
                                            noise_std_counts=sensors.pressure_noise,
                                            seed=sensors.seed + 1)
            self._parser = PDCR4010Framer()

    def samples(self, t: float, depth: float) -> list[float]:
        """Return the depth readings, m positive down, published in (previous call, t]."""
        if self.ideal:
            return self._ideal_samples(t, depth)
        self._device.set_depth(float(depth))
        return [r.depth_m for r in self._parser.feed(self._device.output(t), t)]


class ClosedLoop:
    """The ROS graph's closed loop, in-process and deterministic.

    Per integration step at time ``t`` (the same order as the graph's callbacks):

    1. servo command: at ``sensors.command_rate`` the fish_control ``GaitScheduler`` is
       stepped (gait + controller contributions, ramped at cycle boundaries), the scenario's
       open-loop ``joints`` inputs of the joints nobody else drives are added, and the
       command is held until the next command instant, as the gait generator publishes it;
       every controller receives the new gait state (as from the gait-state topic);
    2. sensors: the compass (``compass_rate``) and the pressure bridge (``pressure_rate``)
       render the true attitude and depth; each reading goes to its controller with the
       latest gait state;
    3. a controller output that changed (once per gait cycle, from the cycle-mean error) is
       handed to the scheduler for the cycle it names.

    Differences from the ROS graph, on purpose: the devices see the truth of the current
    integration step (the simulator node publishes truth at its own rate, so there it is up
    to one truth period old), and no message is ever lost or delayed.

    The controllers take the scenario's gains converted from its node-parameter units (deg)
    to the control core's rad as the nodes convert them
    (:meth:`fish_bringup.scenario.DepthLoop.controller_parameters`,
    :meth:`~fish_bringup.scenario.HeadingLoop.controller_parameters`).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Closed-loop scenario (``gait`` and at least one controller).
    rows : int
        Number of time steps that will be recorded.
    """

    def __init__(self, scenario: Scenario, rows: int) -> None:
        self.scenario = scenario
        self.gait = build_gait(scenario.gait)
        self.period = self.gait.period
        self.scheduler = GaitScheduler(self.gait, t0=0.0)
        self.controllers = {}
        if scenario.depth is not None:
            self.controllers["depth"] = DepthController(
                **scenario.depth.controller_parameters())
            self.depth_sensor = DepthSensorInTheLoop(scenario.sensors)
        if scenario.heading is not None:
            self.controllers["heading"] = HeadingController(
                **scenario.heading.controller_parameters())
            self.compass = CompassInTheLoop(scenario.sensors)
        self._command_period = 1.0 / scenario.sensors.command_rate
        self._next_command = 0
        self._command = None
        self._gait_state = None
        self._measured = {"depth": math.nan, "heading": math.nan}
        names = ("cycle_index", "depth_measured", "depth_setpoint", "fin_angle",
                 "yaw_measured", "heading_setpoint", "tail_bias")
        self._log = {name: np.full(rows, np.nan) for name in names}
        self.updates = {name: 0 for name in self.controllers}

    def initial_command(self) -> np.ndarray:
        """Return the command at t = 0, rad, shape (4,) (the servos' initial position)."""
        return np.array(self.gait.angles(0.0), dtype=float) + self.scenario.joint_command(0.0)

    def _apply(self, name: str, output: ControllerOutput, t: float) -> None:
        if output.updated:
            self.scheduler.set_contribution(name, output.offsets, t,
                                            effective_cycle=max(output.cycle_index, 0))
            self.updates[name] += 1

    def command(self, k: int, t: float, state: np.ndarray, model: Any) -> np.ndarray:
        """Advance the loop to step ``k`` at time ``t``; return the held servo command.

        Parameters
        ----------
        k : int
            Index of the integration step (row of the logged columns).
        t : float
            Time of the step, s.
        state : ndarray
            The model's state at ``t``.
        model : object
            The fish_sim core model (its ``rpy`` and ``position`` of ``state`` are sensed).

        Returns
        -------
        ndarray, shape (4,)
            Commanded joint angles, rad, paper order, held until the next command instant.
        """
        if self._next_command * self._command_period <= t + 1e-9:
            while self._next_command * self._command_period <= t + 1e-9:
                self._next_command += 1
            joint_command = self.scheduler.step(t)
            # Joints that neither the gait nor a controller drives keep the scenario's own
            # open-loop input (validation leaves only those non-zero).
            self._command = (np.array(joint_command.angles, dtype=float)
                             + self.scenario.joint_command(t))
            self._gait_state = joint_command.state
            for name, controller in self.controllers.items():
                self._apply(name, controller.update(t, None, self._gait_state), t)
        if "heading" in self.controllers:
            controller = self.controllers["heading"]
            target = self.scenario.heading.target(t)
            if target != controller.setpoint:
                controller.set_setpoint(target)
            for yaw in self.compass.samples(t, model.rpy(state)):
                self._measured["heading"] = yaw
                self._apply("heading", controller.update(t, yaw, self._gait_state), t)
        if "depth" in self.controllers:
            controller = self.controllers["depth"]
            depth = -float(model.position(state)[2])
            for reading in self.depth_sensor.samples(t, depth):
                self._measured["depth"] = reading
                self._apply("depth", controller.update(t, reading, self._gait_state), t)
        log = self._log
        log["cycle_index"][k] = self._gait_state.cycle_index
        if "depth" in self.controllers:
            log["depth_measured"][k] = self._measured["depth"]
            log["depth_setpoint"][k] = self.controllers["depth"].setpoint
            log["fin_angle"][k] = self.controllers["depth"].output
        if "heading" in self.controllers:
            log["yaw_measured"][k] = self._measured["heading"]
            log["heading_setpoint"][k] = self.controllers["heading"].setpoint
            log["tail_bias"][k] = self.controllers["heading"].output
        return self._command

    def columns(self) -> dict[str, np.ndarray]:
        """Return the closed-loop CSV columns (only those of the active controllers)."""
        keep = ["cycle_index"]
        if "depth" in self.controllers:
            keep += ["depth_measured", "depth_setpoint", "fin_angle"]
        if "heading" in self.controllers:
            keep += ["yaw_measured", "heading_setpoint", "tail_bias"]
        return {name: self._log[name] for name in keep}

