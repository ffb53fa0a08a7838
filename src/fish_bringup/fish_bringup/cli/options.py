"""Options that several ``fish`` verbs share, added to a verb's parser by one function each."""

from __future__ import annotations

import argparse


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--set KEY=VALUE`` (repeatable): scenario keys overridden before validation.

    ``args.overrides`` is the list, applied in order by
    :func:`fish_bringup.scenario.loading.apply_overrides`.
    """
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key before validation, e.g. "
        "--set initial.position=[0,0,-2] (repeatable)",
    )


def add_progress_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--progress`` and ``--no-progress``: ``args.progress`` True, False or None.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The verb's parser; None (neither option) shows the bar only on a terminal.
    """
    parser.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar (default: on a terminal)",
    )
    parser.add_argument(
        "--no-progress", dest="progress", action="store_false", help="never show the progress bar"
    )
