"""``fish run``: run a scenario headless (in-process) or through the ROS graph (``--ros``).

Without ``--ros`` the scenario is integrated in-process
(:func:`fish_bringup.headless.runner.run_scenario`); with it, every node runs as its own process
and the summary is computed from the recording
(:func:`fish_bringup.graph.supervisor.run_through_graph`). Either way the same summary
(:func:`fish_bringup.results.metrics.summarize`), CSV
(:func:`fish_bringup.results.trajectory.write_csv`) and figure
(:func:`fish_bringup.results.plots.plot_trajectory`) come out.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import socket
import sys
import tempfile
from pathlib import Path
from typing import Any

from fish_bringup.cli.options import add_set_option
from fish_bringup.cli.outputs import check_outputs, recording_output_problems
from fish_bringup.headless.runner import BACKEND_CHOICES, default_model_factory, run_scenario
from fish_bringup.results.metrics import format_summary, summarize
from fish_bringup.results.trajectory import Trajectory, write_csv
from fish_bringup.scenario import Scenario, ScenarioError, load_scenario

# Not imported here, so that a headless run does not pay for them: fish_bringup.graph.supervisor
# (rclpy, only --ros) and fish_bringup.results.plots (matplotlib, only --plot).

#: Largest ROS_DOMAIN_ID whose DDS ports fit (Linux, the default port mapping).
MAX_DOMAIN_ID = 232


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``run`` subcommand to the ``fish`` command's subparsers."""
    parser = subparsers.add_parser(
        "run",
        help="run a scenario, headless in this process or through the ROS graph "
        "(--ros), and summarise it",
        description="Integrate SCENARIO.yaml with the fish_sim core in this process, or run "
        "it through the multi-process ROS graph with --ros (recorded to MCAP), "
        "and print a summary. Exit status 2 when the scenario is invalid.",
    )
    parser.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file")
    _add_summary_options(parser)
    _add_scenario_options(parser)
    _add_recording_options(parser)
    _add_graph_options(parser)
    parser.set_defaults(handler=run_command)
    return parser


def _add_summary_options(parser: argparse.ArgumentParser) -> None:
    """Add how the summary and the time series are written: ``--json``, ``--csv``."""
    parser.add_argument(
        "--json",
        action="store_true",
        help="print the summary as one JSON object (the last stdout line)",
    )
    parser.add_argument("--csv", metavar="FILE", help="write the time series to FILE")
    parser.add_argument(
        "--csv-every",
        metavar="N",
        type=int,
        default=1,
        help="keep every N-th integration step in the CSV (default 1)",
    )


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    """Add what changes or only checks the scenario: ``--duration``, ``--set``, ``--check``."""
    parser.add_argument(
        "--duration", type=float, metavar="S", help="override the scenario's duration, s"
    )
    add_set_option(parser)
    parser.add_argument(
        "--check",
        action="store_true",
        help="only validate the scenario and its vehicle file, do not run it",
    )


