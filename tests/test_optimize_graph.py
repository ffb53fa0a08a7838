"""fish optimize's gaits beat the paper's through the real graph, every limit held.

Three designs from the paper's scenarios, each written by ``fish optimize`` and run by
``fish run --ros`` beside the paper's gait:

* faster at no more power: ``forward.yaml`` (section 5.2), objective ``speed``, constraint
  ``power <=`` the paper gait's;
* cheaper at no less speed: ``forward.yaml``, objective ``cost_of_transport``, constraint
  ``speed >=`` the paper gait's;
* a faster turn within the same servos: ``tail_yaw.yaml`` (section 5.3), objective
  ``turn_rate``;
* a dive within a pitch limit: ``forward_full.yaml`` (the forward gait on the full model,
  fins level), objective ``dive_rate``, the fins' bias (both one) and the peduncle's
  amplitude free, constraint ``pitch_excursion <= 0.3`` rad.

The recording shows the graph played exactly the commands that were optimised (each tick's,
held), the fish moved as the optimiser predicted, the figure is better than the paper's
gait's own recording, and the servos stayed within their travel and rate. The power is
the optimiser's estimate on those very commands (the recording's joint efforts are sampled
once per tick, before the next command, and miss the servos' response to each command).
"""

import numpy as np
import pytest

from graph_helpers import WORKSPACE, next_domain_id

pytestmark = pytest.mark.slow

SCENARIOS = WORKSPACE / "src/fish_bringup/scenarios"
TAIL = ["joints.peduncle.terms[0][0]", "joints.caudal.terms[0][0]"]
SHARED_FREQUENCY = "joints.peduncle.terms[0][1]=joints.caudal.terms[0][1]"
DESIGNS = {
    "faster": ("forward", "speed", [*TAIL, "joints.caudal.terms[0][2]", SHARED_FREQUENCY]),
    "cheaper": (
        "forward",
        "cost_of_transport",
        [*TAIL, "joints.caudal.terms[0][2]", SHARED_FREQUENCY],
    ),
    "turn": (
        "tail_yaw",
        "turn_rate",
        [*TAIL, "joints.peduncle.terms[0][2]", "joints.caudal.terms[0][2]"],
    ),
    "dive": (
        "forward_full",
        "dive_rate",
        ["joints.pectoral_right.bias=joints.pectoral_left.bias", TAIL[0]],
    ),
}
PITCH_LIMIT = 0.3  # rad, the dive's
# The paper's forward gait reaches its cruise in about 5 s; the tail-yaw gait's cycle is 1.8 s.
DURATION, CYCLES = 8.0, 3


def _problem(name, objective, keys, constraints=()):
    from fish_bringup.optimize.problem import Constraint, GaitProblem, Objective
    from fish_bringup.scenario import load_scenario

    scenario = load_scenario(SCENARIOS / f"{name}.yaml", overrides=[f"duration={DURATION}"])
    return GaitProblem(
        scenario,
        keys,
        Objective.parse(objective),
        [Constraint.parse(c) for c in constraints],
        CYCLES,
    )


def _graph_run(path, run_dir):
    from fish_bringup.graph.supervisor import run_through_graph
    from fish_bringup.results.mission_bag import trajectory_from_bag
    from fish_bringup.scenario import load_scenario

    run = run_through_graph(
        load_scenario(path, overrides=[f"duration={DURATION}"]),
        run_dir,
        domain_id=next_domain_id(),
    )
    assert all(code == 0 for code in run.exit_codes.values()), run.exit_codes
    return run, trajectory_from_bag(run.bag)[0]


