"""Parameter sweeps of open-loop gaits: the ``fish sweep`` subcommand.

A sweep file names one base scenario (:mod:`fish_bringup.scenario`) and the gait
parameters to vary; every sample is the base scenario with those values set, validated like
``fish run --set``. All samples are integrated together with the fish_sim batch API
(:func:`fish_sim.core.batch.simulate_batch`), split into one chunk per worker process. The
result is a CSV with one row per sample (its parameters and metrics) and a heat map (PNG)
of one metric over two parameters.

Sweep file (YAML; paths relative to the sweep file; units those of the scenario)::

    scenario: ../scenarios/forward.yaml   # base scenario (open loop: joints, thrust)
    model: planar              # optional: override the scenario's model
    duration: 20.0             # optional: s, override the scenario's duration
    dt: 0.01                   # optional: s, override the integration step
    set:                       # optional: fixed overrides of the base, KEY: VALUE
      joints.pectoral_right.bias: 0.0
    sampling: grid             # grid (default): every combination, first parameter slowest
                               # random: `samples` draws, uniform in each `range`
    samples: 100               # random only: number of samples
    seed: 0                    # random only: seed of numpy.random.default_rng
    parameters:                # name -> axis; at least one
      amplitude:
        keys:                  # scenario keys that take the value (scale * value + offset)
          - joints.peduncle.terms[0][0]
          - key: joints.caudal.terms[0][0]  # or with a scale and offset
            scale: 1.0
            offset: 0.0
        values: [0.1, 0.2, 0.3]          # grid: explicit values, or
        # linspace: [0.1, 0.6, 6]        # grid: start, stop, count (inclusive)
        # range: [0.1, 0.6]              # random: lower, upper
        unit: rad                        # optional, for the plot labels
    metrics: [forward_speed, yaw_rate]   # optional: CSV metric columns (default: all)
    heatmap: {x: frequency, y: amplitude, metric: forward_speed}
    workers: 2                 # optional: processes (default: all local cores)
    backend: jax               # optional: numpy (default) or jax, the compiled step: a few
                               # seconds to compile per worker, then faster

Keys are the scenario's dotted keys with list indices, e.g. ``joints.caudal.terms[0][2]``
for the phase of the caudal joint's first sine term (``[a rad, w rad/s, phi rad]``) or
``joints.pectoral_left.bias``; write them in block lists (or quoted), as YAML reads
``[a[0]]`` and ``{key: a[0]}`` as nested flow collections. Only ``joints.*``,
``initial.*`` and ``thrust.*`` may be swept (every sample must share the model, vehicle,
forces, duration and step); list indices must exist in the base scenario, mapping keys may
be new. Closed-loop scenarios (``gait`` /
``controllers``) cannot be swept.

Metrics (one column each; world ENU, heading from the initial yaw; see :data:`METRICS`):
``forward_speed`` m/s, displacement along the initial heading in the horizontal plane per
second; ``lateral_speed`` m/s, the same to the left; ``net_speed`` m/s, straight-line
distance per second; ``mean_speed`` m/s, path length per second; ``path_length`` m, summed
over every integration step; ``yaw_rate`` rad/s, net (unwrapped) yaw change per second,
positive counter-clockwise seen from above; ``yaw_change`` rad; ``depth_change`` m, final
minus initial depth (positive deeper); ``pitch_change``, ``roll_change`` rad, final minus
initial (wrapped to (-pi, pi]). A sample whose integration diverged has ``finite`` 0 and
empty metrics.

A grid heat map with more than two parameters shows the mean over the other axes; a random
sample is drawn as a scatter coloured by the metric.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import itertools
import math
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fish_bringup.scenario import ScenarioError, parse_scenario, read_yaml
from fish_sim.core.batch import one_blas_thread_in_children
from fish_sim.core.simulate import BACKENDS

#: Metric name -> (unit, description), in CSV column order.
METRICS = {
    "forward_speed": ("m/s", "displacement along the initial heading per second"),
    "lateral_speed": ("m/s", "displacement to the left of the initial heading per second"),
    "net_speed": ("m/s", "straight-line distance per second"),
    "mean_speed": ("m/s", "path length per second"),
    "path_length": ("m", "length of the body-centre path"),
    "yaw_rate": ("rad/s", "net yaw change per second (counter-clockwise positive)"),
    "yaw_change": ("rad", "net yaw change, unwrapped"),
    "depth_change": ("m", "final minus initial depth (positive deeper)"),
    "pitch_change": ("rad", "final minus initial pitch"),
    "roll_change": ("rad", "final minus initial roll"),
}
_TOP_KEYS = ("scenario", "description", "model", "duration", "dt", "set", "sampling",
             "samples", "seed", "parameters", "metrics", "heatmap", "workers", "backend")
_AXIS_KEYS = ("keys", "values", "linspace", "range", "unit")
_SWEEPABLE = ("joints", "initial", "thrust")
_MAX_SAMPLES = 100_000
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")
#: Integration steps between progress reports of a worker.
_PROGRESS_STEPS = 20


# --------------------------------------------------------------------------------------------
# Sweep definition
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Target:
    """One scenario key driven by a parameter: it is set to ``scale * value + offset``."""

    key: str
    path: tuple
    scale: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Axis:
    """A swept parameter: its name, the keys it sets, its grid values or random range."""

    name: str
    targets: tuple
    values: tuple | None = None
    range: tuple | None = None
    unit: str = ""

    @property
    def label(self):
        """Axis label for plots: ``name (unit)``."""
        return f"{self.name} ({self.unit})" if self.unit else self.name


@dataclass
class Sweep:
    """A validated sweep: the samples' parameter table and scenarios.

    Attributes
    ----------
    source : str
        Sweep file path.
    base : dict
        Base scenario mapping after the sweep's fixed overrides.
    axes : list of Axis
    sampling : str
        ``grid`` or ``random``.
    table : numpy.ndarray, shape (N, len(axes))
        Parameter values of each sample.
    scenarios : list of fish_bringup.scenario.Scenario
        One validated scenario per sample.
    metrics : list of str
        CSV metric columns.
    heatmap : dict
        ``x``, ``y`` (parameter names) and ``metric``.
    workers : int or None
    backend : str
        ``numpy`` or ``jax`` (see :func:`fish_sim.core.simulate`).
    """

    source: str
    base: dict
    axes: list
    sampling: str
    table: np.ndarray
    scenarios: list = field(default_factory=list)
    metrics: list = field(default_factory=list)
    heatmap: dict = field(default_factory=dict)
    workers: int | None = None
    shape: tuple = ()
    backend: str = "numpy"

    @property
    def size(self):
        """Number of samples N."""
        return len(self.table)


class _Problems:
    def __init__(self, source):
        self.source = source
        self.items = []

    def fail(self, key, reason):
        self.items.append((key, reason))

    def raise_if_any(self):
        if self.items:
            raise ScenarioError(self.items, self.source)

    def number(self, value, key, low=-math.inf, high=math.inf, integer=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                integer and not isinstance(value, int)):
            kind = "an integer" if integer else "a number"
            self.fail(key, f"must be {kind}, got {value!r}")
            return None
        if not (math.isfinite(value) and low <= value <= high):
            self.fail(key, f"must be in [{low:g}, {high:g}], got {value!r}")
            return None
        return value

    def numbers(self, value, key, length=None):
        if not isinstance(value, list) or (length is not None and len(value) != length):
            size = f"{length} numbers" if length else "numbers"
            self.fail(key, f"must be a list of {size}, got {value!r}")
            return None
        out = [self.number(x, f"{key}[{i}]") for i, x in enumerate(value)]
        return None if any(x is None for x in out) else [float(x) for x in out]


def parse_key(key):
    """Split a dotted scenario key with list indices into path parts.

    ``"joints.caudal.terms[0][2]"`` -> ``("joints", "caudal", "terms", 0, 2)``.

    Raises
    ------
    ValueError
        If the key is not of that form.
    """
    parts, position = [], 0
    text = key.strip()
    while position < len(text):
        if parts and text[position] == ".":
            position += 1
        match = _TOKEN.match(text, position)
        if match is None or (match.group(1) and parts and text[position - 1] != "."):
            raise ValueError(f"bad key {key!r} (expected e.g. joints.caudal.terms[0][2])")
        parts.append(match.group(1) if match.group(1) else int(match.group(2)))
        position = match.end()
    if not parts or not isinstance(parts[0], str):
        raise ValueError(f"bad key {key!r}")
    return tuple(parts)


def set_path(data, path, value):
    """Set ``value`` at ``path`` in nested dicts/lists; missing mapping keys are created.

    Raises
    ------
    KeyError
        With a reason when a list index does not exist or a part is not a container.
    """
    node = data
    for depth, (part, following) in enumerate(zip(path[:-1], path[1:], strict=True)):
        where = _format_path(path[:depth + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise KeyError(f"{where} does not exist in the base scenario")
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise KeyError(f"{_format_path(path[:depth])} is not a mapping")
        if part not in node or node[part] is None:
            if isinstance(following, int):
                raise KeyError(f"{where} does not exist in the base scenario")
            node[part] = {}
        node = node[part]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise KeyError(f"{_format_path(path)} does not exist in the base scenario")
    elif not isinstance(node, dict):
        raise KeyError(f"{_format_path(path[:-1])} is not a mapping")
    node[last] = value


def _format_path(path):
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _parse_targets(problems, value, key):
    if isinstance(value, (str, dict)):
        value = [value]
    if not isinstance(value, list) or not value:
        problems.fail(key, "must be a scenario key or a list of them")
        return None
    targets = []
    for i, item in enumerate(value):
        ikey = f"{key}[{i}]"
        scale, offset = 1.0, 0.0
        if isinstance(item, dict):
            unknown = set(item) - {"key", "scale", "offset"}
            if unknown or "key" not in item:
                problems.fail(ikey, "must be KEY or {key: KEY, scale: S, offset: O}")
                continue
            scale = problems.number(item.get("scale", 1.0), f"{ikey}.scale")
            offset = problems.number(item.get("offset", 0.0), f"{ikey}.offset")
            item = item["key"]
        if not isinstance(item, str):
            problems.fail(ikey, f"must be a scenario key, got {item!r}")
            continue
        try:
            path = parse_key(item)
        except ValueError as error:
            problems.fail(ikey, str(error))
            continue
        if path[0] not in _SWEEPABLE:
            problems.fail(ikey, f"{item!r}: only keys under {', '.join(_SWEEPABLE)} can be "
                          "swept (every sample shares the model, vehicle, forces, duration "
                          "and step)")
            continue
        if scale is not None and offset is not None:
            targets.append(Target(item, path, float(scale), float(offset)))
    return tuple(targets) if len(targets) == len(value) else None


def _parse_axis(problems, name, node, sampling):
    key = f"parameters.{name}"
    if not isinstance(node, dict):
        problems.fail(key, "must be a mapping with 'keys' and values")
        return None
    for extra in set(node) - set(_AXIS_KEYS):
        problems.fail(f"{key}.{extra}", f"unknown key (expected one of: {', '.join(_AXIS_KEYS)})")
    if "keys" not in node:
        problems.fail(f"{key}.keys", "required key is missing")
        return None
    targets = _parse_targets(problems, node["keys"], f"{key}.keys")
    unit = node.get("unit", "")
    if not isinstance(unit, str):
        problems.fail(f"{key}.unit", f"must be a string, got {unit!r}")
    values = bounds = None
    given = [k for k in ("values", "linspace", "range") if k in node]
    wanted = ("values", "linspace") if sampling == "grid" else ("range",)
    if len(given) != 1 or given[0] not in wanted:
        problems.fail(key, f"a {sampling} axis needs exactly one of {' or '.join(wanted)}, "
                      f"got {', '.join(given) or 'none'}")
        return None
    if "values" in node:
        values = problems.numbers(node["values"], f"{key}.values")
        if values is not None and not values:
            problems.fail(f"{key}.values", "must not be empty")
            values = None
    elif "linspace" in node:
        spec = node["linspace"]
        if not isinstance(spec, list) or len(spec) != 3:
            problems.fail(f"{key}.linspace", f"must be [start, stop, count], got {spec!r}")
            return None
        start = problems.number(spec[0], f"{key}.linspace[0]")
        stop = problems.number(spec[1], f"{key}.linspace[1]")
        count = problems.number(spec[2], f"{key}.linspace[2]", 1, 10_000, integer=True)
        if None not in (start, stop, count):
            values = np.linspace(start, stop, count).tolist()
    else:
        bounds = problems.numbers(node["range"], f"{key}.range", length=2)
        if bounds is not None and not bounds[0] < bounds[1]:
            problems.fail(f"{key}.range", f"lower must be below upper, got {bounds}")
            bounds = None
    if targets is None or (values is None and bounds is None):
        return None
    return Axis(name, targets, None if values is None else tuple(values),
                None if bounds is None else tuple(bounds), unit if isinstance(unit, str) else "")


def load_sweep(path, samples=None, duration=None):
    """Load and validate a sweep file and build every sample's scenario.

    Parameters
    ----------
    path : str or path-like
        Sweep YAML.
    samples : int, optional
        Random sampling: override the file's ``samples``.
    duration : float, optional
        Override the duration, s.

    Returns
    -------
    Sweep

    Raises
    ------
    ScenarioError
        Naming the offending key of the sweep file (or of the sample scenario it produced).
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError([("", f"cannot read sweep file: {error.strerror}")], source) from None
    data = read_yaml(text, source)
    problems = _Problems(source)
    if not isinstance(data, dict):
        raise ScenarioError([("", "a sweep file must be a mapping")], source)
    for key in data:
        if key not in _TOP_KEYS:
            problems.fail(str(key), f"unknown key (expected one of: {', '.join(_TOP_KEYS)})")
    for key in ("scenario", "parameters"):
        if key not in data:
            problems.fail(key, "required key is missing")
    problems.raise_if_any()

    base = _load_base(problems, data["scenario"], path.parent)
    sampling = data.get("sampling", "grid")
    if sampling not in ("grid", "random"):
        problems.fail("sampling", f"must be 'grid' or 'random', got {sampling!r}")
        sampling = "grid"
    count = data.get("samples")
    if samples is not None:
        count = samples
    seed = data.get("seed", 0)
    if sampling == "random":
        if count is None:
            problems.fail("samples", "required for random sampling")
        else:
            count = problems.number(count, "samples", 1, _MAX_SAMPLES, integer=True)
        seed = problems.number(seed, "seed", 0, 2**63 - 1, integer=True)
    else:
        for key in ("samples", "seed"):
            if key in data:
                problems.fail(key, "only for 'sampling: random'")
    if "model" in data and base is not None:
        base["model"] = data["model"]
    if duration is not None:
        data["duration"] = duration
    for key in ("duration", "dt"):
        if key in data and base is not None:
            base[key] = problems.number(data[key], key, 0.0, 3600.0)
    if isinstance(data.get("set"), dict) and base is not None:
        for key, value in data["set"].items():
            try:
                set_path(base, parse_key(str(key)), value)
            except (ValueError, KeyError) as error:
                problems.fail(f"set.{key}", str(error).strip("'\""))
    elif "set" in data:
        problems.fail("set", "must be a mapping of scenario keys to values")

    axes = []
    parameters = data["parameters"]
    if not isinstance(parameters, dict) or not parameters:
        problems.fail("parameters", "must be a non-empty mapping of parameter names to axes")
    else:
        for name, node in parameters.items():
            if name in METRICS or name in ("sample", "finite"):
                problems.fail(f"parameters.{name}", "name clashes with a CSV column")
                continue
            axis = _parse_axis(problems, str(name), node, sampling)
            if axis is not None:
                axes.append(axis)
    metrics = data.get("metrics", list(METRICS))
    if not isinstance(metrics, list) or not metrics:
        problems.fail("metrics", f"must be a list of metrics out of {', '.join(METRICS)}")
        metrics = list(METRICS)
    for i, metric in enumerate(metrics):
        if metric not in METRICS:
            problems.fail(f"metrics[{i}]", f"unknown metric {metric!r} (one of "
                          f"{', '.join(METRICS)})")
    heatmap = _parse_heatmap(problems, data.get("heatmap"), axes, metrics)
    workers = data.get("workers")
    if workers is not None:
        workers = problems.number(workers, "workers", 1, 1024, integer=True)
    backend = data.get("backend", "numpy")
    if backend not in BACKENDS:
        problems.fail("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    problems.raise_if_any()

    if sampling == "grid":
        shape = tuple(len(a.values) for a in axes)
        total = int(np.prod(shape))
        if total > _MAX_SAMPLES:
            raise ScenarioError([("parameters", f"the grid has {total} samples, more than "
                                  f"{_MAX_SAMPLES}")], source)
        table = np.array(list(itertools.product(*[a.values for a in axes])), dtype=float)
    else:
        shape = ()
        rng = np.random.default_rng(seed)
        table = np.column_stack([rng.uniform(a.range[0], a.range[1], count) for a in axes])
    sweep = Sweep(source, base, axes, sampling, table.reshape(-1, len(axes)), [], metrics,
                  heatmap, workers, shape, backend)
    sweep.scenarios = _sample_scenarios(sweep, path.parent)
    return sweep


def _load_base(problems, value, base_dir):
    if not isinstance(value, str) or not value:
        problems.fail("scenario", f"must be a path to a scenario file, got {value!r}")
        return None
    scenario_path = Path(value).expanduser()
    if not scenario_path.is_absolute():
        scenario_path = Path(base_dir) / scenario_path
    try:
        text = scenario_path.read_text(encoding="utf-8")
    except OSError as error:
        problems.fail("scenario", f"cannot read {scenario_path}: {error.strerror}")
        return None
    try:
        data = read_yaml(text, str(scenario_path))
    except ScenarioError as error:
        problems.fail("scenario", error.format())
        return None
    if not isinstance(data, dict):
        problems.fail("scenario", f"{scenario_path} is not a scenario mapping")
        return None
    if "gait" in data or "controllers" in data:
        problems.fail("scenario", f"{scenario_path} is closed loop (gait/controllers); a sweep "
                      "runs open-loop joint inputs only")
        return None
    data["__path__"] = str(scenario_path)
    return data


def _parse_heatmap(problems, node, axes, metrics):
    names = [a.name for a in axes]
    default = {"x": names[-1] if names else None, "y": names[-2] if len(names) > 1 else None,
               "metric": metrics[0] if metrics else None}
    if node is None:
        return default
    if not isinstance(node, dict):
        problems.fail("heatmap", "must be a mapping {x: PARAM, y: PARAM, metric: METRIC}")
        return default
    out = dict(default)
    for key in node:
        if key not in ("x", "y", "metric"):
            problems.fail(f"heatmap.{key}", "unknown key (expected one of: x, y, metric)")
    for key in ("x", "y"):
        if key in node:
            if node[key] not in names:
                problems.fail(f"heatmap.{key}", f"{node[key]!r} is not a parameter (one of "
                              f"{', '.join(names)})")
            out[key] = node[key]
    if out["x"] is not None and out["x"] == out["y"]:
        problems.fail("heatmap.y", "must differ from heatmap.x")
    if "metric" in node:
        if node["metric"] not in metrics:
            problems.fail("heatmap.metric", f"{node['metric']!r} is not one of the metrics "
                          f"({', '.join(metrics)})")
        out["metric"] = node["metric"]
    return out


def _sample_scenarios(sweep, base_dir):
    base = dict(sweep.base)
    scenario_path = base.pop("__path__")
    from fish_bringup.runner import check_travel

    scenarios, problems, vehicle = [], [], None
    for index, row in enumerate(sweep.table):
        data = copy.deepcopy(base)
        for axis, value in zip(sweep.axes, row, strict=True):
            for i, target in enumerate(axis.targets):
                try:
                    set_path(data, target.path, float(target.scale * value + target.offset))
                except KeyError as error:
                    raise ScenarioError([(f"parameters.{axis.name}.keys[{i}]",
                                          str(error).strip("'\""))], sweep.source) from None
        try:
            scenario = parse_scenario(data, source=scenario_path,
                                      base_dir=Path(scenario_path).parent)
        except ScenarioError as error:
            problems.extend(_blame(sweep, index, row, error.problems))
            if len(problems) >= 5:
                break
            continue
        if vehicle is None:
            vehicle = _vehicle(scenario)
        try:
            check_travel(scenario, vehicle)
        except ScenarioError as error:
            problems.extend(_blame(sweep, index, row, error.problems))
            if len(problems) >= 5:
                break
            continue
        scenarios.append(scenario)
    if problems:
        raise ScenarioError(problems, sweep.source)
    return scenarios


def _vehicle(scenario):
    from fish_sim.core import load_vehicle

    try:
        return load_vehicle(scenario.vehicle)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ScenarioError([("scenario", f"vehicle rejected by fish_sim: {error}")],
                            scenario.source) from None


def _blame(sweep, index, row, problems):
    """Name the parameter whose keys produced an invalid sample scenario."""
    values = ", ".join(f"{a.name}={v:g}" for a, v in zip(sweep.axes, row, strict=True))
    out = []
    for key, reason in problems:
        scores = []
        for axis in sweep.axes:
            for target in axis.targets:
                if key == target.key or key.startswith(target.key):
                    scores.append((0, axis.name))
                elif target.key.startswith(key):
                    scores.append((1, axis.name))
                elif key.startswith(_format_path(target.path[:2])):
                    scores.append((2, axis.name))
        where = f"parameters.{min(scores, key=lambda s: s[0])[1]}" if scores else "scenario"
        out.append((where, f"sample {index} ({values}): {key}: {reason}"))
    return out


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


def scenario_inputs(scenarios):
    """Batch inputs of open-loop scenarios: gaits, initial-state arguments, thrust.

    Returns
    -------
    gaits : fish_sim.core.batch.GaitBatch
    initial : dict
        Keyword arguments of :func:`fish_sim.core.batch.initial_states` (per vehicle).
    thrust : tuple or None
        ``(magnitude (N,), direction (N, 3))`` for the simplified model, else None.
    """
    from fish_graph.joints import JOINT_NAMES
    from fish_sim.core.batch import GaitBatch

    biases = [[s.joints[n].bias for n in JOINT_NAMES] for s in scenarios]
    terms = [[list(s.joints[n].terms) for n in JOINT_NAMES] for s in scenarios]
    gaits = GaitBatch.from_terms(biases, terms)
    command0 = gaits(0.0)
    joints = np.array([s.initial.joints if s.initial.joints is not None else command0[i]
                       for i, s in enumerate(scenarios)], dtype=float)
    initial = {
        "positions": np.array([s.initial.position for s in scenarios], dtype=float),
        "rpy": np.array([s.initial.rpy for s in scenarios], dtype=float),
        "velocity": np.array([s.initial.velocity for s in scenarios], dtype=float),
        "angular_velocity": np.array([s.initial.angular_velocity for s in scenarios],
                                     dtype=float),
        "joints": joints,
    }
    thrust = None
    if any(s.thrust is not None for s in scenarios):
        magnitude = np.array([s.thrust.magnitude if s.thrust else 0.0 for s in scenarios])
        direction = np.array([s.thrust.direction if s.thrust else (1.0, 0.0, 0.0)
                              for s in scenarios], dtype=float)
        thrust = (magnitude, direction)
    return gaits, initial, thrust


def trajectory_metrics(duration, position0, position1, rpy0, rpy1, path_length, yaw_change):
    """Metrics of :data:`METRICS` from the start and end of runs (arrays over vehicles).

    Parameters
    ----------
    duration : float
        s.
    position0, position1 : array_like, shape (N, 3)
        Initial and final positions, world ENU, m.
    rpy0, rpy1 : array_like, shape (N, 3)
        Initial and final roll, pitch, yaw, rad.
    path_length : array_like, shape (N,)
        m.
    yaw_change : array_like, shape (N,)
        Unwrapped net yaw change, rad.

    Returns
    -------
    dict of str to numpy.ndarray, shape (N,)
    """
    position0, position1 = np.atleast_2d(position0), np.atleast_2d(position1)
    rpy0, rpy1 = np.atleast_2d(rpy0), np.atleast_2d(rpy1)
    displacement = position1 - position0
    yaw0 = rpy0[:, 2]
    heading = np.column_stack([np.cos(yaw0), np.sin(yaw0)])
    forward = (displacement[:, :2] * heading).sum(axis=1)
    lateral = displacement[:, 1] * heading[:, 0] - displacement[:, 0] * heading[:, 1]
    distance = np.sqrt((displacement * displacement).sum(axis=1))
    path_length = np.asarray(path_length, dtype=float)
    yaw_change = np.asarray(yaw_change, dtype=float)

    def wrapped(angle):
        return np.pi - (np.pi - angle) % (2.0 * np.pi)

    return {
        "forward_speed": forward / duration,
        "lateral_speed": lateral / duration,
        "net_speed": distance / duration,
        "mean_speed": path_length / duration,
        "path_length": path_length,
        "yaw_rate": yaw_change / duration,
        "yaw_change": yaw_change,
        "depth_change": -(displacement[:, 2]),
        "pitch_change": wrapped(rpy1[:, 1] - rpy0[:, 1]),
        "roll_change": wrapped(rpy1[:, 0] - rpy0[:, 0]),
    }


def run_metrics(result):
    """Metrics of one ``fish run`` result (:func:`fish_bringup.headless.run_scenario`)."""
    from fish_bringup.trajectory import path_length

    tr = result.trajectory
    duration = float(tr.t[-1] - tr.t[0])
    metrics = trajectory_metrics(duration, tr.position[0], tr.position[-1], tr.rpy[0],
                                 tr.rpy[-1], [path_length(tr.position)],
                                 [tr.rpy[-1, 2] - tr.rpy[0, 2]])
    return {name: float(value[0]) for name, value in metrics.items()}


_QUEUE = None


def _init_worker(queue, cpus=None):
    global _QUEUE
    _QUEUE = queue
    if cpus is not None:
        # One CPU per worker, before any JAX threads start (they inherit it): the workers do
        # not compete for a core, and the compiled step keeps its threads together.
        os.sched_setaffinity(0, {cpus.get()})


def run_chunk(job):
    """Integrate one chunk of samples; return ``(index, metrics dict, finite)``.

    ``job`` is ``(index, scenarios, backend)``: the chunk's position, its scenarios and the
    integrator backend. Progress is put on the worker queue as simulated vehicle-seconds.
    """
    from fish_bringup.runner import default_model_factory
    from fish_sim.core.batch import initial_states, simulate_batch

    index, scenarios, backend = job
    first = scenarios[0]
    model = default_model_factory(first)
    gaits, initial, thrust = scenario_inputs(scenarios)
    states0 = initial_states(model, **initial)
    dt = first.dt if first.dt is not None else float(model.default_dt)
    queue, count = _QUEUE, len(scenarios)
    reported = [0]

    def progress(done, total):
        if queue is not None:
            queue.put((done - reported[0]) * first.duration / total * count)
            reported[0] = done

    result = simulate_batch(model, states0, first.duration, gaits, dt=dt,
                            record_every=result_stride(first.duration, dt), thrust=thrust,
                            progress=progress, progress_every=_PROGRESS_STEPS,
                            backend=backend)
    rpy = model.rpy(np.stack([states0, result.final]))
    metrics = trajectory_metrics(result.duration, model.position(states0),
                                 model.position(result.final), rpy[0], rpy[1],
                                 result.path_length, result.yaw_change)
    return index, metrics, result.finite


def result_stride(duration, dt):
    """Record stride of a sweep run: the metrics need only the first and last states."""
    return max(1, int(math.ceil(duration / dt)))


def default_cpus():
    """Return the CPUs this process may run on (all of them where there is no affinity call)."""
    try:
        return os.sched_getaffinity(0)
    except (AttributeError, OSError):
        return set(range(os.cpu_count() or 1))


def default_workers():
    """Return the number of local cores usable by this process."""
    return len(default_cpus())


def run_sweep(sweep, workers=None, show_progress=None, backend=None):
    """Run every sample of a sweep in batch, chunked over worker processes.

    Parameters
    ----------
    sweep : Sweep
    workers : int, optional
        Processes; default the sweep file's ``workers`` or every local core. One worker runs
        in this process.
    show_progress : bool, optional
        tqdm progress bar on stderr (None: only on a terminal).
    backend : {"numpy", "jax"}, optional
        Integrator; default the sweep file's.

    Returns
    -------
    dict
        ``metrics`` (name -> (N,) array), ``finite`` (N,) bool, ``workers``, ``wall_time`` s,
        ``vehicle_seconds``.
    """
    from tqdm import tqdm

    workers = int(workers or sweep.workers or default_workers())
    workers = max(1, min(workers, sweep.size))
    chunks = [c.tolist() for c in np.array_split(np.arange(sweep.size), workers)]
    backend = backend or sweep.backend
    jobs = [(i, [sweep.scenarios[j] for j in chunk], backend) for i, chunk in enumerate(chunks)]
    total = sweep.size * sweep.scenarios[0].duration
    disable = None if show_progress is None else not show_progress
    start = time.perf_counter()
    with tqdm(total=total, unit="veh-s", desc="sweep", disable=disable,
              bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} vehicle-s [{elapsed}<{remaining}]",
              file=sys.stderr) as bar:
        if workers == 1:
            class _Bar:
                @staticmethod
                def put(amount):
                    _advance(bar, amount)

            _init_worker(_Bar)
            try:
                outputs = [run_chunk(jobs[0])]
            finally:
                _init_worker(None)
        else:
            outputs = _run_pool(jobs, workers, bar)
    wall = time.perf_counter() - start
    outputs.sort(key=lambda item: item[0])
    metrics = {name: np.concatenate([o[1][name] for o in outputs]) for name in METRICS}
    finite = np.concatenate([o[2] for o in outputs])
    for name in metrics:
        metrics[name] = np.where(finite, metrics[name], np.nan)
    return {"metrics": metrics, "finite": finite, "workers": workers, "wall_time": wall,
            "vehicle_seconds": total, "backend": backend}


