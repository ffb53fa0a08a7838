"""Benchmark of ``fish optimize``: a 6-parameter gait design, wall time and integrations.

Run: ``python bench/bench_optimize.py`` from the workspace root after ``source env.sh``
(``make bench`` runs it). It designs the fastest forward gait of the paper's planar model
(``scenarios/forward.yaml``, section 5.2, 10 s with the last 4 cycles averaged) within the
servos, varying six numbers of the joints program (both tail amplitudes and phases, the
peduncle's bias and the shared frequency), from the paper's gait and two random starts,
as ``fish optimize`` does in this process (tracing or loading the compiled step from JAX's
persistent cache included, the interpreter's start-up not).

Prints one line per figure:

* ``optimize_wall 6 params 3 starts: <s> s (<n> integrations, <i> iterations)``;
* ``optimize_speed: <paper> -> <best> m/s``;
* ``optimize_target: met|NOT met (<s> of 300 s)`` against 5 minutes on 2 cores.

Takes about a minute.
"""

from __future__ import annotations

import json
import tempfile
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

from fish_bringup import cli

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "src/fish_bringup/scenarios/forward.yaml"
KEYS = [
    "joints.peduncle.terms[0][0]",
    "joints.peduncle.terms[0][2]",
    "joints.caudal.terms[0][0]",
    "joints.caudal.terms[0][2]",
    "joints.peduncle.bias",
    "joints.peduncle.terms[0][1]=joints.caudal.terms[0][1]",
]
TARGET = 300.0  # s


def main() -> None:
    """Run the design and print the figures of the module docstring."""
    with tempfile.TemporaryDirectory() as folder:
        output = Path(folder) / "fast.yaml"
        arguments = ["optimize", str(SCENARIO), "--objective", "speed", "--params", *KEYS]
        arguments += ["--set", "duration=10", "--cycles", "4", "--starts", "3"]
        arguments += ["-o", str(output), "--json"]
        printed = StringIO()
        start = time.perf_counter()
        with redirect_stdout(printed):
            status = cli.main(arguments)
        wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"fish optimize exited {status}")
    report = json.loads(printed.getvalue().strip().splitlines()[-1])
    runs = report["starts"]
    evaluations = sum(run["evaluations"] for run in runs)
    iterations = sum(run["iterations"] for run in runs)
    print(
        f"optimize_wall 6 params {len(runs)} starts: {wall:.1f} s "
        f"({evaluations} integrations, {iterations} iterations)"
    )
    print(
        f"optimize_speed: {report['starting_gait']['speed']:.4f} -> "
        f"{report['best']['figures']['speed']:.4f} m/s"
    )
    print(f"optimize_target: {'met' if wall <= TARGET else 'NOT met'} ({wall:.0f} of 300 s)")


if __name__ == "__main__":
    main()
