"""What ``fish optimize`` leaves behind: the optimised scenario and its report.

The scenario file is the input scenario's own YAML with the design parameters set (by the
same ``KEY=VALUE`` overrides ``--set`` applies), headed by comments saying what was
optimised; it is loaded back and validated before it is kept, so ``fish run`` and
``fish run --ros`` play it as written.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import yaml

from fish_bringup.scenario import load_scenario
from fish_bringup.scenario.loading import apply_overrides, read_yaml_file

__all__ = ["write_scenario"]


def write_scenario(
    source: str | os.PathLike[str],
    overrides: Sequence[str],
    path: str | os.PathLike[str],
    header: Sequence[str],
) -> None:
    """Write ``source`` with ``overrides`` applied to ``path``, ``header`` as comments.

    A relative vehicle path of the source is made absolute, so the file may live anywhere.

    Raises
    ------
    ScenarioError
        If the result does not load (it is then not written).
    """
    source = Path(source)
    data = apply_overrides(read_yaml_file(source), overrides, str(source)) or {}
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str) and vehicle != "default" and not Path(vehicle).is_absolute():
        data["vehicle"] = str((source.parent / vehicle).resolve())
    text = "".join(f"# {line}\n" for line in header) + yaml.safe_dump(
        data, sort_keys=False, default_flow_style=None
    )
    path = Path(path)
    staged = path.with_name(f".{path.name}.tmp")
    staged.write_text(text)
    try:
        load_scenario(staged)
    except Exception:
        staged.unlink()
        raise
    staged.replace(path)