def _advance(bar, amount):
    """Advance the bar, never past its total (the float increments round)."""
    bar.update(max(0.0, min(amount, bar.total - bar.n)))


def _run_pool(jobs, workers, bar):
    import multiprocessing
    import queue as queue_module

    # Spawned, not forked: a fork copies whatever threads the parent runs (JAX's, once
    # anything in this process imported it; BLAS pools) into a child that cannot use them.
    context = multiprocessing.get_context("spawn")
    progress = context.Queue()
    allowed = sorted(default_cpus())
    cpus = None
    if hasattr(os, "sched_setaffinity") and workers <= len(allowed):
        cpus = context.Queue()
        for cpu in allowed[:workers]:
            cpus.put(cpu)
    # One CPU each: numpy's BLAS pools too must not outnumber it.
    blas = one_blas_thread_in_children() if cpus is not None else contextlib.nullcontext()
    with blas, context.Pool(workers, initializer=_init_worker,
                            initargs=(progress, cpus)) as pool:
        pending = [pool.apply_async(run_chunk, (job,)) for job in jobs]
        while not all(p.ready() for p in pending):
            try:
                _advance(bar, progress.get(timeout=0.1))
            except queue_module.Empty:
                pass
        outputs = [p.get() for p in pending]
        while True:
            try:
                _advance(bar, progress.get_nowait())
            except queue_module.Empty:
                break
    return outputs


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------


