"""fish optimize's pure parts: design parameters, steady-state figures, objectives, constraints.

No integration here (test_optimize.py differentiates through the model): the program's
command tangents against finite differences, the figures of synthetic motions whose answers
are known in closed form, and the text of objectives and constraints.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fish_bringup.optimize.problem import Constraint, Objective
from fish_bringup.optimize.program import ProgramParameters
from fish_bringup.optimize.steady_state import OBSERVABLES, Window, steady_state_figures
from fish_bringup.scenario import load_scenario
from fish_bringup.scenario.loading import apply_overrides, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FORWARD = SCENARIOS / "forward.yaml"
KEYS = [
    "joints.peduncle.terms[0][0]",
    "joints.caudal.terms[0][2]",
    "joints.peduncle.terms[0][1]=joints.caudal.terms[0][1]",
    "joints.pectoral_left.bias",
]


def test_command_tangents_are_the_derivatives_of_the_commands():
    parameters = ProgramParameters(load_scenario(FORWARD), KEYS)
    x = parameters.x0 + np.array([0.05, 0.3, 1.5, 0.1])
    t = np.linspace(0.0, 3.0, 301)
    tangents = parameters.command_tangents(x, t)
    for p in range(len(x)):
        h = 1e-6
        step = np.zeros(len(x))
        step[p] = h
        numeric = (parameters.commands(x + step, t) - parameters.commands(x - step, t)) / (2 * h)
        np.testing.assert_allclose(tangents[p], numeric, atol=1e-8)
    # A tied frequency moves both tail joints; the fin bias only its own joint.
    assert np.any(tangents[2, :, 0]) and np.any(tangents[2, :, 1])
    assert not np.any(tangents[2, :, 2:])
    np.testing.assert_array_equal(tangents[3, :, 3], 1.0)


def test_the_overrides_give_the_scenario_the_parameters_values():
    scenario = load_scenario(FORWARD)
    parameters = ProgramParameters(scenario, KEYS)
    x = np.array([0.3, -1.0, 9.5, 0.2])
    from fish_bringup.scenario.loading import read_yaml_file

    data = apply_overrides(read_yaml_file(FORWARD), parameters.overrides(x))
    changed = parse_scenario(data, base_dir=FORWARD.parent)
    again = ProgramParameters(changed, KEYS)
    np.testing.assert_array_equal(again.x0, x)
    t = np.linspace(0.0, 2.0, 50)
    np.testing.assert_array_equal(again.commands(again.x0, t), parameters.commands(x, t))
    assert parameters.period(x) == pytest.approx(2 * math.pi / 9.5)


@pytest.mark.parametrize(
    ("keys", "reason"),
    [
        (["duration"], "an entry of the joints: program"),
        (["joints.tail.bias"], "an entry of the joints: program"),
        (["joints.caudal.terms[3][0]"], "has 1 terms"),
        (["joints.caudal.terms[0][3]"], "i is 0"),
        (["joints.caudal.terms[0]"], "expected joints.caudal.bias"),
        (["joints.caudal.bias", "joints.caudal.bias"], "named twice"),
        (["joints.caudal.terms[0][0]=joints.caudal.terms[0][2]"], "different values"),
        ([], "at least one"),
    ],
)
def test_a_bad_design_parameter_is_refused_with_its_reason(keys, reason):
    with pytest.raises(ValueError, match=re.escape(reason)):
        ProgramParameters(load_scenario(FORWARD), keys)


def test_a_closed_loop_scenario_has_no_program_to_design():
    with pytest.raises(ValueError, match="open-loop"):
        ProgramParameters(load_scenario(SCENARIOS / "depth_hold.yaml"), ["joints.caudal.bias"])


def _observables(t, x, y, z, yaw, power, torque):
    """Observables (len(t), n) of a synthetic motion; every column not given is 0."""
    seen = np.zeros((len(t), len(OBSERVABLES)))
    for name, column in (("x", x), ("y", y), ("z", z), ("yaw", yaw), ("power", power)):
        seen[:, OBSERVABLES.index(name)] = column
    seen[:, OBSERVABLES.index("torque_peduncle")] = torque
    return seen


def test_the_figures_of_a_known_motion_and_their_gradients():
    dt, speed, turn, sink, power = 0.01, 0.3, 0.5, 0.02, 1.2
    t = np.arange(1001) * dt
    heading = turn * t + 3.0  # crosses +-pi: the turn rate must see through the wrap
    radius = speed / turn
    x, y = radius * np.sin(heading), -radius * np.cos(heading)
    torque = 0.7 * np.sin(9.0 * t)
    seen = _observables(t, x, y, -sink * t, np.angle(np.exp(1j * heading)), power, torque)
    window = Window(500, 1000, dt)
    # Tangents along one parameter: a uniform speed-up of the motion's x (not physical, but
    # every figure's chain rule is exercised) and a unit rise of the power and the torque.
    tangents = np.zeros((1,) + seen.shape)
    tangents[0, :, OBSERVABLES.index("x")] = t
    tangents[0, :, OBSERVABLES.index("power")] = 1.0
    tangents[0, :, OBSERVABLES.index("torque_peduncle")] = 1.0
    figures = steady_state_figures(seen, tangents, window, weight=20.0)
    chord = 2 * radius * math.sin(turn * window.length / 2)
    assert figures["speed"][0] == pytest.approx(chord / window.length, rel=1e-12)
    assert figures["turn_rate"][0] == pytest.approx(turn, rel=1e-12)
    assert figures["dive_rate"][0] == pytest.approx(sink, rel=1e-12)
    assert figures["power"][0] == pytest.approx(power)
    assert figures["cost_of_transport"][0] == pytest.approx(
        power / (20.0 * figures["speed"][0]), rel=1e-12
    )
    assert figures["peak_torque_peduncle"][0] == pytest.approx(0.7, rel=1e-4)
    # Gradients by finite differences of the figures along the same tangent.
    h = 1e-6
    for name in ("speed", "power", "cost_of_transport", "peak_torque_peduncle"):
        up = steady_state_figures(seen + h * tangents[0], tangents, window, 20.0)[name][0]
        down = steady_state_figures(seen - h * tangents[0], tangents, window, 20.0)[name][0]
        assert figures[name][1][0] == pytest.approx((up - down) / (2 * h), rel=1e-6), name


def test_the_window_is_the_last_whole_cycles_and_needs_a_warm_up():
    window = Window.last_cycles(steps=600, dt=0.01, period=0.5, cycles=4)
    assert (window.start, window.end, window.length) == (400, 600, pytest.approx(2.0))
    with pytest.raises(ValueError, match="warm-up"):
        Window.last_cycles(steps=220, dt=0.01, period=0.5, cycles=4)


def test_objectives_read_a_figure_in_its_sense_or_a_weighted_sum_as_written():
    assert Objective.parse("speed").terms == ((1.0, "speed"),)
    assert Objective.parse("cost_of_transport").terms == ((-1.0, "cost_of_transport"),)
    assert Objective.parse("speed - 2.5*power + 1e-1*turn_rate").terms == (
        (1.0, "speed"),
        (-2.5, "power"),
        (0.1, "turn_rate"),
    )
    figures = {"speed": (0.3, np.array([1.0])), "power": (2.0, np.array([4.0]))}
    value, gradient = Objective.parse("speed-2*power").value(figures)
    assert value == pytest.approx(-3.7) and gradient == pytest.approx([-7.0])
    for text, reason in (
        ("sped", "no figure 'sped'"),
        ("speed power", "weighted sum"),
        ("", "empty"),
    ):
        with pytest.raises(ValueError, match=reason):
            Objective.parse(text)


def test_constraints_read_both_directions_and_refuse_the_rest():
    figures = {"power": (1.5, np.array([2.0, 0.0]))}
    upper = Constraint.parse("power<=2")
    assert upper.margin(figures)[0] == pytest.approx(0.5)
    assert upper.margin(figures)[1] == pytest.approx([-2.0, 0.0])
    lower = Constraint.parse(" power >= 1 ")
    assert lower.margin(figures)[0] == pytest.approx(0.5) and str(lower) == "power >= 1"
    for text, reason in (
        ("power<2", "NAME<=VALUE"),
        ("watts<=2", "no figure 'watts'"),
        ("power<=two", "not a number"),
        ("power<=nan", "finite"),
    ):
        with pytest.raises(ValueError, match=reason):
            Constraint.parse(text)


def test_the_angle_of_attack_counts_only_where_the_flow_carries_force():
    t = np.arange(201) * 0.01
    seen = _observables(t, 0.1 * t, 0 * t, 0 * t, 0 * t, 0.0, 0 * t)
    attack = OBSERVABLES.index("angle_of_attack_caudal")
    flow = OBSERVABLES.index("flow_speed_sq_caudal")
    seen[:, attack] = math.radians(10.0) * (1 + 0.1 * np.sin(7 * t))
    seen[:, flow] = 0.04
    seen[150, attack], seen[150, flow] = math.radians(80.0), 1e-6  # the flow nearly stops
    tangents = np.zeros((1,) + seen.shape)
    tangents[0, :, attack] = 1.0
    figures = steady_state_figures(seen, tangents, Window(100, 200, 0.01), weight=20.0)
    value, gradient = figures["angle_of_attack_caudal"]
    assert math.degrees(value) == pytest.approx(11.0, abs=0.01)
    assert gradient == pytest.approx([1.0])
