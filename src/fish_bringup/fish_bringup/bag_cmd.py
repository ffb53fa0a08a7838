"""``fish bag``: commands on recording files (``fish bag repair``)."""

from __future__ import annotations

import argparse
import sys

from fish_bringup.bag import BagTruncatedError, repair_recording

#: Exit status for invalid input (argparse's own usage-error status).
EXIT_BAD_INPUT = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``bag`` subcommand and its own subcommands."""
    bag = subparsers.add_parser("bag", help="work on recording files (repair)")
    commands = bag.add_subparsers(dest="bag_command", metavar="BAG_COMMAND", required=True)
    repair = commands.add_parser(
        "repair", help="rewrite a cut-short or damaged bag as a closed, indexed one",
        description="Copy every readable record of IN (a recording that was not closed, or "
                    "with damaged chunks) into OUT, closed and indexed, so that rosbags and "
                    "other indexed readers read it. Exit status 2 on bad input.")
    repair.add_argument("input", metavar="IN",
                        help="the MCAP file to repair, or a folder of split files")
    repair.add_argument("output", metavar="OUT",
                        help="the MCAP file to write (a folder for a folder of split files)")
    repair.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    repair.set_defaults(handler=repair_command)


def repair_command(args: argparse.Namespace) -> int:
    """Handle ``fish bag repair``; return the exit status (2 on bad input)."""
    try:
        reports = repair_recording(args.input, args.output, overwrite=args.overwrite)
    except (OSError, ValueError, BagTruncatedError) as error:
        # NotMcapError is a ValueError; OSError covers a missing IN and an existing OUT.
        print(f"fish bag repair: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for report in reports:
        print(f"fish bag repair: wrote {report.destination}: {report.describe()}")
    return 0
