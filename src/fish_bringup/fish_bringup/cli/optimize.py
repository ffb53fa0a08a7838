"""``fish optimize``: design a gait, an open-loop joints program, for an objective.

Usage::

    fish optimize SCENARIO.yaml --objective OBJ --params KEY [KEY ...] -o GAIT.yaml
                  [--constraint NAME<=VALUE ...] [--bounds KEY=LOW:HIGH ...] [--starts N]
                  [--seed N] [--pareto N] [--cycles N] [--max-iterations N] [--set KEY=VALUE ...]
                  [--scheduler tcp://HOST:PORT|local:N] [--json] [--plot FILE] [--overwrite]

The scenario's ``joints:`` program is the starting gait; ``--params`` names the entries to
vary with the keys of ``--set`` (``joints.caudal.terms[0][2]``; ``A=B`` ties two entries to
one value). The objective is a figure of the periodic steady state (``speed``,
``turn_rate``, ``climb_rate``, ``dive_rate``, ``power``, ``cost_of_transport``, ...; a figure
alone is improved in its own sense) or a weighted sum maximised as written
(``speed-2*power``), averaged over the run's last ``--cycles`` cycles. The servos' travel,
rate and torque-speed envelope are always constraints; ``--constraint`` adds others on any
figure. The method is ``src/fish_bringup/OPTIMIZE.md``.

``GAIT.yaml`` is the scenario with the best feasible start's values, which ``fish run`` and
``fish run --ros`` play as written. ``--json`` prints the report as one JSON object (last
stdout line): ``objective``, ``params``, ``bounds``, ``constraints``, ``starting_gait``
(its figures), ``best`` and ``starts`` (each: ``x``, ``objective``, ``figures``,
``margins``, ``feasible``, ``gradient_norm``, ``iterations``, ``evaluations``,
``converged``, ``message``, ``history``, ``wall_time``), ``output`` and ``wall_time``; with
``--pareto N`` also ``pareto`` (each point's ``weight``, ``speed``, ``power``, ``feasible``,
``x``). ``--plot`` draws the objective over the iterations, the joint commands of the
starting and the optimised gait, and the speed-power front.

Exit status: 0; 1 when no start ends feasible (nothing is written); 2 for invalid input;
3 when the Dask scheduler cannot be reached.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from typing import Any

import numpy as np

from fish_bringup.cli.options import add_set_option
from fish_bringup.cli.outputs import check_outputs
from fish_bringup.scenario import ScenarioError
from fish_bringup.sweep.cluster import EXIT_UNAVAILABLE, parse_scheduler

COMMAND = "fish optimize"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``optimize`` subcommand."""
    parser = subparsers.add_parser(
        "optimize", help="design a gait (a joints: program) for an objective, within the servos"
    )
    _add_problem_options(parser)
    _add_search_options(parser)
    parser.add_argument(
        "--json", action="store_true", help="print the report as one JSON object (last line)"
    )
    parser.add_argument(
        "--plot", metavar="FILE", help="objective over the iterations, joint commands before/after"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing GAIT.yaml or plot"
    )
    parser.set_defaults(handler=optimize_command)


def _add_problem_options(parser: argparse.ArgumentParser) -> None:
    """Add the scenario, the design parameters, the objective and the constraints."""
    parser.add_argument("scenario", help="scenario YAML with the starting joints: program")
    parser.add_argument(
        "--objective",
        required=True,
        help="figure to improve (speed, turn_rate, climb_rate, dive_rate, power, "
        "cost_of_transport, ...) or a weighted sum to maximise, e.g. speed-2*power",
    )
    parser.add_argument(
        "--params",
        nargs="+",
        required=True,
        metavar="KEY",
        help="joints: entries to vary, e.g. joints.caudal.terms[0][2]; "
        "A=B ties two entries to one value",
    )
    parser.add_argument(
        "-o", "--output", required=True, metavar="GAIT.yaml", help="optimised scenario to write"
    )
    parser.add_argument(
        "--constraint",
        dest="constraints",
        action="append",
        default=[],
        metavar="NAME<=VALUE",
        help="a bound on a figure (NAME<=VALUE or NAME>=VALUE, the figure's SI unit), "
        "e.g. speed>=0.2 (repeatable; the servo limits always hold)",
    )
    add_set_option(parser)
    parser.add_argument(
        "--cycles", type=int, default=5, help="cycles averaged at the run's end (default 5)"
    )


