"""The numbers of a scenario's ``joints:`` program that ``fish optimize`` varies.

A joints program is ``u_j(t) = b_j + sum_k a_jk sin(w_jk t + phi_jk)`` per joint (rad,
s; :class:`fish_bringup.scenario.model.JointInput`). A design parameter is one of its
entries, named by the scenario key ``--set`` takes: ``joints.<joint>.bias`` or
``joints.<joint>.terms[k][i]`` with ``i`` 0 the amplitude (rad), 1 the frequency (rad/s), 2
the phase (rad). Keys joined by ``=`` are one parameter (tied): ``joints.peduncle.terms[0][1]
=joints.caudal.terms[0][1]`` keeps the two joints on one frequency, so the program stays a
gait with one cycle.

The commands are played as the ROS graph plays them: sampled at the servo command ticks and
held over each tick (the gait generator publishes one command per tick and the lockstep
simulator holds it), so what is optimised is what the graph runs. Their derivatives with
respect to the parameters are exact (the program is a sine sum):
du/db = 1, du/da = sin(w t + phi), du/dw = a t cos(w t + phi), du/dphi = a cos(w t + phi).

Pure: no ROS client library, no clock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fish_bringup.scenario import Scenario
from fish_graph.joint_programs import sine_sum
from fish_graph.joints import JOINT_NAMES, NUM_JOINTS
from fish_graph.keys import parse_key

__all__ = ["ProgramEntry", "ProgramParameters", "TERM_FIELDS"]

#: What index ``i`` of ``terms[k][i]`` is, with its unit.
TERM_FIELDS = ("amplitude (rad)", "frequency (rad/s)", "phase (rad)")
AMPLITUDE, FREQUENCY, PHASE = range(3)


@dataclass(frozen=True)
class ProgramEntry:
    """One number of the program: joint ``joint``'s bias (``term`` None) or a term's field."""

    joint: int
    term: int | None = None
    field: int = 0

    def key(self) -> str:
        """Return the scenario key of this entry."""
        name = f"joints.{JOINT_NAMES[self.joint]}"
        return f"{name}.bias" if self.term is None else f"{name}.terms[{self.term}][{self.field}]"


def _entry(key: str, scenario: Scenario) -> ProgramEntry:
    """Return the entry a scenario key names; ValueError with the reason if none."""
    path = parse_key(key)
    if len(path) < 3 or path[0] != "joints" or path[1] not in JOINT_NAMES:
        raise ValueError(
            f"{key}: a design parameter is an entry of the joints: program, "
            f"joints.<{'|'.join(JOINT_NAMES)}>.bias or .terms[k][i]"
        )
    joint = JOINT_NAMES.index(str(path[1]))
    if path[2:] == ("bias",):
        return ProgramEntry(joint)
    terms = scenario.joints[str(path[1])].terms
    if len(path) != 5 or path[2] != "terms" or not all(isinstance(p, int) for p in path[3:]):
        raise ValueError(f"{key}: expected joints.{path[1]}.bias or joints.{path[1]}.terms[k][i]")
    term, field = int(path[3]), int(path[4])
    if not 0 <= term < len(terms):
        raise ValueError(f"{key}: the scenario's {path[1]} joint has {len(terms)} terms")
    if not 0 <= field < 3:
        raise ValueError(f"{key}: i is 0 (amplitude), 1 (frequency) or 2 (phase)")
    return ProgramEntry(joint, term, field)


class ProgramParameters:
    """Design parameters of a scenario's joints program (see the module docstring).

    Parameters
    ----------
    scenario : fish_bringup.scenario.Scenario
        Open loop, with the ``joints:`` program the parameters start from.
    keys : sequence of str
        One scenario key per parameter, or several joined by ``=`` (tied: one value).

    Raises
    ------
    ValueError
        A key that names no entry of the program, a key given twice, tied entries that
        start from different values, or a scenario that is not open loop.
    """

    def __init__(self, scenario: Scenario, keys: Sequence[str]) -> None:
        if scenario.gait_driven or scenario.closed_loop:
            raise ValueError(
                "fish optimize designs an open-loop joints: program; this scenario has a "
                "gait or controllers"
            )
        self.keys = [key.strip() for key in keys]
        if not self.keys:
            raise ValueError("give at least one design parameter (--params KEY ...)")
        joints = [scenario.joints[name] for name in JOINT_NAMES]
        count = max((len(joint.terms) for joint in joints), default=0)
        self.bias = np.array([joint.bias for joint in joints], dtype=float)
        # terms[j, k, i]: field i of term k of joint j (zero amplitude where a joint has fewer).
        self.terms = np.zeros((NUM_JOINTS, count, 3))
        for j, joint in enumerate(joints):
            for k, term in enumerate(joint.terms):
                self.terms[j, k] = term
        self.groups: list[tuple[ProgramEntry, ...]] = []
        seen: set[ProgramEntry] = set()
        for key in self.keys:
            group = tuple(_entry(part, scenario) for part in key.split("="))
            for entry in group:
                if entry in seen:
                    raise ValueError(f"{entry.key()} is named twice in the design parameters")
                seen.add(entry)
            values = {self._value(entry) for entry in group}
            if len(values) > 1:
                raise ValueError(
                    f"{key}: tied entries start from different values {sorted(values)}"
                )
            self.groups.append(group)

    def _value(self, entry: ProgramEntry) -> float:
        if entry.term is None:
            return float(self.bias[entry.joint])
        return float(self.terms[entry.joint, entry.term, entry.field])

    @property
    def x0(self) -> NDArray[np.float64]:
        """The parameters' values in the scenario, (P,)."""
        return np.array([self._value(group[0]) for group in self.groups])

    def program(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return ``(bias (4,), terms (4, K, 3))`` with the parameters set to ``x``."""
        bias, terms = self.bias.copy(), self.terms.copy()
        for value, group in zip(x, self.groups, strict=True):
            for entry in group:
                if entry.term is None:
                    bias[entry.joint] = value
                else:
                    terms[entry.joint, entry.term, entry.field] = value
        return bias, terms

    def commands(self, x: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the commands at times ``t`` (s, shape (n,)), rad, (n, 4)."""
        bias, terms = self.program(x)
        return sine_sum(bias, terms[..., 0], terms[..., 1], terms[..., 2], t[:, None])

    def command_tangents(
        self, x: NDArray[np.float64], t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Return d(commands at ``t``)/dx, (P, n, 4), rad per unit of each parameter."""
        _, terms = self.program(x)
        out = np.zeros((len(self.groups), len(t), NUM_JOINTS))
        for p, group in enumerate(self.groups):
            for entry in group:
                j = entry.joint
                if entry.term is None:
                    out[p, :, j] += 1.0
                    continue
                a, w, phi = terms[j, entry.term]
                angle = w * t + phi
                out[p, :, j] += (
                    np.sin(angle)
                    if entry.field == AMPLITUDE
                    else a * t * np.cos(angle)
                    if entry.field == FREQUENCY
                    else a * np.cos(angle)
                )
        return out

    def overrides(self, x: NDArray[np.float64]) -> list[str]:
        """Return ``KEY=VALUE`` scenario overrides that set the parameters to ``x``."""
        return [
            f"{entry.key()}={float(value)!r}"
            for value, group in zip(x, self.groups, strict=True)
            for entry in group
        ]

    def period(self, x: NDArray[np.float64]) -> float:
        """Return the program's cycle, s: that of its lowest non-zero frequency of a term.

        Raises ValueError if no term oscillates (nothing to average over).
        """
        _, terms = self.program(x)
        moving = np.abs(terms[..., 0]) > 0.0
        frequencies = np.abs(terms[..., 1][moving])
        frequencies = frequencies[frequencies > 0.0]
        if not len(frequencies):
            raise ValueError("the joints program has no oscillating term: no cycle to average")
        return float(2.0 * np.pi / frequencies.min())
