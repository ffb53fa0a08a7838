"""Parameter sweeps of open-loop gaits: the ``fish sweep`` subcommand.

A sweep file names one base scenario (:mod:`fish_bringup.scenario`) and the gait
parameters to vary; every sample is the base scenario with those values set, validated like
``fish run --set`` (the same keys, the same schema, the same messages). All samples are
integrated together with the fish_sim batch API (:func:`fish_sim.core.batch.simulate_batch`),
split into one chunk per worker process. The result is a CSV with one row per sample (its
parameters and metrics) and a heat map (PNG) of one metric over two parameters.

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
be new. Closed-loop scenarios (``gait`` / ``controllers``) cannot be swept.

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

Modules
-------
spec
    The sweep file schema (pydantic, in the scenario schema's style), :func:`load_sweep`
    and the samples' scenarios.
runner
    :func:`run_sweep`: the samples in batch over worker processes; the metrics.
output
    :func:`write_csv`, :func:`write_heatmap`.
command
    The ``fish sweep`` subcommand (:func:`register`, :func:`sweep_command`).
"""

from .command import register, sweep_command
from .output import heatmap_grid, write_csv, write_heatmap
from .runner import (
    default_cpus,
    default_workers,
    result_stride,
    run_chunk,
    run_sweep,
    scenario_inputs,
)
from .spec import (
    MAX_SAMPLES,
    METRICS,
    SWEEPABLE,
    Axis,
    AxisSpec,
    Heatmap,
    Sweep,
    SweepFile,
    Target,
    load_sweep,
)

__all__ = [
    "MAX_SAMPLES", "METRICS", "SWEEPABLE", "Axis", "AxisSpec", "Heatmap", "Sweep",
    "SweepFile", "Target", "default_cpus", "default_workers", "heatmap_grid", "load_sweep",
    "register", "result_stride", "run_chunk", "run_sweep",
    "scenario_inputs", "sweep_command", "write_csv",
    "write_heatmap",
]
