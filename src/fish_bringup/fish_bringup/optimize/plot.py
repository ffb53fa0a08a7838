"""``fish optimize --plot``: the search and the gait it found.

Left: the objective after each SLSQP iteration, one line per start (the best bold). Middle:
each moving joint's command over two cycles of the averaging window, the starting gait
dashed and the optimised one solid, as the graph plays them (held per servo tick). Right,
with ``--pareto``: the speed-power front, the starting gait and the optimised one marked.
"""

from __future__ import annotations

from os import PathLike
from typing import Any

import numpy as np

from fish_graph.joints import JOINT_NAMES


def plot_optimization(path: str | PathLike[str], problem: Any, report: dict[str, Any]) -> None:
    """Write the figure of the module docstring to ``path``."""
    import matplotlib  # lazy: only --plot needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    front = report.get("pareto")
    figure, axes = plt.subplots(1, 3 if front else 2, figsize=(16 if front else 11, 4.2))
    search, joints = axes[:2]
    best = report["best"]
    for index, run in enumerate(report["starts"]):
        chosen = run is best
        search.plot(
            run["history"],
            color="C0" if chosen else "0.6",
            linewidth=2.0 if chosen else 0.8,
            label=f"start {index} (best)" if chosen else None,
        )
    search.set_xlabel("SLSQP iteration")
    search.set_ylabel(f"objective {report['objective']}")
    search.legend(loc="lower right")
    search.grid(alpha=0.3)

    start, end = problem.window.start, problem.window.end
    span = min(
        end - start, int(round(2 * problem.parameters.period(problem.parameters.x0) / problem.dt))
    )
    rows = slice(end - span, end)
    t = np.arange(problem.steps)[rows] * problem.dt
    before = problem.held_commands(problem.parameters.x0)[0][rows]
    after = problem.held_commands(np.array(best["x"]))[0][rows]
    for j, name in enumerate(JOINT_NAMES):
        if not (np.any(before[:, j]) or np.any(after[:, j])):
            continue
        joints.plot(t, np.degrees(before[:, j]), "--", color=f"C{j}", linewidth=1.0)
        joints.plot(t, np.degrees(after[:, j]), color=f"C{j}", label=name)
    joints.set_xlabel("t, s (end of the averaging window)")
    joints.set_ylabel("joint command, deg (dashed: starting gait)")
    joints.legend(loc="upper right")
    joints.grid(alpha=0.3)
    s0, s1 = report["starting_gait"], best["figures"]
    if front:
        _draw_front(axes[2], front, s0, s1)
    figure.suptitle(
        f"speed {s0['speed']:.3g} -> {s1['speed']:.3g} m/s, power {s0['power']:.3g} -> "
        f"{s1['power']:.3g} W, cost of transport {s0['cost_of_transport']:.3g} -> "
        f"{s1['cost_of_transport']:.3g}"
    )
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def _draw_front(axes: Any, front: list[dict[str, Any]], start: dict, best: dict) -> None:
    """Speed against power of the front's designs (hollow: outside the constraints)."""
    for feasible, marker in ((True, "o"), (False, "x")):
        points = [p for p in front if p["feasible"] is feasible]
        if points:
            axes.plot(
                [p["power"] for p in points],
                [p["speed"] for p in points],
                marker,
                color="C0" if feasible else "0.6",
                label="front" if feasible else "outside the constraints",
            )
    axes.plot(start["power"], start["speed"], "s", color="C3", label="starting gait")
    axes.plot(best["power"], best["speed"], "*", color="C2", markersize=12, label="optimised")
    axes.set_xlabel("mean mechanical power, W")
    axes.set_ylabel("speed, m/s")
    axes.legend(loc="lower right")
    axes.grid(alpha=0.3)
