"""Tests of compass <-> REP-103 conversions (the generic rotations: fish_graph's tests)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fish_drivers.core.orientation import (
    compass_to_quaternion,
    compass_to_rep103,
    enu_yaw_to_heading,
    heading_to_enu_yaw,
    orientation_covariance,
    rep103_to_compass,
    wrap_360,
)
from fish_graph.rotations import rotation_from_rpy

# NED -> ENU swaps x/y and flips z; FLU -> FRD flips y and z.
T_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FRD_FLU = np.diag([1.0, -1.0, -1.0])


@pytest.mark.parametrize(
    ("heading", "declination", "yaw"),
    [
        (0.0, 0.0, math.pi / 2),  # magnetic north = true north -> +y (north) in ENU
        (90.0, 0.0, 0.0),  # east
        (180.0, 0.0, -math.pi / 2),  # south
        (270.0, 0.0, math.pi),  # west (wrapped to +pi)
        (0.0, 15.0, math.radians(75.0)),  # magnetic north 15 deg east of true north
        (345.0, 15.0, math.pi / 2),  # heading 345 magnetic = true north
        (359.9, 0.0, math.radians(90.1)),
    ],
)
def test_heading_to_enu_yaw(heading, declination, yaw):
    assert heading_to_enu_yaw(heading, declination) == pytest.approx(yaw, abs=1e-12)
    assert enu_yaw_to_heading(yaw, declination) == pytest.approx(wrap_360(heading), abs=1e-9)


def test_wraps():
    assert wrap_360(360.0) == 0.0
    assert wrap_360(-0.1) == pytest.approx(359.9)
    assert wrap_360(-1e-17) == 0.0  # 360 - 1e-17 rounds to 360.0, which must wrap
    assert math.copysign(1.0, wrap_360(-0.0)) == 1.0
    for a in np.linspace(-20, 20, 101):
        assert 0.0 <= wrap_360(math.degrees(a)) < 360.0


def test_compass_euler_is_the_same_rotation_as_rep103_euler():
    rng = np.random.default_rng(3)
    for _ in range(200):
        heading = rng.uniform(0, 360)
        pitch, roll = rng.uniform(-60, 60, 2)
        decl = rng.uniform(-30, 30)
        r_ned_frd = rotation_from_rpy(
            (math.radians(roll), math.radians(pitch), math.radians(heading + decl))
        )
        expected = T_ENU_NED @ r_ned_frd @ F_FRD_FLU
        roll_r, pitch_r, yaw_r = compass_to_rep103(heading, pitch, roll, decl)
        assert_allclose(rotation_from_rpy((roll_r, pitch_r, yaw_r)), expected, atol=1e-12)
        q = compass_to_quaternion(heading, pitch, roll, decl)
        assert np.linalg.norm(q) == pytest.approx(1.0) and q[3] >= 0.0
        assert_allclose(Rotation.from_quat(q).as_matrix(), expected, atol=1e-12)
        back = rep103_to_compass(roll_r, pitch_r, yaw_r, decl)
        assert back[0] == pytest.approx(heading, abs=1e-9)
        assert back[1:] == pytest.approx((pitch, roll), abs=1e-9)


def test_sign_conventions_physically():
    # Nose up 10 deg on the compass: body x (forward) points upwards in ENU.
    r = rotation_from_rpy(compass_to_rep103(90.0, 10.0, 0.0))
    forward = r @ [1.0, 0.0, 0.0]
    assert forward[2] == pytest.approx(math.sin(math.radians(10)))
    assert forward[0] > 0.9  # heading 90 = east = ENU +x
    # Right side down 10 deg: body y (left) points upwards.
    r = rotation_from_rpy(compass_to_rep103(0.0, 0.0, 10.0))
    left = r @ [0.0, 1.0, 0.0]
    assert left[2] == pytest.approx(math.sin(math.radians(10)))
    # A device with the opposite tilt conventions is handled by the flags.
    a = compass_to_rep103(0.0, 5.0, -7.0)
    b = compass_to_rep103(
        0.0, -5.0, 7.0, pitch_nose_up_positive=False, roll_right_down_positive=False
    )
    assert a == pytest.approx(b)
    assert rep103_to_compass(*a, pitch_nose_up_positive=False) == pytest.approx((0.0, -5.0, -7.0))


def test_quaternion_examples():
    s = math.sqrt(0.5)
    assert_allclose(compass_to_quaternion(0.0, 0.0, 0.0), [0, 0, s, s], atol=1e-15)
    assert_allclose(compass_to_quaternion(90.0, 0.0, 0.0), [0, 0, 0, 1], atol=1e-15)


def test_orientation_covariance():
    c = orientation_covariance(1.0, 0.4)
    assert c.shape == (3, 3)
    assert_allclose(np.diag(c), np.radians([0.4, 0.4, 1.0]) ** 2)
    assert np.count_nonzero(c - np.diag(np.diag(c))) == 0