def write_csv(sweep, outcome, path):
    """Write one row per sample: ``sample``, the parameters, ``finite``, the metrics."""
    names = [a.name for a in sweep.axes]
    with open(path, "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["sample", *names, "finite", *sweep.metrics])
        for index, row in enumerate(sweep.table):
            values = [outcome["metrics"][m][index] for m in sweep.metrics]
            writer.writerow([index, *(f"{v:.12g}" for v in row),
                             int(outcome["finite"][index]),
                             *("" if not math.isfinite(v) else f"{v:.12g}" for v in values)])


def heatmap_grid(sweep, values):
    """Mean of ``values`` (N,) on the grid of the heat map's axes: (xs, ys, (ny, nx))."""
    names = [a.name for a in sweep.axes]
    ix, iy = names.index(sweep.heatmap["x"]), names.index(sweep.heatmap["y"])
    xs, ys = np.array(sweep.axes[ix].values), np.array(sweep.axes[iy].values)
    grid = np.asarray(values, dtype=float).reshape(sweep.shape)
    other = tuple(i for i in range(len(names)) if i not in (ix, iy))
    with np.errstate(all="ignore"):
        grid = np.nanmean(grid, axis=other) if other else grid
    kept = [i for i in range(len(names)) if i in (ix, iy)]
    if kept.index(iy) > kept.index(ix):
        grid = grid.T
    return xs, ys, grid


def _edges(centres):
    centres = np.asarray(centres, dtype=float)
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle,
                           [2 * centres[-1] - middle[-1]]])


