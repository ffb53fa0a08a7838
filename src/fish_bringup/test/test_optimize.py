"""fish optimize through the model: exact gradients, the graph's commands, a better gait.

One design problem (the paper's planar forward gait, section 5.2, with its two amplitudes,
the caudal phase and the shared frequency free) is traced once for the module. Its
gradients are held against central differences of the integration itself, its integration
against the numpy model stepping the same held commands; the command writes a scenario
that runs, refuses bad input, and runs its starts on Dask as here. The designs that beat
the paper's gaits are tests/test_optimize_graph.py's.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fish_bringup import cli
from fish_bringup.optimize.problem import GaitProblem, Objective
from fish_bringup.optimize.search import default_bounds
from fish_bringup.optimize.steady_state import OBSERVABLES
from fish_bringup.scenario import load_scenario

pytestmark = pytest.mark.slow

FORWARD = Path(__file__).resolve().parents[1] / "scenarios" / "forward.yaml"
KEYS = [
    "joints.peduncle.terms[0][0]",
    "joints.caudal.terms[0][0]",
    "joints.caudal.terms[0][2]",
    "joints.peduncle.terms[0][1]=joints.caudal.terms[0][1]",
]
OVERRIDES = ["duration=4"]


@pytest.fixture(scope="module")
def problem():
    return GaitProblem(
        load_scenario(FORWARD, overrides=OVERRIDES), KEYS, Objective.parse("speed"), cycles=3
    )


def test_the_gradients_are_the_integrations_own(problem):
    x = problem.parameters.x0 + np.array([0.05, -0.03, 0.2, 1.0])  # off the paper's symmetry
    figures = problem.figures(x)
    for p in range(len(x)):
        h = 1e-6 * max(1.0, abs(x[p]))
        step = np.zeros(len(x))
        step[p] = h
        up, down = problem.figures(x + step), problem.figures(x - step)
        for name, (value, gradient) in figures.items():
            numeric = (up[name][0] - down[name][0]) / (2 * h)
            scale = max(abs(numeric), 1e-3 * max(abs(value), 1e-3))
            assert abs(gradient[p] - numeric) <= 1e-4 * scale, (name, KEYS[p], numeric)


def test_the_integration_is_the_models_on_the_graphs_held_commands(problem):
    from fish_bringup.headless.runner import initial_state

    x = problem.parameters.x0
    held, _ = problem.held_commands(x)
    # The gait generator's command of each 20 ms tick, held over its two 10 ms steps.
    assert problem.steps_per_tick == 2 and np.array_equal(held[0], held[1])
    seen, _ = problem.simulate(x)
    model = problem.model
    state = initial_state(problem.scenario, model, held[0])
    for k in range(problem.steps):
        state = model.step(state, k * problem.dt, problem.dt, held[k])
    np.testing.assert_allclose(seen[-1, :3], model.position(state), atol=1e-9)


def test_fish_optimize_writes_a_scenario_that_fish_run_plays(tmp_path, capsys):
    output, figure = tmp_path / "fast.yaml", tmp_path / "fast.png"
    arguments = ["optimize", str(FORWARD), "--objective", "speed", "--params", *KEYS]
    arguments += ["--set", OVERRIDES[0], "--cycles", "3", "-o", str(output)]
    status = cli.main([*arguments, "--plot", str(figure), "--json", "--pareto", "2"])
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # The front: two weights of power two decades apart, the cheaper design the slower.
    low, high = sorted(report["pareto"], key=lambda point: point["weight"])
    assert high["weight"] == pytest.approx(100 * low["weight"])
    assert high["power"] <= low["power"] and high["speed"] <= low["speed"]
    assert status == 0 and output.is_file() and figure.stat().st_size > 0
    best = report["best"]
    assert best["feasible"] and best["figures"]["speed"] > report["starting_gait"]["speed"]
    assert set(report) >= {"objective", "params", "constraints", "starts", "wall_time"}
    assert "envelope_peduncle <= 1" in report["constraints"]
    optimised = load_scenario(output)
    np.testing.assert_allclose(
        [optimised.joints["peduncle"].terms[0][0], optimised.joints["caudal"].terms[0][2]],
        [best["x"][0], best["x"][2]],
        rtol=1e-15,
    )
    assert optimised.joints["peduncle"].terms[0][1] == optimised.joints["caudal"].terms[0][1]
    # fish run plays it (headless, the command continuous rather than held: close).
    assert cli.main(["run", str(output), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["mean_power"] > 0.0 and summary["cost_of_transport"] > 0.0
    # The same output again is refused without --overwrite, before any work.
    assert cli.main(arguments) == 2
    assert "exists" in capsys.readouterr().err


def test_fish_optimize_refuses_bad_input_and_reports_an_infeasible_design(tmp_path, capsys):
    base = ["optimize", str(FORWARD), "--set", OVERRIDES[0], "--cycles", "3"]
    output = tmp_path / "out.yaml"
    for extra, reason in (
        (["--objective", "speed", "--params", "duration"], "an entry of the joints"),
        (["--objective", "sped", "--params", KEYS[0]], "no figure 'sped'"),
        (["--objective", "speed", "--params", KEYS[0], "--constraint", "x<1"], "NAME<=VALUE"),
        (["--objective", "speed", "--params", KEYS[0], "--bounds", "nope=0:1"], "not one of"),
        (["--objective", "speed", "--params", KEYS[0], "--starts", "0"], "at least 1"),
        (["--objective", "speed", "--params", KEYS[0], "--scheduler", "tcp://h:x"], "scheduler"),
    ):
        assert cli.main([*base, *extra, "-o", str(output)]) == 2, extra
        assert reason in capsys.readouterr().err, extra
        assert not output.exists()
    impossible = ["--objective", "speed", "--params", KEYS[0], "--constraint", "speed>=5"]
    assert cli.main([*base, *impossible, "--max-iterations", "5", "-o", str(output)]) == 1
    assert "no start ended within the constraints" in capsys.readouterr().err
    assert not output.exists()


def test_the_angle_of_attack_is_the_flows_angle_to_the_chord_line(problem):
    x = problem.parameters.x0
    seen, _ = problem.simulate(x)
    figures = problem.figures(x)
    held, _ = problem.held_commands(x)
    # Independently: the foils' velocities at the window's last state, by the numpy model.
    from fish_bringup.headless.runner import initial_state

    model = problem.model
    state = initial_state(problem.scenario, model, held[0])
    for k in range(problem.steps):
        state = model.step(state, k * problem.dt, problem.dt, held[k])
    flow = model.flat_foil_velocities(state[None])[0]
    column = list(OBSERVABLES).index("angle_of_attack_caudal")
    assert seen[-1, column] == pytest.approx(math.atan2(abs(flow[0, 1]), abs(flow[0, 0])))
    # The paper's forward gait flaps its caudal fin far past stall; the fins, held at zero
    # in the plane, meet the flow edge on.
    assert figures["angle_of_attack_caudal"][0] > math.radians(40.0)
    assert figures["angle_of_attack_pectoral_right"][0] < 1e-9


def test_starts_run_as_dask_tasks_give_the_starts_run_here(problem):
    import dataclasses

    from distributed import LocalCluster

    from fish_bringup.optimize.search import starts
    from fish_bringup.optimize.tasks import StartJob, run_starts

    bounds = tuple(default_bounds(problem))
    job = StartJob(problem.scenario, tuple(KEYS), "speed", (), 3, bounds, (), 4)
    jobs = [
        dataclasses.replace(job, start=tuple(map(float, start)))
        for start in starts(problem, bounds, 2, seed=1)
    ]
    here = [result for result, _ in run_starts(jobs)]
    # On TCP, so every job and result is serialised as for a remote worker; in this process,
    # so the traced step is shared.
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        there = [result for result, _ in run_starts(jobs, cluster.scheduler_address)]
    assert [r.x for r in there] == [r.x for r in here]
    assert [r.history for r in there] == [r.history for r in here]
    assert here[0].start != here[1].start  # the scenario's gait, then a random start