@pytest.fixture(scope="module")
def designs(ros, tmp_path_factory):
    """Each design: the paper's problem, the optimised scenario and both graph runs."""
    from fish_bringup import cli

    out, paper_runs = {}, {}
    for label, (name, objective, keys) in DESIGNS.items():
        paper = _problem(name, objective, keys)
        start = paper.figures(paper.parameters.x0)
        constraints = {
            "faster": [f"power<={start['power'][0]!r}"],
            "cheaper": [f"speed>={start['speed'][0]!r}"],
            "dive": [f"pitch_excursion<={PITCH_LIMIT}"],
        }.get(label, [])
        folder = tmp_path_factory.mktemp(label)
        arguments = ["optimize", str(SCENARIOS / f"{name}.yaml"), "--objective", objective]
        arguments += ["--params", *keys, "--set", f"duration={DURATION}"]
        arguments += ["--cycles", str(CYCLES), "-o", str(folder / "gait.yaml"), "--json"]
        for constraint in constraints:
            arguments += ["--constraint", constraint]
        assert cli.main(arguments) == 0
        if name not in paper_runs:
            paper_runs[name] = _graph_run(SCENARIOS / f"{name}.yaml", folder / "paper")
        out[label] = {
            "paper": paper,
            "optimised": _problem(name, objective, keys, constraints),
            "gait": folder / "gait.yaml",
            "paper_run": paper_runs[name],
            "run": _graph_run(folder / "gait.yaml", folder / "run"),
        }
    return out


def _recorded_figures(trajectory, period):
    """Speed, turn and dive rate, pitch excursion over the last CYCLES cycles of ``period``."""
    rows = trajectory.t >= trajectory.t[-1] - CYCLES * period - 1e-9
    t, position, rpy = trajectory.t[rows], trajectory.position[rows], trajectory.rpy[rows]
    span = t[-1] - t[0]
    return {
        "speed": float(np.hypot(*(position[-1, :2] - position[0, :2])) / span),
        "turn_rate": (rpy[-1, 2] - rpy[0, 2]) / span,
        "dive_rate": (position[0, 2] - position[-1, 2]) / span,
        "pitch_excursion": float(np.abs(rpy[:, 1]).max()),
    }


def _optimised_x(design):
    from fish_bringup.optimize.program import ProgramParameters
    from fish_bringup.scenario import load_scenario

    gait = load_scenario(design["gait"])
    return ProgramParameters(gait, design["optimised"].parameters.keys).x0


@pytest.mark.parametrize("label", list(DESIGNS))
def test_the_graph_plays_the_optimised_commands_and_moves_as_predicted(designs, label):
    design = designs[label]
    problem, x = design["optimised"], _optimised_x(design)
    run, trajectory = design["run"]
    held, _ = problem.held_commands(x)
    # The command of each recorded tick is the optimiser's of that tick.
    ticks = np.round(trajectory.t / problem.dt).astype(int)
    inside = ticks < problem.steps
    np.testing.assert_allclose(trajectory.command[inside], held[ticks[inside]], atol=1e-12)
    seen, _ = problem.simulate(x)
    np.testing.assert_allclose(trajectory.position[inside], seen[ticks[inside], :3], atol=1e-6)


@pytest.mark.parametrize("label", list(DESIGNS))
def test_the_optimised_gait_beats_the_papers_within_every_limit(designs, label):
    design = designs[label]
    paper, problem = design["paper"], design["optimised"]
    x0, x = paper.parameters.x0, _optimised_x(design)
    period = paper.parameters.period(x0)  # the window the optimiser averaged over
    before = _recorded_figures(design["paper_run"][1], period)
    after = _recorded_figures(design["run"][1], period)
    start, end = paper.figures(x0), problem.figures(x)
    if label == "faster":
        assert after["speed"] > 1.3 * before["speed"]
        assert end["power"][0] <= start["power"][0] * (1 + 1e-6)
    elif label == "cheaper":
        assert after["speed"] >= before["speed"] * (1 - 1e-3)
        assert end["cost_of_transport"][0] < 0.8 * start["cost_of_transport"][0]
    elif label == "turn":
        assert after["turn_rate"] > 3.0 * before["turn_rate"] > 0.0
    else:
        assert after["dive_rate"] > before["dive_rate"] + 0.05
        assert after["pitch_excursion"] <= PITCH_LIMIT
    # Every servo limit held, as recorded: travel and rate of each joint.
    trajectory = design["run"][1]
    vehicle = problem.model.vehicle
    servos = (vehicle.tail_servo,) * 2 + (vehicle.fin_servo,) * 2
    for j, servo in enumerate(servos):
        assert np.abs(trajectory.joints[:, j]).max() <= servo.travel + 1e-9
        assert np.abs(trajectory.joint_rates[:, j]).max() <= servo.rate_limit * (1 + 1e-9)
    margins = [c.margin(end)[0] for c in problem.constraints]
    assert min(margins) >= -1e-6, dict(zip(map(str, problem.constraints), margins, strict=True))