def _add_search_options(parser: argparse.ArgumentParser) -> None:
    """Add the bounds, the starts and where they run."""
    parser.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="KEY=LOW:HIGH",
        help="bounds of one parameter (default from the servos and its start; repeatable)",
    )
    parser.add_argument(
        "--starts",
        type=int,
        default=1,
        help="starts: the scenario's gait, then random ones in the bounds (default 1)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random starts")
    parser.add_argument(
        "--pareto",
        type=int,
        default=0,
        metavar="N",
        help="also N designs maximising speed - w power over two decades of w: the "
        "speed-power front (report and figure)",
    )
    parser.add_argument(
        "--max-iterations", type=int, default=60, help="most SLSQP iterations per start"
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the starts as Dask tasks: tcp://host:8786 or local:N; default here",
    )


def _check(args: argparse.Namespace) -> None:
    """Refuse bad outputs and numbers before any work (exit 2)."""
    problems = []
    for option, value, low in (
        ("--pareto", args.pareto, 0),
        ("--cycles", args.cycles, 1),
        ("--starts", args.starts, 1),
        ("--max-iterations", args.max_iterations, 1),
    ):
        if value < low:
            problems.append((option, f"must be at least {low}, got {value}"))
    if args.scheduler is not None:
        try:
            parse_scheduler(args.scheduler)
        except ValueError as error:
            problems.append(("--scheduler", str(error)))
    if problems:
        raise ScenarioError(problems, COMMAND)
    check_outputs([("-o", args.output), ("--plot", args.plot)], args.overwrite, COMMAND)


def _bounds(args: argparse.Namespace, problem: Any) -> list[tuple[float, float]]:
    """Return the bounds: the defaults, with ``--bounds`` laid over them."""
    from fish_bringup.optimize.search import default_bounds

    bounds = default_bounds(problem)
    keys = problem.parameters.keys
    problems = []
    for item in args.bounds:
        key, _, text = item.partition("=")
        low, _, high = text.partition(":")
        try:
            pair = (float(low), float(high))
        except ValueError:
            problems.append(("--bounds", f"{item!r}: expected KEY=LOW:HIGH"))
            continue
        if key.strip() not in keys:
            problems.append(("--bounds", f"{key.strip()!r} is not one of --params"))
        elif not (math.isfinite(pair[0]) and math.isfinite(pair[1]) and pair[0] < pair[1]):
            problems.append(("--bounds", f"{item!r}: need finite LOW < HIGH"))
        else:
            bounds[keys.index(key.strip())] = pair
    if problems:
        raise ScenarioError(problems, COMMAND)
    return bounds


