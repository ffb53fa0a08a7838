"""Lighthill's caudal model: the trailing-edge wake force, its limits, and the full model.

Lighthill (1971): the wake takes m (u w n - 1/2 w^2 t) from the fin at its trailing edge, so
the fin feels F_te = m (-u w n + 1/2 w^2 t); at small amplitude its mean forward part is
m/2 <h_t^2 - U^2 h_x^2> at the edge (Lighthill 1960), whatever the phase of h and h_x.
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fish_sim.core import ForceSwitches, load_vehicle, make_model, simulate
from fish_sim.core.lighthill import TrailingEdge, virtual_mass_per_length
from fish_sim.core.state_layout import SHAPE

# The Lighthill caudal model alone, on the paper's other laws (paper_printed.yaml).
PAPER_PRINTED = Path(__file__).resolve().parents[1] / "config" / "paper_printed.yaml"

VEHICLE = load_vehicle(PAPER_PRINTED, overrides={"options.caudal_model": "lighthill"})
OMEGA = 14.0
PEDUNCLE, CAUDAL = np.radians(24.0), np.radians(36.0)


def _tail_gait(caudal_sign):
    """Return the paper's 24 / 36 deg, 14 rad/s gait with the caudal joint's sign given."""

    def command(t):
        return np.array(
            [PEDUNCLE * np.sin(OMEGA * t), caudal_sign * CAUDAL * np.cos(OMEGA * t), 0.0, 0.0]
        )

    return command


def _rotation_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _mean_thrust_of_heave_and_pitch(edge, speed, heave, pitch, phase, samples=4096):
    """Mean forward force of the wake term on a heaving and pitching fin.

    The trailing edge moves at ``speed`` forward with lateral displacement heave sin(w t),
    the chord's angle is pitch sin(w t + phase). The fin's link twist is built from the edge's
    world velocity, so the edge's velocity goes through the model's projection. Returns
    (mean force, N; Lighthill's m/2 <h_t^2 - U^2 h_x^2> with h_x the chord's slope, N).
    """
    phases = 2.0 * np.pi * np.arange(samples) / samples
    lateral_rate = heave * OMEGA * np.cos(phases)
    angle = pitch * np.sin(phases + phase)
    angle_rate = pitch * OMEGA * np.cos(phases + phase)
    forward = []
    for h_t, theta, theta_t in zip(lateral_rate, angle, angle_rate, strict=True):
        rotation = _rotation_z(theta)
        omega = np.array([0.0, 0.0, theta_t])
        edge_velocity = rotation.T @ np.array([speed, h_t, 0.0])  # link frame
        origin_velocity = edge_velocity - np.cross(omega, [-VEHICLE.caudal_chord, 0.0, 0.0])
        velocity = edge.projection @ np.concatenate([omega, origin_velocity])
        force = edge.forces(velocity[None])[0]
        forward.append((rotation @ np.array([force[0], force[1], 0.0]))[0])
    lighthill = 0.5 * edge.virtual_mass * np.mean(lateral_rate**2 - speed**2 * angle**2)
    return np.mean(forward), lighthill


@pytest.mark.parametrize(
    "phase", [np.pi / 2, -np.pi / 2, 0.0], ids=["wave_to_tail", "wave_to_head", "in_phase"]
)
def test_small_amplitude_mean_thrust_is_lighthills(phase):
    # Edge velocity (U, h_t) and chord angle theta: F_x / m = h_t^2 cos(1 + sin^2)/2
    # - U^2 sin^2 cos / 2 - U h_t sin^3 exactly, so the departure from (h_t^2 - U^2 theta^2)/2
    # is at most h_t^2 theta^2/4 + U^2 theta^4/2 + U h_t theta^3 (fourth order).
    edge = TrailingEdge(VEHICLE)
    speed, heave, pitch = 0.3, 0.01, 0.1
    mean, lighthill = _mean_thrust_of_heave_and_pitch(edge, speed, heave, pitch, phase)
    rate = heave * OMEGA
    bound = edge.virtual_mass * (
        rate**2 * pitch**2 / 4 + speed**2 * pitch**4 / 2 + speed * rate * pitch**3
    )
    assert lighthill > 20 * bound  # the test resolves the thrust
    assert abs(mean - lighthill) < bound


def test_virtual_mass_is_the_fin_added_mass_and_the_lift_is_off():
    m = virtual_mass_per_length(VEHICLE)
    assert_allclose(m, 0.46 * 1000.0 * np.pi * 0.06**2)
    model = make_model("full", VEHICLE)
    plain = make_model("full", load_vehicle(PAPER_PRINTED))
    added = model._shape_basis.links.inertia[1] - plain._shape_basis.links.inertia[1]
    # Lateral (link y) added mass: beta times the strip value, m times the chord.
    plain_lateral = plain._shape_basis.links.inertia[1][4, 4] - VEHICLE.caudal_mass
    assert_allclose(plain_lateral + added[4, 4], m * VEHICLE.caudal_chord, rtol=1e-12)
    assert model._foils._lift_gain[0] == 0.0
    assert_allclose(model._foils._lift_gain[1:], plain._foils._lift_gain[1:], rtol=0)


def test_force_vanishes_for_a_fin_moving_along_its_chord():
    model = make_model("full", VEHICLE)
    angle = 0.3  # the fin's chord at 0.3 rad in yaw
    chord = np.array([np.cos(angle), np.sin(angle), 0.0])
    state = model.initial_state(velocity=0.4 * chord, joints=(0.2, 0.1, 0.0, 0.0))
    terms = model.shape_terms(state[None, SHAPE])
    twist = model._twist(state[None])
    edge = model._trailing_edge
    velocity = edge.velocities(terms.trailing_edge, twist)[0]
    assert_allclose(velocity, [0.4, 0.0], atol=1e-14)
    assert_allclose(edge.base_wrench(terms.trailing_edge, twist), 0.0, atol=1e-15)
    # Sideways it does push: the pressure term toward the head, the shed momentum against w.
    force = edge.forces(np.array([[0.4, 0.1]]))[0]
    assert force[0] > 0.0 and force[1] < 0.0


def test_trailing_edge_velocity_is_the_rate_of_the_edge_point():
    """The model's (u, w) against a central difference of the edge's world position."""
    model = make_model("full", VEHICLE)
    state = model.initial_state(
        rpy=(0.1, -0.05, 0.4),
        velocity=(0.3, -0.05, 0.02),
        angular_velocity=(0.2, -0.1, 0.5),
        joints=(0.4, -0.6, 0.1, 0),
    )
    state[17:19] = (2.5, -3.0)  # joint rates
    rate = model.derivative(state, 0.0, state[13:17])
    edge_local = np.array([-VEHICLE.caudal_chord, 0.0, 0.0, 1.0])
    step = 1e-6
    poses = model.link_poses(np.stack([state - step * rate, state, state + step * rate]))
    edge_world = poses[:, 2] @ edge_local  # link 2 of 5 is the caudal fin
    world_velocity = (edge_world[2, :3] - edge_world[0, :3]) / (2 * step)
    expected = poses[1, 2, :3, :3].T @ world_velocity
    terms = model.shape_terms(state[None, SHAPE])
    velocity = model._trailing_edge.velocities(terms.trailing_edge, model._twist(state[None]))
    assert_allclose(velocity[0], expected[:2], atol=1e-8)


def test_lift_switch_turns_the_wake_force_off():
    model = make_model("full", VEHICLE, ForceSwitches.none())
    assert model._trailing_edge is None
    assert model.shape_terms(np.zeros((1, 8))).trailing_edge is None


def _phase(signal, times):
    """Phase, rad, of a signal's 14 rad/s component: a sin(w t + phase)."""
    return np.angle(np.sum(signal * np.exp(-1j * OMEGA * times)) * 1j)