def _add_recording_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--ros`` with its run folder and recording, then ``--overwrite`` and ``--plot``."""
    parser.add_argument(
        "--ros",
        action="store_true",
        help="run through the real ROS 2 graph (one process per node), "
        "recorded to MCAP; the summary is computed from the recording",
    )
    parser.add_argument(
        "--run-dir",
        metavar="DIR",
        help="with --ros: folder for the recording, node logs and ROS_HOME "
        "(default: a new temporary folder, removed at the end)",
    )
    parser.add_argument(
        "--keep",
        action="store_true",
        help="with --ros and no --run-dir: keep the temporary run folder "
        "(recording, node logs) instead of removing it at the end, "
        "also after a failure or Ctrl-C",
    )
    parser.add_argument(
        "--bag",
        metavar="PATH",
        help="with --ros: keep the recording, a rosbag2 folder (metadata.yaml "
        "and PATH/<name>_0.mcap), or one file when PATH ends in .mcap",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace existing output files (--plot, --csv, and with --ros "
        "the recording: --bag PATH, or the run folder's run/); without "
        "it the run refuses to start",
    )
    parser.add_argument(
        "--plot", metavar="FILE", help="write the mission figure (depth, heading, joints) as PNG"
    )


def _add_graph_options(parser: argparse.ArgumentParser) -> None:
    """Add how the run is integrated and, with ``--ros``, how its graph runs."""
    parser.add_argument(
        "--backend",
        choices=BACKEND_CHOICES,
        default="auto",
        help="integrator: auto (default: the faster one for this run, said "
        "in the summary), numpy, or jax (compiled: seconds to compile "
        "once per machine, kept in the cache of 'fish cache', then "
        "several times faster); with --ros, the simulator's (jax: "
        "lockstep and the full model only)",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="X",
        help="with --ros: pace the run at X simulated seconds per wall "
        "second (default: lockstep runs as fast as the graph can, a "
        "--no-lockstep run at 1)",
    )
    parser.add_argument(
        "--domain",
        type=int,
        default=None,
        metavar="ID",
        help="with --ros: the run's ROS_DOMAIN_ID (default: ROS_DOMAIN_ID if "
        "set, else a free one this command picks)",
    )
    parser.add_argument(
        "--no-lockstep",
        dest="lockstep",
        action="store_false",
        help="with --ros: let the simulator free-run on its own clock "
        "instead of waiting for every command (the summary then counts "
        "the commands lost)",
    )
    parser.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=8765,
        default=None,
        metavar="PORT",
        help="with --ros: also run the live view, serving the graph and the "
        "robot's 3-D scene to Foxglove on ws://localhost:PORT (8765)",
    )
    parser.add_argument(
        "--servo-driver",
        action="store_true",
        help="with --ros: hardware in the loop, the servo driver and its "
        "emulated Pololu Maestro between the gait generator and the "
        "simulator, which takes the servos' reported angles (lockstep)",
    )


def run_command(args: argparse.Namespace) -> int:
    """Handle ``fish run``; return the exit status."""
    scenario = _checked_scenario(args)
    if args.check:
        default_model_factory(scenario)  # the vehicle file and the joints' travel
        print(f"{scenario.source}: ok")
        return 0
    if args.ros:
        status, summary, trajectory = _run_through_graph(scenario, args)
        if status:
            return status
    else:
        try:
            result = run_scenario(scenario, backend=args.backend)
        except FloatingPointError as error:
            print(f"fish run: {scenario.source}: {error}", file=sys.stderr)
            return 1
        summary = summarize(result)
        summary["backend"] = result.backend
        summary["backend_reason"] = result.backend_reason
        trajectory = result.trajectory
    return _write_results(args, scenario, summary, trajectory)


def _check_navigation(args: argparse.Namespace, scenario: Scenario) -> None:
    """Refuse what a navigation scenario cannot run with (raises ScenarioError)."""
    if scenario.navigation is None:
        return
    if args.backend == "jax" and not args.ros:
        raise ScenarioError(
            [("--backend", "a navigation scenario runs on the numpy closed loop")],
            "fish run",
        )


def _checked_scenario(args: argparse.Namespace) -> Scenario:
    """Return the scenario with the options applied, every option checked before the work.

    Raises
    ------
    ScenarioError
        For a bad option, scenario or output, and for what only the graph refuses (with
        ``--ros``).
    """
    overrides = list(args.overrides)
    if args.duration is not None:
        overrides.append(f"duration={args.duration!r}")
    if args.csv_every < 1:
        raise ScenarioError([("--csv-every", f"must be >= 1, got {args.csv_every}")], "fish run")
    if args.domain is not None and not 0 <= args.domain <= MAX_DOMAIN_ID:
        raise ScenarioError(
            [("--domain", f"must be a ROS_DOMAIN_ID in [0, {MAX_DOMAIN_ID}], got {args.domain}")],
            "fish run",
        )
    scenario = load_scenario(args.scenario, overrides=overrides)
    for option, given, reason in (
        ("--bag", args.bag, "is recorded"),
        ("--servo-driver", args.servo_driver, "has a servo driver"),
        ("--keep", args.keep, "has a run folder"),
    ):
        if given and not args.ros:
            raise ScenarioError([(option, f"only a run with --ros {reason}")], "fish run")
    if args.rate is not None and not (math.isfinite(args.rate) and 0.0 < args.rate <= 100.0):
        raise ScenarioError(
            [("--rate", f"must be in (0, 100] simulated s per wall s, got {args.rate}")],
            "fish run",
        )
    _check_navigation(args, scenario)
    if args.live is not None:
        _check_live_port(args.live, args.ros)
    check_outputs([("--plot", args.plot), ("--csv", args.csv)], args.overwrite, "fish run")
    if args.ros:
        problems = recording_problems(args.bag, args.run_dir, args.overwrite)
        if problems:
            raise ScenarioError(problems, "fish run")
        # What only the graph refuses.
        from fish_bringup.graph.backend import simulator_backend
        from fish_bringup.graph.parameters import node_parameters

        node_parameters(
            scenario, Path("run"), 0.0, lockstep=args.lockstep, servo_driver=args.servo_driver
        )
        simulator_backend(args.backend, scenario, args.lockstep, args.rate or 0.0)
    return scenario


def _write_results(
    args: argparse.Namespace, scenario: Scenario, summary: dict[str, Any], trajectory: Trajectory
) -> int:
    """Write the figure and CSV asked for and print the summary; return the exit status."""
    try:
        if args.plot:
            from fish_bringup.results.plots import plot_navigation, plot_trajectory

            title = Path(scenario.source).name
            if scenario.navigation is not None:
                plot_navigation(trajectory, scenario.navigation, args.plot, summary, title)
            else:
                plot_trajectory(trajectory, args.plot, title=title)
        if args.csv:
            write_csv(trajectory, args.csv, every=args.csv_every)
    except OSError as error:  # checked before the run: the disk filled, the folder went away
        print(
            f"fish run: {error.filename or args.csv or args.plot}: cannot write: "
            f"{error.strerror or error}",
            file=sys.stderr,
        )
        return 1
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(format_summary(summary))
        if summary.get("backend"):
            print(f"backend: {summary['backend']} ({summary['backend_reason']})")
    sys.stdout.flush()
    return 0


def _check_live_port(port: int, ros: bool) -> None:
    """Refuse ``--live PORT`` without ``--ros`` or on a port this machine cannot serve."""
    if not ros:
        raise ScenarioError([("--live", "only a run with --ros has a graph to watch")], "fish run")
    if not 0 <= port <= 65535:
        raise ScenarioError(
            [("--live", f"must be a TCP port in [0, 65535], got {port}")], "fish run"
        )
    with socket.socket() as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as error:
            raise ScenarioError(
                [("--live", f"cannot serve on port {port}: {error.strerror}")], "fish run"
            ) from None


def recording_problems(
    bag: str | None, run_dir: str | None, overwrite: bool
) -> list[tuple[str, str]]:
    """Return what is wrong with where ``fish run --ros`` would write its recording.

    Checked before the scenario runs, so that no node starts and no existing file is
    touched when the recording cannot be written.

    Parameters
    ----------
    bag : str or None
        ``--bag``: the recording to write.
    run_dir : str or None
        ``--run-dir``: the recording is its rosbag2 folder ``run`` when there is no
        ``--bag``.
    overwrite : bool
        ``--overwrite``: an existing recording may be replaced.

    Returns
    -------
    list of tuple of (str, str)
        ``(option, problem)`` pairs; empty when the recording can be written.
    """
    if bag:
        option, path = "--bag", Path(bag)
    elif run_dir:
        option, path = "--run-dir", Path(run_dir) / "run"
    else:
        return []  # a new temporary folder
    return recording_output_problems(path, option, overwrite)


def _run_through_graph(
    scenario: Scenario, args: argparse.Namespace
) -> tuple[int, dict[str, Any] | None, Trajectory | None]:
    """Handle ``fish run --ros``; return ``(status, summary, trajectory)``.

    Status 1 (with the failing node's name and log tail on stderr) when the graph fails.
    A temporary run folder (no ``--run-dir``) is removed at the end, whatever the outcome,
    unless ``--keep``.
    """
    if args.run_dir:
        return _run_in_folder(scenario, args, Path(args.run_dir), "")
    run_dir = Path(tempfile.mkdtemp(prefix="fish_run_"))
    try:
        return _run_in_folder(
            scenario,
            args,
            run_dir,
            "" if args.keep else " (temporary: removed at the end; --keep keeps it)",
        )
    finally:
        if args.keep:
            print(f"fish run --ros: kept the run folder {run_dir}", file=sys.stderr)
        else:
            shutil.rmtree(run_dir, ignore_errors=True)


def _run_in_folder(
    scenario: Scenario, args: argparse.Namespace, run_dir: Path, note: str
) -> tuple[int, dict[str, Any] | None, Trajectory | None]:
    """Run the graph in ``run_dir`` (``note`` follows its name); see _run_through_graph."""
    if not args.json:
        print(f"run folder: {run_dir}{note}")

    def say(text: str) -> None:
        print(f"[fish run --ros] {text}", file=sys.stderr, flush=True)

    from fish_bringup.graph.processes import GraphInterrupted, GraphRunError
    from fish_bringup.graph.supervisor import run_through_graph

    try:
        run = run_through_graph(
            scenario,
            run_dir,
            real_time_factor=args.rate,
            progress=say,
            bag=args.bag,
            lockstep=args.lockstep,
            domain_id=args.domain,
            overwrite=args.overwrite,
            live_port=args.live,
            backend=args.backend,
            servo_driver=args.servo_driver,
        )
    except GraphRunError as error:
        print(f"fish run --ros: {error}", file=sys.stderr)
        return 1, None, None
    except FileExistsError as error:  # the recording appeared after the check
        print(f"fish run --ros: {error}", file=sys.stderr)
        return 2, None, None
    except GraphInterrupted as stop:
        kept = f" (run folder {run_dir})" if args.run_dir or args.keep else ""
        print(
            f"fish run --ros: {stop}; every node was stopped and the recording closed{kept}",
            file=sys.stderr,
        )
        return 128 + stop.signum, None, None
    summary = run.summary
    pace = f"paced at {args.rate:g}x" if args.rate else "unpaced"
    hil = ", the servo driver in the loop" if summary["servo_driver"] else ""
    say(
        f"{'lockstep, ' + pace if summary['lockstep'] else 'real time (no lockstep)'}{hil}: "
        f"{scenario.duration:g} s simulated in {summary['wall_time']:.1f} s of wall time "
        f"({summary['real_time_factor']:.1f}x real time) after a {summary['startup_time']:.1f} s "
        f"start-up; {summary['commands_lost']} commands lost"
    )
    return 0, summary, run.trajectory
