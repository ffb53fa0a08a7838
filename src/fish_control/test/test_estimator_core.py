"""The estimator's front end: what each reading does to the position filter."""

import math

import numpy as np
import pytest

from fish_control.core.estimator import EstimatorSettings, PositionEstimator
from fish_control.core.position_filter import PositionFilter


def test_a_compass_reading_dead_reckons_along_the_previous_one():
    settings = EstimatorSettings(cruise_speed=0.25, initial_position=(1.0, 2.0))
    estimator = PositionEstimator(settings)
    assert estimator.position() is None
    assert estimator.compass(0.0, 0.0)
    assert estimator.compass(2.0, math.pi / 2)  # 2 s east, then it turns north
    assert estimator.compass(3.0, math.pi / 2)  # 1 s north
    reference = PositionFilter(0.0, (1.0, 2.0), 5.0, 0.3, settings.filter)
    reference.predict(2.0, 0.25, 0.0)
    reference.predict(3.0, 0.25, math.pi / 2)
    np.testing.assert_array_equal(estimator.filter.mean, reference.mean)
    np.testing.assert_allclose(estimator.position(), [1.5, 2.25, 0.0], atol=1e-12)
    estimator.depth_reading(0.4)
    assert estimator.position()[2] == pytest.approx(-0.4)
    assert estimator.forward_speed() == pytest.approx(0.25)


def test_bad_readings_and_early_fixes_change_nothing():
    estimator = PositionEstimator(EstimatorSettings())
    assert not estimator.fix(0.0, [1.0, 1.0], np.eye(2))  # nothing to correct yet
    assert estimator.fixes_before_start == 1 and estimator.filter is None
    assert not estimator.compass(0.0, math.nan)
    assert estimator.filter is None
    estimator.compass(0.0, 0.3)
    estimator.depth_reading(math.inf)
    assert estimator.depth is None
    before = estimator.filter.mean
    assert not estimator.compass(1.0, math.nan)
    np.testing.assert_array_equal(estimator.filter.mean, before)


def _swim_with_fixes(fix_times):
    """Swim a slow turn at 0.2 m/s, believed 0.25, with fixes at ``fix_times``."""
    settings = EstimatorSettings(cruise_speed=0.25, initial_position=(1.0, -2.0))
    estimator = PositionEstimator(settings)
    rng = np.random.default_rng(3)
    true, history = np.array([1.0, -2.0]), []
    for k in range(401):
        t = 0.05 * k
        yaw = 0.02 * t
        if k:
            true = true + 0.2 * 0.05 * np.array([math.cos(yaw), math.sin(yaw)])
        estimator.compass(t, yaw)
        if any(abs(t - f) < 1e-9 for f in fix_times):
            estimator.fix(t, true + rng.normal(0.0, 0.1, 2), 0.01 * np.eye(2))
        history.append((t, estimator.position(), estimator.odometry(), estimator.map_to_odom()))
    return estimator, history


def test_the_odometry_is_continuous_and_the_fixes_move_map_to_odom_only():
    estimator, history = _swim_with_fixes(fix_times=(5.0, 10.0, 15.0))
    assert estimator.filter.accepted == 3
    odometry = np.array([h[2] for h in history])
    correction = np.array([h[3] for h in history])
    # Composition: map -> odom, then odom -> base_link, is the estimate, at every step.
    for _, estimate, odom, offset in history:
        np.testing.assert_allclose(offset + odom, estimate, atol=1e-12)
    # The odometry never jumps: each step moves it by at most the speed times the interval.
    steps = np.linalg.norm(np.diff(odometry[:, :2], axis=0), axis=1)
    assert steps.max() < 0.3 * 0.05
    # map -> odom starts as the identity, holds still between fixes and moves at each one.
    jumps = np.linalg.norm(np.diff(correction[:, :2], axis=0), axis=1)
    moved = {round(history[k + 1][0], 6) for k in np.flatnonzero(jumps > 1e-9)}
    assert moved == {5.0, 10.0, 15.0}
    np.testing.assert_array_equal(correction[0], [0.0, 0.0, 0.0])
    assert np.all(correction[:, 2] == 0.0)


def test_without_fixes_the_odometry_is_the_estimate():
    estimator, history = _swim_with_fixes(fix_times=())
    for _, estimate, odom, offset in history:
        np.testing.assert_allclose(odom, estimate, atol=1e-12)
        np.testing.assert_allclose(offset, 0.0, atol=1e-12)
    assert PositionEstimator(EstimatorSettings()).map_to_odom() is None