def optimize_command(args: argparse.Namespace) -> int:
    """Optimise, write the scenario and the figure, report; status as the module says."""
    from fish_bringup.optimize.tasks import StartJob, build_problem, run_starts
    from fish_bringup.scenario import load_scenario

    began = time.perf_counter()
    _check(args)
    scenario = load_scenario(args.scenario, overrides=args.overrides)
    job = StartJob(
        scenario,
        tuple(args.params),
        args.objective,
        tuple(args.constraints),
        args.cycles,
        (),
        (),
        args.max_iterations,
    )
    try:
        problem = build_problem(job)
    except ValueError as error:
        raise ScenarioError([("", str(error))], COMMAND) from None
    bounds = _bounds(args, problem)
    jobs = _jobs(args, problem, dataclasses.replace(job, bounds=tuple(bounds)))
    try:
        outcomes = run_starts(jobs, args.scheduler)
    except OSError as error:
        print(f"{COMMAND}: {error}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    starting = {name: value for name, (value, _) in problem.figures(problem.parameters.x0).items()}
    pareto = [
        _front_point(j, o)
        for j, o in zip(jobs[args.starts :], outcomes[args.starts :], strict=True)
    ]
    outcomes = outcomes[: args.starts]
    report = _report(args, problem, bounds, starting, outcomes)
    if args.pareto:
        report["pareto"] = sorted(pareto, key=lambda point: point["power"])
    best = report["best"]
    if best is None:
        print(
            f"{COMMAND}: no start ended within the constraints; nothing written", file=sys.stderr
        )
        _print(report)
        return 1
    _write(args, problem, best)
    if args.plot:
        from fish_bringup.optimize.plot import plot_optimization

        plot_optimization(args.plot, problem, report)
    report["wall_time"] = time.perf_counter() - began
    _print(report)
    if args.json:
        print(json.dumps(report, allow_nan=False))
    return 0


def _jobs(args: argparse.Namespace, problem: Any, job: Any) -> list[Any]:
    """Return the starts' jobs, then one per weight of the Pareto front (``--pareto``).

    The front's points maximise ``speed - w power`` from the scenario's gait, the weights
    spread geometrically over two decades around the starting gait's speed per power.
    """
    from fish_bringup.optimize.search import starts

    bounds = job.bounds
    jobs = [
        dataclasses.replace(job, start=tuple(map(float, start)))
        for start in starts(problem, bounds, args.starts, args.seed)
    ]
    if args.pareto:
        figures = problem.figures(problem.parameters.x0)
        scale = figures["speed"][0] / max(figures["power"][0], 1e-12)
        for weight in scale * np.geomspace(0.1, 10.0, args.pareto):
            jobs.append(dataclasses.replace(jobs[0], objective=f"speed-{float(weight)!r}*power"))
    return jobs


def _front_point(job: Any, outcome: Any) -> dict[str, Any]:
    """Return one point of the Pareto front: its weight, speed, power and parameters."""
    from fish_bringup.optimize.problem import Objective

    result, _ = outcome
    weights = {name: weight for weight, name in Objective.parse(job.objective).terms}
    return {
        "weight": -weights["power"],
        "speed": result.figures["speed"],
        "power": result.figures["power"],
        "feasible": result.feasible,
        "x": result.x,
    }


def _report(args, problem, bounds, starting, outcomes) -> dict[str, Any]:
    """Return the JSON report (module docstring); ``best`` the best feasible start or None."""
    runs = [{**vars(result), "wall_time": wall} for result, wall in outcomes]
    feasible = [run for run in runs if run["feasible"]]
    return {
        "scenario": str(args.scenario),
        "objective": args.objective,
        "params": list(problem.parameters.keys),
        "bounds": [list(pair) for pair in bounds],
        "constraints": [str(c) for c in problem.constraints],
        "window": {"start": problem.window.start * problem.dt, "length": problem.window.length},
        "starting_gait": starting,
        "best": max(feasible, key=lambda run: run["objective"]) if feasible else None,
        "starts": runs,
        "output": str(args.output),
    }


def _write(args: argparse.Namespace, problem: Any, best: dict[str, Any]) -> None:
    from fish_bringup.optimize.output import write_scenario

    figures = best["figures"]
    write_scenario(
        args.scenario,
        [*args.overrides, *problem.parameters.overrides(np.array(best["x"]))],
        args.output,
        header=[
            f"Gait designed by fish optimize from {args.scenario}",
            f"objective {args.objective}: {best['objective']:.6g}; speed "
            f"{figures['speed']:.4g} m/s, turn rate {figures['turn_rate']:.4g} rad/s, power "
            f"{figures['power']:.4g} W, cost of transport {figures['cost_of_transport']:.4g}",
            f"(over the last {args.cycles} cycles of {problem.scenario.duration:g} s).",
        ],
    )


def _print(report: dict[str, Any]) -> None:
    """Print the summary: start and best, the values, the constraints that bind."""
    start, best = report["starting_gait"], report["best"]
    print(f"objective {report['objective']}; {len(report['starts'])} start(s)")
    for name in ("speed", "turn_rate", "power", "cost_of_transport"):
        after = "-" if best is None else f"{best['figures'][name]:.4g}"
        print(f"  {name:18s} {start[name]:10.4g} -> {after}")
    if best is None:
        return
    for key, value in zip(report["params"], best["x"], strict=True):
        print(f"  {key} = {value:.6g}")
    binding = [name for name, margin in best["margins"].items() if abs(margin) < 1e-4]
    print(f"  binding: {', '.join(binding) or 'none'}")
    print(
        f"  {best['iterations']} iterations, {best['evaluations']} integrations, "
        f"|gradient| {best['gradient_norm']:.3g}, {best['message']}"
    )
    print(f"wrote {report['output']}")