@pytest.mark.slow
def test_reversing_the_tail_wave_keeps_lighthills_thrust_and_wastes_more():
    """The caudal joint's sign decides the wave's direction; both directions swim.

    Lighthill's mean thrust m/2 <h_t^2 - U^2 h_x^2> depends on the amplitudes of the edge's
    motion and slope, which the two signs share (sin and cos are orthogonal), not on their
    phase. The phase decides the wasted power: the wake carries m/2 <w^2> U, with
    w = h_t - U h_x larger when the wave runs toward the head.
    """
    model = make_model("full", VEHICLE)
    runs = {}
    for sign in (-1.0, 1.0):
        result = simulate(model, model.initial_state(), 20.0, _tail_gait(sign))
        last = result.t > 15.0
        states, times = result.states[last], result.t[last]
        caudal = model._shape_basis.links.poses(states[:, 13:17])[:, 1]  # base frame
        joint_y = caudal[:, 1, 3]
        edge_y = (caudal @ np.array([-VEHICLE.caudal_chord, 0.0, 0.0, 1.0]))[:, 1]
        lag = np.angle(np.exp(1j * (_phase(joint_y, times) - _phase(edge_y, times))))
        terms = model.shape_terms(states[:, SHAPE])
        normal = model._trailing_edge.velocities(terms.trailing_edge, model._twist(states))[:, 1]
        speed = (result.positions[-1, 0] - result.positions[last][0, 0]) / 5.0
        runs[sign] = (lag, np.mean(normal**2), speed)
    # caudal -36 cos: the trailing edge lags the caudal joint (wave toward the tail).
    assert runs[-1.0][0] > 0.2 and runs[1.0][0] < -0.2
    assert runs[-1.0][2] > 0.2 and runs[1.0][2] > 0.2  # both swim forward
    # The head wave wastes more: <w^2> = <h_t^2> + U^2 <h_x^2> -+ 2 U |<h_t h_x>|, whose
    # ratio is 1.33 for the prescribed shape at 0.35 m/s (the recoil lowers both w).
    assert runs[1.0][1] > runs[-1.0][1]


