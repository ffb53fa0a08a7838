"""Open-loop ``joints:`` experiments recorded through the ROS graph, as on the robot.

``fish run SCENARIO --ros`` (the command itself, on a domain of the test's own) runs the
dolphin experiment, the pectoral-yaw gait and the simplified model's pitch turn, shortened:
the gait generator plays the scenario's joint program. The recorded ``/servo_command`` must
be the program at every 20 ms tick, and the simulator's ``/sim/odom`` must agree at every
sample to 1e-6 m / rad with the headless integration of the same scenario under the same
held commands: the graph holds each tick's command over the tick (the servo board's
zero-order hold), whereas the headless ``fish run`` gives the integrator the program as a
function of time (CONTROL.md, "Joint programs"), so the reference holds the program's value
at each tick, through fish_sim's own zero-order-hold path.
"""

import json
import subprocess

import numpy as np
import pytest

from graph_helpers import WORKSPACE, executable, graph_env, next_domain_id

pytestmark = pytest.mark.slow

SCENARIOS = WORKSPACE / "src/fish_bringup/scenarios"
DURATION = 1.5


def headless_held(scenario):
    """Integrate ``scenario`` headless with its program held over each command tick.

    Returns
    -------
    fish_sim.core.simulate.SimulationResult
    """
    from fish_bringup.closed_loop import tick_period_ns
    from fish_bringup.runner import default_model_factory
    from fish_control.core.replay import NS_PER_S, ns_to_seconds
    from fish_sim.core.simulate import simulate

    model = default_model_factory(scenario)
    tick_ns = tick_period_ns(scenario.sensors)

    def held(t):  # the command of the tick at or before t (called at step starts only)
        return scenario.joint_command(ns_to_seconds(round(t * NS_PER_S) // tick_ns * tick_ns))

    thrust = None
    if scenario.thrust is not None:
        direction = np.asarray(scenario.thrust.direction, dtype=float)
        thrust = lambda t: (scenario.thrust.magnitude, direction)  # noqa: E731
    initial = scenario.initial
    joints = initial.joints if initial.joints is not None else scenario.joint_command(0.0)
    state0 = model.initial_state(position=initial.position, rpy=initial.rpy,
                                 velocity=initial.velocity,
                                 angular_velocity=initial.angular_velocity,
                                 joints=tuple(joints))
    return simulate(model, state0, scenario.duration, held, dt=scenario.dt,
                    thrust_fn=thrust, zero_order_hold=True)


@pytest.fixture(scope="module", params=["dolphin_experiment", "pectoral_yaw", "pitch"])
def recorded(request, ros, tmp_path_factory):
    """Run one scenario through ``fish run --ros``; return (scenario, summary, bag)."""
    from fish_bringup.scenario import load_scenario

    path = SCENARIOS / f"{request.param}.yaml"
    run_dir = tmp_path_factory.mktemp(request.param)
    domain = next_domain_id()
    command = [str(executable("fish_bringup", "fish")), "run", str(path), "--ros",
               "--set", f"duration={DURATION}", "--run-dir", str(run_dir / "run"),
               "--domain", str(domain), "--json"]
    done = subprocess.run(command, env=graph_env(domain, run_dir / "ros_home"),
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    scenario = load_scenario(path, overrides=[f"duration={DURATION}"])
    return scenario, summary, summary["bag"]


def test_the_recorded_servo_command_is_the_program_at_every_tick(recorded):
    from fish_bringup.bag.reader import read_messages
    from fish_control.core.replay import header_stamp_ns, ns_to_seconds

    scenario, summary, bag = recorded
    commands = [m.message for m in read_messages(bag, topics=["/servo_command"])]
    assert summary["commands_lost"] == 0 and summary["lockstep"] is True
    stamps = [header_stamp_ns(c) for c in commands]
    assert stamps == [k * 20_000_000 for k in range(round(DURATION / 0.02) + 1)]
    program = np.array([scenario.joint_command(ns_to_seconds(ns)) for ns in stamps])
    angles = np.array([list(c.angle) for c in commands])
    assert np.max(np.abs(angles - program)) < 1e-12
    assert np.max(np.ptp(angles, axis=0)) > 0.1 or not any(
        j.oscillates for j in scenario.joints.values())  # the program moved the joints


def test_ground_truth_agrees_with_the_headless_run_under_held_commands(recorded):
    from fish_bringup.mission_bag import trajectory_from_bag
    from fish_bringup.runner import run_scenario

    scenario, _, bag = recorded
    graph, _ = trajectory_from_bag(bag)
    reference = headless_held(scenario)
    index = np.searchsorted(reference.t, graph.t - 1e-9)
    assert np.allclose(reference.t[index], graph.t, atol=1e-9)
    assert graph.t[-1] == pytest.approx(DURATION)
    assert np.max(np.abs(reference.positions[index] - graph.position)) < 1e-6
    assert np.max(np.abs(reference.rpy[index] - graph.rpy)) < 1e-6
    moved = np.max(np.abs(graph.position - graph.position[0]))
    assert moved > 1e-4  # the comparison is about a fish that moved
    if any(j.oscillates for j in scenario.joints.values()):
        # The headless fish run's continuous-time input differs from the held one by far
        # more than the tolerance: the comparison tells the two semantics apart.
        continuous = run_scenario(scenario).trajectory
        index = np.searchsorted(continuous.t, graph.t - 1e-9)
        assert np.max(np.abs(continuous.position[index] - graph.position)) > 1e-5
