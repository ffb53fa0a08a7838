"""The ``fish`` command: scenarios, missions, recordings and analysis of the fish robot stack.

Usage::

    fish run SCENARIO.yaml [--json] [--csv FILE] [--duration S] [--set KEY=VALUE] [--check]
             [--backend {auto,numpy,jax}] [--ros [--run-dir DIR | --keep] [--bag FILE]
             [--rate X] [--live [PORT]]] [--plot FILE] [--overwrite]
    fish info BAG.mcap [--json]
    fish plot BAG.mcap [-o FILE.png] [--overwrite]
    fish bag repair IN.mcap OUT.mcap [--overwrite]
    fish bag scene IN.mcap OUT.mcap [--vehicle FILE] [--overwrite]
    fish animate BAG.mcap -o FILE.gif|FILE.mp4 [--speed X] [--fps N] [--start S] [--end S]
                 [--overwrite]
    fish sweep SWEEP.yaml [-o DIR] [--workers N] [--backend {numpy,jax}] [--check]
               [--scheduler tcp://HOST:PORT|local:N] [--overwrite]
    fish brackets [BRACKET ...] [--json]
    fish cache {info,clear}
    fish optimize SCENARIO.yaml --objective OBJ --params KEY [KEY ...] -o GAIT.yaml
                  [--constraint NAME<=VALUE ...] [--bounds KEY=LOW:HIGH ...] [--starts N]
                  [--scheduler tcp://HOST:PORT|local:N] [--json] [--plot FILE] [--overwrite]
    fish validate [--vehicle FILE ...] [-o DIR] [--overwrite] [--json] [--row KEY ...]
                  [--duration S] [--backend {auto,numpy,jax}]

Adding a subcommand
-------------------
Each subcommand lives in its own module that defines ``register(subparsers)``. That function
adds one parser with ``subparsers.add_parser(name, help=...)``, declares its arguments and
calls ``parser.set_defaults(handler=func)``, where ``func(args)`` returns the exit status
(0 on success). List the module in :data:`COMMAND_MODULES`; it is imported when the parser is
built, so keep heavy imports that only some paths need (matplotlib, JAX, rclpy) inside the
function that needs them, with a comment saying so. A handler may raise
:class:`fish_bringup.scenario.ScenarioError` for invalid user input: :func:`main` prints it to
stderr, one line per problem (``fish run: FILE: KEY: reason``), and exits with status 2, as
argparse does for bad arguments.

This package is the top of fish_bringup: one module per verb (``fish_bringup.cli.run`` for
``fish run``, ...), this ``__init__`` the parser; no module outside it imports it.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Sequence

from fish_bringup.cli.status import EXIT_BAD_INPUT
from fish_bringup.scenario import ScenarioError
from fish_graph.safe_yaml import InputFileError
from fish_graph.stop_signals import STOP_SIGNALS

#: Modules that each contribute one subcommand through ``register(subparsers)``, in the
#: order of ``fish --help``.
COMMAND_MODULES = (
    "fish_bringup.cli.run",
    "fish_bringup.cli.info",
    "fish_bringup.cli.plot",
    "fish_bringup.cli.bag",
    "fish_bringup.cli.animate",
    "fish_bringup.cli.sweep",
    "fish_bringup.cli.brackets",
    "fish_bringup.cli.cache",
    "fish_bringup.cli.fit",
    "fish_bringup.cli.optimize",
    "fish_bringup.cli.validate",
    "fish_bringup.cli.urdf",
)


def build_parser(modules: Sequence[str] = COMMAND_MODULES) -> argparse.ArgumentParser:
    """Return the ``fish`` argument parser with every subcommand of ``modules`` registered."""
    parser = argparse.ArgumentParser(
        prog="fish", description="Fish robot scenarios, missions and recordings."
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``fish`` command; return the exit status.

    The ``fish`` executable starts Python with the stop signals blocked (as the nodes' do,
    see :mod:`fish_graph.stop_signals`), so a Ctrl-C while Python and this module load waits
    until here, and ends the command like one that comes later: status 130, no traceback.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.
    """
    command = "fish"
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        args = build_parser().parse_args(argv)
        command = f"fish {args.command}"
        return int(args.handler(args) or 0)
    except ScenarioError as error:
        # A problem of an option has the command as its source already: "fish run: --csv: .."
        prefix = "" if error.source.startswith(command) else f"{command}: "
        for line in error.format().splitlines():
            print(f"{prefix}{line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InputFileError as error:  # a file read outside a scenario (a vehicle file)
        print(f"{command}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return 1
    except KeyboardInterrupt:
        # Ctrl-C in a terminal: the command stops, without a traceback.
        print(f"{command}: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT


if __name__ == "__main__":
    sys.exit(main())