def _cruise_speed(vehicle, caudal_sign):
    """Forward speed, m/s, over 8-12 s of the 24/36 deg gait from rest (full model, fins 0)."""
    model = make_model("full", vehicle)
    result = simulate(model, model.initial_state(), 12.0, _tail_gait(caudal_sign))
    last = result.t > 8.0
    start, end = result.positions[last][[0, -1], 0]
    return (end - start) / (result.t[last][-1] - result.t[last][0])


# Caudal sign of each wave direction (the stack's joints, DYNAMICS.md "The sign, settled").
TAILWARD, HEADWARD = -1.0, 1.0


@pytest.mark.parametrize("foil_lift", ["post_stall", "reversible"])
def test_a_wave_toward_the_head_reverses_the_thrust_of_the_quasi_steady_fin(foil_lift):
    """Where the caudal force sees the fin's angle of attack, the wave's direction is thrust's.

    Toward the tail the fin feathers (its pitch takes away from the angle the heave makes),
    toward the head it pitches into the flow: its lift then points backward.
    """
    vehicle = load_vehicle(
        overrides={"options.caudal_model": "quasi_steady", "options.foil_lift": foil_lift}
    )
    assert _cruise_speed(vehicle, TAILWARD) > 0.1
    assert _cruise_speed(vehicle, HEADWARD) < 0.0


@pytest.mark.parametrize("foil_lift", ["post_stall", "reversible"])
def test_under_lighthill_a_wave_toward_the_head_swims_slower_not_backward(foil_lift):
    """Lighthill's reactive thrust does not see the wave's direction; its waste does.

    At equal amplitudes of the edge's heave and slope the mean thrust m/2 <h_t^2 - U^2 h_x^2>
    is the same both ways (see the test above on the paper's laws), and the wave toward the
    head sheds more energy (m/2 <w^2> U): the default vehicle swims that way, slower.
    """
    vehicle = load_vehicle(overrides={"options.foil_lift": foil_lift})
    assert vehicle.caudal_model == "lighthill"
    tailward, headward = _cruise_speed(vehicle, TAILWARD), _cruise_speed(vehicle, HEADWARD)
    assert 0.0 < headward < tailward


@pytest.mark.slow
def test_compiled_step_equals_numpy():
    model = make_model("full", VEHICLE)
    state0 = model.initial_state(rpy=(0.05, -0.02, 0.3), joints=(0.1, -0.2, 0.1, 0.1))
    reference = simulate(model, state0, 3.0, _tail_gait(-1.0))
    fast = simulate(model, state0, 3.0, _tail_gait(-1.0), backend="jax")
    assert_allclose(fast.states, reference.states, rtol=0.0, atol=1e-12)
    assert np.abs(reference.states[-1, :3] - reference.states[0, :3]).max() > 0.3


@pytest.mark.slow
def test_halving_the_step_on_the_14_rad_s_gait():
    model = make_model("full", VEHICLE)
    start = model.initial_state()
    coarse = simulate(model, start, 10.0, _tail_gait(-1.0))
    fine = simulate(model, start, 10.0, _tail_gait(-1.0), dt=model.default_dt / 2)
    assert np.linalg.norm(coarse.positions[-1] - coarse.positions[0]) > 1.0
    assert np.abs(coarse.positions - fine.positions[::2]).max() < 1e-4
