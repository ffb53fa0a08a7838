"""Summary of a run: settling, overshoot and final errors of the loops, path and pose.

The same code summarises a headless run (:func:`fish_bringup.headless.runner.run_scenario`) and a
recording of the ROS graph (:func:`fish_bringup.graph.supervisor.run_through_graph`), so the two
can be compared number for number. Units and frames as in :mod:`fish_bringup.results.trajectory`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fish_bringup.results.trajectory import RunResult, path_length

#: Tolerances of the settling time: depth m, heading rad.
DEPTH_TOLERANCE = 0.02
HEADING_TOLERANCE = math.radians(2.0)
#: The trajectory metrics of a run (:func:`trajectory_metrics`): name -> (unit,
#: description), in CSV column order.
TRAJECTORY_METRIC_TABLE = {
    "forward_speed": ("m/s", "displacement along the initial heading per second"),
    "lateral_speed": ("m/s", "displacement to the left of the initial heading per second"),
    "net_speed": ("m/s", "straight-line distance per second"),
    "mean_speed": ("m/s", "path length per second"),
    "path_length": ("m", "length of the body-centre path"),
    "yaw_rate": ("rad/s", "net yaw change per second (counter-clockwise positive)"),
    "yaw_change": ("rad", "net yaw change, unwrapped"),
    "depth_change": ("m", "final minus initial depth (positive deeper)"),
    "pitch_change": ("rad", "final minus initial pitch"),
    "roll_change": ("rad", "final minus initial roll"),
}
#: Closed-loop metrics (:func:`loop_metrics` defines each: bands, windows, signs): name ->
#: (unit, description), in CSV column order. NaN for a loop the scenario does not have or
#: that never settles.
CLOSED_LOOP_METRICS = {
    "settling_time": (
        "s",
        "from the last setpoint change until the cycle-averaged error "
        f"stays within {DEPTH_TOLERANCE * 100:g} cm / "
        f"{math.degrees(HEADING_TOLERANCE):g} deg; the later of the loops",
    ),
    "overshoot": ("fraction", "largest cycle-averaged excursion past the target, over the step"),
    "depth_error": ("m", "mean |depth - target| over the last gait cycle"),
    "depth_mean_error": ("m", "mean depth - target over the last gait cycle (+ too deep)"),
    "heading_error": ("rad", "mean |yaw - target| over the last gait cycle"),
    "heading_mean_error": (
        "rad",
        "mean yaw - target over the last gait cycle (+ counter-clockwise)",
    ),
}


def cycle_mean(t: np.ndarray, signal: np.ndarray, period: float) -> np.ndarray:
    """Trailing moving average of ``signal`` over one gait period.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Uniformly spaced times, s.
    signal : ndarray, shape (n,)
        Samples.
    period : float
        Averaging window, s.

    Returns
    -------
    ndarray, shape (n,)
        Mean of the samples in ``(t - period, t]``; the first ``period`` averages what exists.
    """
    signal = np.asarray(signal, dtype=float)
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    width = max(1, int(round(period / dt))) if dt > 0 else 1
    csum = np.concatenate(([0.0], np.cumsum(signal)))
    idx = np.arange(len(signal))
    lo = np.maximum(idx + 1 - width, 0)
    return (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)


def settling_metrics(
    t: np.ndarray,
    value: np.ndarray,
    target: np.ndarray,
    t_change: float,
    period: float,
    tolerance: float,
) -> dict[str, float | None]:
    """Settling time, overshoot and final error of a cycle-averaged response.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time, s.
    value, target : ndarray, shape (n,)
        Measured quantity and its setpoint (same units: m or rad).
    t_change : float
        Time of the last setpoint change, s (0 for a constant setpoint).
    period : float
        Gait cycle period, s; the body's oscillation at the gait frequency is removed with a
        trailing one-period moving average before any metric is taken.
    tolerance : float
        Settling band, same unit as ``value``.

    Returns
    -------
    dict
        ``error`` mean |target - value| over the last gait cycle (raw signal, not averaged,
        so it includes the body's oscillation at the gait frequency); ``mean_error`` mean of
        ``value - target`` over the last cycle (signed; the oscillation averages out);
        ``settling_time`` s after ``t_change`` from which the averaged error stays inside
        the band to the end (None if it never does, or only within the last cycle);
        ``overshoot`` largest excursion of the averaged value past the final target, in the
        direction of the last step, after ``t_change`` (>= 0, same unit);
        ``overshoot_fraction`` the same divided by the size of the last step (None for a
        step smaller than the tolerance).
    """
    t = np.asarray(t, dtype=float)
    value = np.asarray(value, dtype=float)
    target = np.asarray(target, dtype=float)
    last = t >= t[-1] - period
    error = float(np.mean(np.abs(target[last] - value[last])))
    mean_error = float(np.mean(value[last] - target[last]))
    averaged = cycle_mean(t, value, period)
    after = t >= t_change
    final_target = float(target[-1])
    outside = np.abs(averaged - target) > tolerance
    outside &= after
    settling = None
    if not outside[-1]:
        idx = np.nonzero(outside)[0]
        first_inside = (idx[-1] + 1) if len(idx) else int(np.argmax(after))
        if t[-1] - t[first_inside] >= period:
            settling = float(t[first_inside] - t_change)
    start_index = int(np.argmax(after))
    start_value = float(averaged[start_index]) if t_change > 0 else float(value[0])
    step = final_target - start_value
    overshoot = 0.0
    if abs(step) > 0:
        excursion = np.sign(step) * (averaged[after] - final_target)
        overshoot = max(0.0, float(np.max(excursion)))
    fraction = overshoot / abs(step) if abs(step) >= tolerance else None
    return {
        "error": error,
        "mean_error": mean_error,
        "settling_time": settling,
        "overshoot": overshoot,
        "overshoot_fraction": fraction,
    }


def trajectory_metrics(
    duration: float,
    position0: np.ndarray,
    position1: np.ndarray,
    rpy0: np.ndarray,
    rpy1: np.ndarray,
    path_length: np.ndarray,
    yaw_change: np.ndarray,
) -> dict[str, np.ndarray]:
    """Compute the trajectory metrics (:data:`TRAJECTORY_METRIC_TABLE`) from the ends of runs.

    Vectorised over vehicles, so a batch needs only its first and last states; the run
    summary (:func:`summarize`) takes its speeds and path from the same function.

    Parameters
    ----------
    duration : float
        s.
    position0, position1 : array_like, shape (N, 3)
        Initial and final positions, world ENU, m.
    rpy0, rpy1 : array_like, shape (N, 3)
        Initial and final roll, pitch, yaw, rad.
    path_length : array_like, shape (N,)
        m.
    yaw_change : array_like, shape (N,)
        Unwrapped net yaw change, rad.

    Returns
    -------
    dict of str to numpy.ndarray, shape (N,)
    """
    position0, position1 = np.atleast_2d(position0), np.atleast_2d(position1)
    rpy0, rpy1 = np.atleast_2d(rpy0), np.atleast_2d(rpy1)
    displacement = position1 - position0
    yaw0 = rpy0[:, 2]
    heading = np.column_stack([np.cos(yaw0), np.sin(yaw0)])
    forward = (displacement[:, :2] * heading).sum(axis=1)
    lateral = displacement[:, 1] * heading[:, 0] - displacement[:, 0] * heading[:, 1]
    distance = np.sqrt((displacement * displacement).sum(axis=1))
    path_length = np.asarray(path_length, dtype=float)
    yaw_change = np.asarray(yaw_change, dtype=float)

    def wrapped(angle: np.ndarray) -> np.ndarray:
        return np.pi - (np.pi - angle) % (2.0 * np.pi)

    return {
        "forward_speed": forward / duration,
        "lateral_speed": lateral / duration,
        "net_speed": distance / duration,
        "mean_speed": path_length / duration,
        "path_length": path_length,
        "yaw_rate": yaw_change / duration,
        "yaw_change": yaw_change,
        "depth_change": -(displacement[:, 2]),
        "pitch_change": wrapped(rpy1[:, 1] - rpy0[:, 1]),
        "roll_change": wrapped(rpy1[:, 0] - rpy0[:, 0]),
    }


def run_metrics(result: RunResult) -> dict[str, float]:
    """Metrics of one ``fish run`` result (:func:`fish_bringup.headless.runner.run_scenario`)."""
    tr = result.trajectory
    duration = float(tr.t[-1] - tr.t[0])
    metrics = trajectory_metrics(
        duration,
        tr.position[0],
        tr.position[-1],
        tr.rpy[0],
        tr.rpy[-1],
        [path_length(tr.position)],
        [tr.rpy[-1, 2] - tr.rpy[0, 2]],
    )
    return {name: float(value[0]) for name, value in metrics.items()}


def summarize(result: RunResult) -> dict[str, Any]:
    """Return the JSON summary of a run (plain floats, lists, None; no NaN).

    Keys
    ----
    ``scenario``, ``model``: source file and model name. ``duration`` s, ``dt`` s, ``steps``.
    ``position`` [x, y, z] final, world ENU, m. ``rpy`` [roll, pitch, yaw] final, rad, yaw
    unwrapped. ``initial_position`` m. ``displacement`` [dx, dy, dz] m, ``distance`` m
    (straight line), ``path_length`` m (along the path), ``mean_speed`` m/s
    (path_length / duration), ``net_speed`` m/s (distance / duration). ``yaw_change`` rad,
    ``depth`` final m (positive down), ``depth_range`` [min, max] m. ``body_velocity`` and
    ``body_angular_velocity`` final, body frame. ``mean_body_velocity`` over the last
    quarter of the run. ``wall_time`` s. Closed loop, per controller (null when absent):
    ``depth_error`` m, ``heading_error`` rad (mean |error| over the last gait cycle),
    ``depth_mean_error`` m (mean depth - target, positive too deep), ``heading_mean_error``
    rad (mean yaw - target, positive counter-clockwise of it) over the last gait cycle,
    ``depth_settling_time``, ``heading_settling_time`` s, ``depth_overshoot`` m,
    ``heading_overshoot`` rad; and ``settling_time`` s (the later of the active loops, null
    if any never settles) and ``overshoot`` (largest overshoot of the active loops as a
    fraction of its step). ``peak_joint_torque`` [4] N m, the largest |servo torque| of each
    joint, and ``envelope_fraction`` [4], the fraction of the recorded instants at which
    each servo is at its torque-speed envelope (null without joint torques: simplified
    model, or a recording without ``/joint_states`` effort). ``mean_power`` W, the servos'
    mean positive mechanical power over the last quarter of the run, and ``cost_of_transport``
    (dimensionless), that power over m g times the horizontal speed made good there
    (:func:`servo_power`; null without joint torques). With ``navigation``
    (:func:`navigation_metrics`, null without): ``waypoints_reached``, ``mission_time`` s,
    ``waypoint_times`` s and ``arrival_errors`` m per waypoint, ``cross_track_rms`` and
    ``cross_track_max`` m, ``estimate_error_rms`` and ``estimate_error_max`` m,
    ``estimate_within_2sigma``.
    """
    s = result.scenario
    tr = result.trajectory
    duration = float(tr.t[-1] - tr.t[0])
    disp = tr.position[-1] - tr.position[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        ends = run_metrics(result)
    tail = tr.t >= tr.t[-1] - 0.25 * duration
    out = {
        "scenario": s.source,
        "model": s.model,
        "duration": duration,
        "dt": result.dt,
        "steps": result.steps,
        "position": tr.position[-1].tolist(),
        "rpy": tr.rpy[-1].tolist(),
        "initial_position": tr.position[0].tolist(),
        "displacement": disp.tolist(),
        "distance": float(np.linalg.norm(disp)),
        "path_length": ends["path_length"],
        "mean_speed": ends["mean_speed"] if duration > 0 else 0.0,
        "net_speed": ends["net_speed"] if duration > 0 else 0.0,
        "yaw_change": ends["yaw_change"],
        "depth": float(tr.depth[-1]),
        "depth_range": [float(np.min(tr.depth)), float(np.max(tr.depth))],
        "body_velocity": tr.velocity[-1].tolist(),
        "body_angular_velocity": tr.angular_velocity[-1].tolist(),
        "mean_body_velocity": tr.velocity[tail].mean(axis=0).tolist(),
        "wall_time": result.wall_time,
        "peak_joint_torque": (
            None if tr.torque is None else np.abs(tr.torque).max(axis=0).tolist()
        ),
        "envelope_fraction": (
            None if tr.at_envelope is None else tr.at_envelope.mean(axis=0).tolist()
        ),
        **servo_power(result, tail),
    }
    out.update(closed_loop_summary(result))
    out.update(navigation_summary(result))
    return _clean(out)


def servo_power(result: RunResult, rows: np.ndarray) -> dict[str, float | None]:
    """Return ``mean_power`` (W) and ``cost_of_transport`` over the samples ``rows``.

    The power is the servos' positive mechanical work rate
    (:func:`fish_sim.core.joint_torque.mechanical_power`, negative work not recovered),
    averaged over the samples; the cost of transport is that power over m g (the vehicle's
    total mass and gravity) times the horizontal distance made good over their time span.
    Both None without joint torques; the cost None when the fish made no way.
    """
    from fish_sim.core.joint_torque import mechanical_power

    tr = result.trajectory
    if tr.torque is None or tr.joint_rates is None or rows.sum() < 2:
        return {"mean_power": None, "cost_of_transport": None}
    power = float(mechanical_power(tr.torque[rows], tr.joint_rates[rows]).mean())
    t, xy = tr.t[rows], tr.position[rows, :2]
    speed = float(np.linalg.norm(xy[-1] - xy[0]) / (t[-1] - t[0]))
    try:
        vehicle = result.scenario.load_vehicle()
    except (OSError, ValueError, KeyError, TypeError):  # a recording's vehicle not found here
        return {"mean_power": power, "cost_of_transport": None}
    weight = vehicle.total_mass * vehicle.gravity
    cost = power / (weight * speed) if speed > 0.0 else None
    return {"mean_power": power, "cost_of_transport": cost}


def closed_loop_summary(result: RunResult) -> dict[str, float | None]:
    """Closed-loop keys of :func:`summarize` (all None for an open-loop run)."""
    s = result.scenario
    tr = result.trajectory
    if not s.closed_loop or s.navigation is not None:
        # Under navigation the setpoints are the guidance's, not the scenario's: the
        # navigation metrics say how the loops did.
        return dict.fromkeys(LOOP_METRICS)
    return loop_metrics(s, tr.t, tr.depth, tr.rpy[:, 2], result.loop.period)


#: Keys of :func:`loop_metrics`, in order.
LOOP_METRICS = (
    "depth_error",
    "heading_error",
    "depth_mean_error",
    "heading_mean_error",
    "depth_settling_time",
    "heading_settling_time",
    "depth_overshoot",
    "heading_overshoot",
    "settling_time",
    "overshoot",
)


def loop_metrics(
    scenario: Any, t: np.ndarray, depth: np.ndarray, yaw: np.ndarray, period: float
) -> dict[str, float | None]:
    """Settling, overshoot and errors of a closed-loop run's active loops.

    Every figure is taken by :func:`settling_metrics` on the true depth and yaw (not the
    measured ones) with the gait cycle ``period``; a loop the scenario does not have gives
    None.

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Its depth setpoint (m) and heading schedule (rad).
    t : numpy.ndarray, shape (n,)
        Uniform times of the run, s.
    depth : numpy.ndarray, shape (n,)
        True depth, m positive down.
    yaw : numpy.ndarray, shape (n,)
        True ENU yaw, rad, unwrapped.
    period : float
        Gait cycle period, s.

    Returns
    -------
    dict
        ``depth_error`` m and ``heading_error`` rad: mean |target - value| over the last
        gait cycle (raw, so the body's oscillation at the gait frequency is in it);
        ``depth_mean_error`` m (depth - target: positive too deep) and
        ``heading_mean_error`` rad (yaw - target: positive counter-clockwise of it), the
        signed means over the last gait cycle; ``depth_settling_time``,
        ``heading_settling_time`` s after the last setpoint change (0 for depth) from which
        the one-cycle trailing average stays within the band (:data:`DEPTH_TOLERANCE`
        0.02 m, :data:`HEADING_TOLERANCE` 2 deg) to the end, with at least one cycle left
        (None if not); ``depth_overshoot`` m, ``heading_overshoot`` rad: the largest
        excursion of the averaged value past the final target in the direction of the last
        step, after that step (>= 0); ``settling_time`` s: the later of the active loops'
        (None if any never settles); ``overshoot``: the largest overshoot of the active
        loops as a fraction of its step, dimensionless (None when every step is within the
        band).
    """
    out = dict.fromkeys(LOOP_METRICS)
    settle, fractions = [], []
    if scenario.depth is not None:
        m = settling_metrics(
            t, depth, np.full(len(t), scenario.depth.setpoint), 0.0, period, DEPTH_TOLERANCE
        )
        out.update(
            depth_error=m["error"],
            depth_mean_error=m["mean_error"],
            depth_settling_time=m["settling_time"],
            depth_overshoot=m["overshoot"],
        )
        settle.append(m["settling_time"])
        fractions.append(m["overshoot_fraction"])
    if scenario.heading is not None:
        target = scenario.heading.target(t)
        m = settling_metrics(
            t,
            yaw,
            unwrap_target(target, yaw),
            scenario.heading.last_change,
            period,
            HEADING_TOLERANCE,
        )
        out.update(
            heading_error=m["error"],
            heading_mean_error=m["mean_error"],
            heading_settling_time=m["settling_time"],
            heading_overshoot=m["overshoot"],
        )
        settle.append(m["settling_time"])
        fractions.append(m["overshoot_fraction"])
    out["settling_time"] = None if any(x is None for x in settle) else max(settle)
    fractions = [f for f in fractions if f is not None]
    out["overshoot"] = max(fractions) if fractions else None
    return out


def unwrap_target(target: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Shift each heading target by whole turns to the branch nearest the unwrapped yaw.

    Parameters
    ----------
    target : ndarray, shape (n,)
        Heading targets, ENU yaw, rad (any branch).
    yaw : ndarray, shape (n,)
        Unwrapped yaw at the same instants, rad.

    Returns
    -------
    ndarray, shape (n,)
        ``target + 2 pi k`` with the whole number ``k`` that brings it nearest ``yaw``.
    """
    return target + 2 * np.pi * np.round((yaw - target) / (2 * np.pi))


def _finite_or_none(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x + 0.0 if math.isfinite(x) else None  # + 0.0: no "-0.0" in the JSON


def _clean(obj: Any) -> Any:
    """Replace NaN/inf by None and numpy scalars by Python numbers, recursively."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return _finite_or_none(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def format_summary(summary: dict[str, Any]) -> str:
    """Human-readable lines of a summary."""
    lines = [
        f"scenario   {summary['scenario']} (model {summary['model']}, "
        f"{summary['duration']:g} s, dt {summary['dt']:.3g} s, {summary['steps']} steps, "
        f"{summary['wall_time']:.2f} s wall)",
        "position   x {:.4f}  y {:.4f}  z {:.4f} m (world ENU)".format(*summary["position"]),
        "attitude   roll {:.4f}  pitch {:.4f}  yaw {:.4f} rad (yaw unwrapped)".format(
            *summary["rpy"]
        ),
        f"path       {summary['path_length']:.4f} m, mean speed {summary['mean_speed']:.4f} "
        f"m/s, net {summary['net_speed']:.4f} m/s, yaw change {summary['yaw_change']:.4f} rad",
    ]
    for name, unit in (("depth", "m"), ("heading", "rad")):
        if summary.get(f"{name}_error") is not None:
            settle = summary[f"{name}_settling_time"]
            settle = "never" if settle is None else f"{settle:.2f} s"
            lines.append(
                f"{name:<10} error {summary[f'{name}_error']:.4f} {unit} (last cycle; "
                f"mean {summary[f'{name}_mean_error']:+.4f}), "
                f"settling {settle}, overshoot {summary[f'{name}_overshoot']:.4f} "
                f"{unit}"
            )
    if summary.get("waypoints_reached") is not None:
        times = ", ".join("-" if v is None else f"{v:.1f}" for v in summary["waypoint_times"])
        lines += [
            f"waypoints  {summary['waypoints_reached']:.0f} of {len(summary['waypoint_times'])} "
            f"reached at {times} s; cross-track RMS {summary['cross_track_rms']:.3f} m, "
            f"max {summary['cross_track_max']:.3f} m",
            f"estimate   error RMS {summary['estimate_error_rms']:.3f} m, max "
            f"{summary['estimate_error_max']:.3f} m, "
            f"{100 * summary['estimate_within_2sigma']:.1f} % inside its 2-sigma ellipse",
        ]
    return "\n".join(lines)


#: Navigation metrics of a run with ``navigation:`` (:func:`navigation_metrics` defines
#: each): name -> (unit, description), in CSV column order. NaN without navigation.
NAVIGATION_METRICS = {
    "waypoints_reached": ("count", "waypoints the guidance reached"),
    "mission_time": ("s", "time at which the last waypoint was reached (NaN: not reached)"),
    "cross_track_rms": ("m", "RMS of the true distance to the leg followed, while a goal runs"),
    "cross_track_max": ("m", "largest true distance to the leg followed, while a goal runs"),
    "estimate_error_rms": ("m", "RMS horizontal distance of the estimate from the truth"),
    "estimate_error_max": ("m", "largest horizontal distance of the estimate from the truth"),
    "estimate_within_2sigma": (
        "fraction",
        "of the samples whose horizontal error lies inside the estimate's 2-sigma ellipse "
        "(95.4 % for a consistent estimate)",
    ),
}
#: chi^2 with 2 degrees of freedom at the probability of 2 sigma in one dimension (95.45 %).
TWO_SIGMA_CHI2_2DOF = -2.0 * math.log(1.0 - math.erf(2.0 / math.sqrt(2.0)))


def true_cross_track(
    waypoints: np.ndarray, position: np.ndarray, waypoint: np.ndarray
) -> np.ndarray:
    """Return the truth's distance to the left of the leg being followed, m, per row.

    Parameters
    ----------
    waypoints : ndarray, shape (N, 3)
        Map ENU, m; the first leg starts at ``position[0]``, the next ones at a waypoint.
    position : ndarray, shape (n, 3)
        The truth's body centre, m.
    waypoint : ndarray, shape (n,)
        The index of the waypoint headed for (the ``waypoint`` column).

    Returns
    -------
    ndarray, shape (n,)
        NaN where no leg is followed (before the first boundary, after the last waypoint)
        and on a leg straight up or down.
    """
    ends = waypoints[:, :2]
    starts = np.vstack([position[0, :2], ends[:-1]])
    cross = np.full(len(position), np.nan)
    active = np.isfinite(waypoint) & (waypoint < len(waypoints))
    leg = waypoint[active].astype(int)
    direction = ends[leg] - starts[leg]
    relative = position[active, :2] - starts[leg]
    with np.errstate(invalid="ignore", divide="ignore"):
        cross[active] = (
            direction[:, 0] * relative[:, 1] - direction[:, 1] * relative[:, 0]
        ) / np.hypot(direction[:, 0], direction[:, 1])
    cross[~np.isfinite(cross)] = np.nan
    return cross


def navigation_metrics(
    waypoints: np.ndarray, position: np.ndarray, t: np.ndarray, extra: dict[str, np.ndarray]
) -> dict[str, Any]:
    """Cross-track, arrival and estimate metrics of a navigation run.

    Parameters
    ----------
    waypoints : ndarray, shape (N, 3)
        The goal's waypoints, map ENU, m.
    position : ndarray, shape (n, 3)
        The truth's body centre, m (the first row is where the first leg starts, as the
        guidance takes the first estimate).
    t : ndarray, shape (n,)
        Time, s.
    extra : dict
        The run's navigation columns (:data:`fish_bringup.results.trajectory.
        NAVIGATION_COLUMNS`): ``waypoint`` (index headed for), the estimate and its
        covariance.

    Returns
    -------
    dict
        :data:`NAVIGATION_METRICS`, plus ``waypoint_times`` (s, each waypoint's reach time,
        None if not reached) and ``arrival_errors`` (m, the truth's 3-D distance to each
        waypoint at that time, None if not reached).
    """
    waypoints = np.asarray(waypoints, dtype=float)
    target = extra["waypoint"]
    times: list[float | None] = []
    errors: list[float | None] = []
    for i, waypoint in enumerate(waypoints):
        reached = np.nonzero(target > i)[0]
        if len(reached):
            k = int(reached[0])
            times.append(float(t[k]))
            errors.append(float(np.linalg.norm(position[k] - waypoint)))
        else:
            times.append(None)
            errors.append(None)
    cross = true_cross_track(waypoints, position, target)
    cross = cross[np.isfinite(cross)]
    error = np.column_stack(
        [extra["estimate_x"] - position[:, 0], extra["estimate_y"] - position[:, 1]]
    )
    known = np.all(np.isfinite(error), axis=1)
    error = error[known]
    cov = np.stack(
        [
            np.column_stack([extra["estimate_var_x"], extra["estimate_cov_xy"]]),
            np.column_stack([extra["estimate_cov_xy"], extra["estimate_var_y"]]),
        ],
        axis=1,
    )[known]
    nees = np.einsum("ki,ki->k", error, np.linalg.solve(cov, error[:, :, None])[:, :, 0])
    distance = np.hypot(error[:, 0], error[:, 1])
    reached_all = times[-1] is not None
    return {
        "waypoints_reached": float(sum(time is not None for time in times)),
        "mission_time": times[-1] if reached_all else math.nan,
        "cross_track_rms": float(np.sqrt(np.mean(cross**2))) if len(cross) else math.nan,
        "cross_track_max": float(np.max(np.abs(cross))) if len(cross) else math.nan,
        "estimate_error_rms": float(np.sqrt(np.mean(distance**2))) if len(error) else math.nan,
        "estimate_error_max": float(np.max(distance)) if len(error) else math.nan,
        "estimate_within_2sigma": (
            float(np.mean(nees <= TWO_SIGMA_CHI2_2DOF)) if len(error) else math.nan
        ),
        "waypoint_times": times,
        "arrival_errors": errors,
    }


def guidance_columns(
    navigation: Any, cycle_index: np.ndarray, estimate: np.ndarray
) -> dict[str, np.ndarray]:
    """Return the path follower's ``waypoint`` and ``cross_track`` columns from its inputs.

    A recording of the graph holds the estimates and the gait states the path follower
    acted on, not its guidance state: the same line-of-sight guidance
    (:class:`fish_control.core.guidance.LineOfSight`) run on the estimate held at each
    gait-cycle boundary gives it, as the node computed it.

    Parameters
    ----------
    navigation : fish_bringup.scenario.model.Navigation
        The scenario's waypoints, acceptance radius and lookahead.
    cycle_index : ndarray, shape (n,)
        The gait state's cycle at each row.
    estimate : ndarray, shape (n, 3)
        The estimate at each row, m, map ENU (NaN before the first).
    """
    from fish_control.core.guidance import LineOfSight

    guidance = LineOfSight(
        navigation.waypoints, navigation.acceptance_radius, navigation.lookahead
    )
    waypoint = np.full(len(cycle_index), np.nan)
    cross = np.full(len(cycle_index), np.nan)
    cycle, last = None, None
    for k, index in enumerate(cycle_index):
        if index != cycle:
            cycle = index
            if np.all(np.isfinite(estimate[k])) and not (last is not None and last.done):
                last = guidance.update(estimate[k])
        if last is not None:
            waypoint[k], cross[k] = last.waypoint, last.cross_track
    return {"waypoint": waypoint, "cross_track": cross}


def navigation_summary(result: RunResult) -> dict[str, Any]:
    """Navigation keys of :func:`summarize` (None for a run without navigation)."""
    nav = result.scenario.navigation
    if nav is None:
        return dict.fromkeys([*NAVIGATION_METRICS, "waypoint_times", "arrival_errors"])
    tr = result.trajectory
    extra = with_guidance(nav, tr.extra)
    return navigation_metrics(np.asarray(nav.waypoints), tr.position, tr.t, extra)


def with_guidance(navigation: Any, extra: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Return a run's columns with the guidance's, computed from the estimate if absent.

    A headless run logs ``waypoint`` and ``cross_track``; a recording of the graph holds
    the estimate and the gait states, from which :func:`guidance_columns` gives them.

    Raises
    ------
    ValueError
        Neither the guidance's columns nor the estimate's.
    """
    extra = dict(extra)
    if "waypoint" not in extra and "estimate_x" in extra:
        estimate = np.column_stack([extra["estimate_x"], extra["estimate_y"], extra["estimate_z"]])
        extra |= guidance_columns(navigation, extra["cycle_index"], estimate)
    if "waypoint" not in extra:
        raise ValueError("a navigation run without the estimator's output")
    return extra
