"""The estimator's front end: compass, depth and acoustic fixes into the position filter.

One object for the ``estimator`` node and the headless loop, so that both turn the same
measurements into the same estimate:

* a compass reading ``(t, yaw)`` dead-reckons the filter to ``t`` along the previous
  reading's yaw (the inputs held over the interval, as the filter assumes), at the gait's
  cycle-averaged forward speed ``cruise_speed``; the first one starts the filter;
* a depth reading (m, positive down) is the estimate's z = -depth, measured directly;
* an acoustic fix ``(t_ping, [x, y], R)`` is taken at its own time however late it comes
  (:meth:`fish_control.core.position_filter.PositionFilter.fix`); one before the first
  compass reading is dropped (nothing to correct yet) and counted.

Odometry (REP-105 ``odom``, robot_localization's two-filter pattern with the fixes in the
map filter only): the estimator also dead-reckons a pose of its own that no fix moves, by
the filter's process model at the filter's current speed correction and drift angle over
each compass interval. It is continuous, as ``odom -> base_link`` must be; the fixes'
corrections all go into ``map -> odom``, the estimate minus the odometry (a translation: both
frames take the compass's yaw). The odometry starts at the first estimate, so ``map -> odom``
is the identity until the first fix moves the estimate. Between fixes the odometry moves as
the filter's mean does, so ``map -> odom`` changes only when a fix is taken.

Pure: no ROS client library, no clock; times are s on one shared origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fish_control.core.position_filter import FilterSettings, PositionFilter

__all__ = ["EstimatorSettings", "PositionEstimator"]


@dataclass(frozen=True)
class EstimatorSettings:
    """What the estimator starts from and its filter's noise model.

    Attributes
    ----------
    cruise_speed : float
        The gait's cycle-averaged forward speed, m/s (0: unknown, learnt from the fixes
        by the filter's correction state).
    initial_position : tuple of 2 float
        First estimate of x, y, map ENU, m.
    initial_position_std : float
        Its standard deviation, m.
    initial_speed_std : float
        Standard deviation of the speed correction before any fix, m/s.
    filter : FilterSettings
        The filter's noise model and memory.
    """

    cruise_speed: float = 0.0
    initial_position: tuple[float, float] = (0.0, 0.0)
    initial_position_std: float = 5.0
    initial_speed_std: float = 0.3
    filter: FilterSettings = field(default_factory=FilterSettings)


class PositionEstimator:
    """The position filter fed as the module docstring says.

    Parameters
    ----------
    settings : EstimatorSettings
    """

    def __init__(self, settings: EstimatorSettings) -> None:
        self.settings = settings
        self.filter: PositionFilter | None = None
        self.yaw: float | None = None
        self.depth: float | None = None
        self.fixes_before_start = 0
        self._odom: NDArray[np.float64] | None = None  # x, y in odom, m
        self._odom_t = 0.0  # s, time of the odometry

    def compass(self, t: float, yaw: float) -> bool:
        """Dead-reckon to ``t`` (s) and take ``yaw`` (rad, ENU) as the heading from now on.

        Returns whether the reading was used (a non-finite yaw is not).
        """
        if not math.isfinite(yaw):
            return False
        s = self.settings
        if self.filter is None:
            self.filter = PositionFilter(
                t, s.initial_position, s.initial_position_std, s.initial_speed_std, s.filter
            )
            self._odom, self._odom_t = self.filter.mean[:2], t
        elif t > self.filter.t and self.yaw is not None:
            self._dead_reckon_odometry(t)
            self.filter.predict(t, s.cruise_speed, self.yaw)
        self.yaw = float(yaw)
        return True

    def _dead_reckon_odometry(self, t: float) -> None:
        """Move the odometry to ``t`` along the held yaw, as the filter's mean moves."""
        assert self.filter is not None and self._odom is not None and self.yaw is not None
        if t <= self._odom_t:
            return
        _, _, correction, drift = self.filter.mean
        speed = self.settings.cruise_speed + correction
        course = self.yaw + drift
        step = speed * (t - self._odom_t)
        self._odom = self._odom + step * np.array([math.cos(course), math.sin(course)])
        self._odom_t = t

    def depth_reading(self, depth: float) -> None:
        """Take a depth reading, m positive down (a non-finite one is ignored)."""
        if math.isfinite(depth):
            self.depth = float(depth)

    def fix(self, t: float, position: ArrayLike, covariance: ArrayLike) -> bool:
        """Take an acoustic fix of ping time ``t`` (s): x, y (m, map) and their 2x2 covariance.

        Returns whether the filter took it (refused: an outlier, one older than the
        history, or one before the first compass reading).
        """
        if self.filter is None:
            self.fixes_before_start += 1
            return False
        return self.filter.fix(t, position, covariance)

    def position(self) -> NDArray[np.float64] | None:
        """Return the estimate ``[x, y, z]``, m, map ENU (z = -depth; 0 before a reading)."""
        if self.filter is None:
            return None
        x, y = self.filter.mean[:2]
        return np.array([x, y, -(self.depth or 0.0)])

    def odometry(self) -> NDArray[np.float64] | None:
        """Return the dead-reckoned ``[x, y, z]`` in ``odom``, m (z = -depth), or None.

        Continuous: no fix moves it (module docstring).
        """
        if self._odom is None:
            return None
        return np.array([*self._odom, -(self.depth or 0.0)])

    def map_to_odom(self) -> NDArray[np.float64] | None:
        """Return the translation of ``odom`` in ``map``, m: the estimate minus the odometry.

        z is 0 (both frames measure depth alike); no rotation (both take the compass's yaw).
        """
        estimate, odometry = self.position(), self.odometry()
        if estimate is None or odometry is None:
            return None
        return estimate - odometry

    def forward_speed(self) -> float:
        """Return the estimated forward speed, m/s: the cruise speed plus the correction."""
        correction = 0.0 if self.filter is None else float(self.filter.mean[2])
        return self.settings.cruise_speed + correction