def _colour_scale(values):
    """Diverging colours centred on 0 for a metric of both signs, else viridis."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size and finite.min() < 0.0 < finite.max():
        bound = float(np.abs(finite).max())
        return {"cmap": "RdBu_r", "vmin": -bound, "vmax": bound}, True
    return {"cmap": "viridis"}, False


def write_heatmap(sweep, outcome, path):
    """Draw the heat map of ``heatmap.metric`` over ``heatmap.x`` and ``heatmap.y`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metric = sweep.heatmap["metric"]
    unit = METRICS[metric][0]
    axes = {a.name: a for a in sweep.axes}
    values = outcome["metrics"][metric]
    colours, signed = _colour_scale(values)
    figure, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    title = f"{Path(sweep.source).name}: {metric}"
    if len(sweep.axes) == 1:
        axis = sweep.axes[0]
        ax.plot(sweep.table[:, 0], values, "o-" if sweep.sampling == "grid" else "o")
        ax.set_xlabel(axis.label)
        ax.set_ylabel(f"{metric} ({unit})")
    elif sweep.sampling == "grid":
        xs, ys, grid = heatmap_grid(sweep, values)
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), grid, shading="flat", **colours)
        figure.colorbar(mesh, ax=ax, label=f"{metric} ({unit})")
        if grid.size <= 144:
            finite = grid[np.isfinite(grid)]
            middle = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
            for j, y in enumerate(ys):
                for i, x in enumerate(xs):
                    if np.isfinite(grid[j, i]):
                        dark = (abs(grid[j, i]) > 0.6 * colours["vmax"] if signed
                                else grid[j, i] < middle)
                        ax.text(x, y, f"{grid[j, i]:.3g}", ha="center", va="center",
                                fontsize=7, color="w" if dark else "k")
        if len(sweep.axes) > 2:
            title += " (mean over the other parameters)"
    else:
        names = [a.name for a in sweep.axes]
        x = sweep.table[:, names.index(sweep.heatmap["x"])]
        y = sweep.table[:, names.index(sweep.heatmap["y"])]
        points = ax.scatter(x, y, c=values, s=30, **colours)
        figure.colorbar(points, ax=ax, label=f"{metric} ({unit})")
    if len(sweep.axes) > 1:
        ax.set_xlabel(axes[sweep.heatmap["x"]].label)
        ax.set_ylabel(axes[sweep.heatmap["y"]].label)
    ax.set_title(title, fontsize=10)
    figure.savefig(path, dpi=110)
    plt.close(figure)


# --------------------------------------------------------------------------------------------
# Subcommand
# --------------------------------------------------------------------------------------------


def register(subparsers):
    """Add the ``sweep`` subcommand to the ``fish`` command's subparsers."""
    parser = subparsers.add_parser(
        "sweep", help="sweep gait parameters of a scenario in batch (CSV + heat map)",
        description="Run every sample of SWEEP.yaml (a grid or random sample of gait "
                    "parameters of one base scenario) in batch on all local cores; write a "
                    "CSV with one row per sample and a heat map PNG. Exit status 2 when the "
                    "sweep file is invalid.")
    parser.add_argument("sweep", metavar="SWEEP.yaml", help="sweep file")
    parser.add_argument("-o", "--output-dir", metavar="DIR", default=".",
                        help="folder of the outputs (default: the working directory)")
    parser.add_argument("--csv", metavar="FILE",
                        help="CSV path (default: DIR/<sweep name>.csv)")
    parser.add_argument("--png", metavar="FILE",
                        help="heat map path (default: DIR/<sweep name>.png)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes (default: the file's, else all local cores)")
    parser.add_argument("--backend", choices=BACKENDS,
                        help="integrator: numpy, or jax (compiled; default: the file's, "
                             "else numpy)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="override the duration of every sample, s")
    parser.add_argument("--samples", type=int, metavar="N",
                        help="random sampling: override the number of samples")
    parser.add_argument("--check", action="store_true",
                        help="only validate the sweep file and every sample scenario")
    parser.add_argument("--progress", dest="progress", action="store_true", default=None,
                        help="always show the progress bar (default: on a terminal)")
    parser.add_argument("--no-progress", dest="progress", action="store_false",
                        help="never show the progress bar")
    parser.set_defaults(handler=sweep_command)
    return parser


def sweep_command(args):
    """Handle ``fish sweep``; return the exit status."""
    if args.workers is not None and args.workers < 1:
        raise ScenarioError([("--workers", f"must be >= 1, got {args.workers}")], "fish sweep")
    if args.samples is not None and args.samples < 1:
        raise ScenarioError([("--samples", f"must be >= 1, got {args.samples}")], "fish sweep")
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError([("--duration", f"must be > 0 s, got {args.duration}")],
                            "fish sweep")
    sweep = load_sweep(args.sweep, samples=args.samples, duration=args.duration)
    first = sweep.scenarios[0]
    shape = " x ".join(str(n) for n in sweep.shape) if sweep.sampling == "grid" else "random"
    describe = (f"{sweep.source}: {sweep.size} samples ({shape}) of "
                f"{', '.join(a.name for a in sweep.axes)}; model {first.model}, "
                f"{first.duration:g} s each")
    if args.check:
        print(f"{describe}: ok")
        return 0
    stem = Path(args.sweep).stem
    out_dir = Path(args.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = Path(args.csv) if args.csv else out_dir / f"{stem}.csv"
    png_path = Path(args.png) if args.png else out_dir / f"{stem}.png"
    outcome = run_sweep(sweep, workers=args.workers, show_progress=args.progress,
                        backend=args.backend)
    write_csv(sweep, outcome, csv_path)
    write_heatmap(sweep, outcome, png_path)
    metric = sweep.heatmap["metric"]
    values = outcome["metrics"][metric]
    rate = outcome["vehicle_seconds"] / max(outcome["wall_time"], 1e-9)
    print(f"{describe}")
    print(f"ran {outcome['vehicle_seconds']:g} vehicle-s in {outcome['wall_time']:.2f} s wall "
          f"on {outcome['workers']} worker{'s' if outcome['workers'] > 1 else ''} "
          f"({rate:.0f} vehicle-s/s, {outcome['backend']} backend)")
    if np.isfinite(values).any():
        best = int(np.nanargmax(values))
        where = ", ".join(f"{a.name}={v:.4g}" for a, v in zip(sweep.axes, sweep.table[best],
                                                               strict=True))
        print(f"{metric}: max {values[best]:.4g} {METRICS[metric][0]} at {where}; "
              f"min {np.nanmin(values):.4g}")
    diverged = int((~outcome["finite"]).sum())
    if diverged:
        print(f"warning: {diverged} samples diverged (finite = 0 in the CSV)", file=sys.stderr)
    print(f"wrote {csv_path} and {png_path}")
    return 0


def main(argv=None):
    """Run ``fish sweep`` (``python -m fish_bringup.sweep SWEEP.yaml ...``); return the status.

    The same as ``fish sweep`` once this module is in ``fish_bringup.cli.COMMAND_MODULES``:
    the ``fish`` parser with this subcommand added, and its error handling (status 2 on an
    invalid file).
    """
    from fish_bringup import cli

    modules = tuple(cli.COMMAND_MODULES)
    if __name__ not in modules and "fish_bringup.sweep" not in modules:
        modules += ("fish_bringup.sweep",)
    original = cli.build_parser
    cli.build_parser = lambda modules_=modules: original(modules_)
    try:
        return cli.main(["sweep", *(sys.argv[1:] if argv is None else argv)])
    finally:
        cli.build_parser = original


if __name__ == "__main__":
    sys.exit(main())
