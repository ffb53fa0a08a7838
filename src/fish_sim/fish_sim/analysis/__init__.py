"""Geometric analysis of the fish model (paper section 4, issue 7).

The control-affine form ``q_dot = f0(q) + sum_i f_i u_i`` with ``q = [p, r, r_dot]`` and the
shape accelerations as inputs (:mod:`.fields`), Lie brackets of any nesting evaluated exactly
by automatic differentiation (:mod:`.brackets`), the rank of their span (:mod:`.rank`) and
averaged-motion predictions for periodic gaits (:mod:`.averaging`). JAX is used in 64-bit
mode; importing this package enables ``jax_enable_x64`` (as does the dynamics core's
compiled backend, :mod:`fish_sim.core.compiled`, its only module that imports JAX). See
``ANALYSIS.md`` of the fish_sim package.
"""

import jax

jax.config.update("jax_enable_x64", True)

# The persistent compilation cache of the compiled step (``$FISH_JAX_CACHE``): the nested
# derivatives compile for tens of seconds, once per machine with it.
from ..core.xla_cache import JAX_CACHE_DIR  # noqa: E402, F401
from .brackets import (  # noqa: E402
    Bracket,
    bracket_field,
    evaluate_bracket,
    evaluate_brackets,
    finite_difference_bracket,
    format_bracket,
    parse_bracket,
)
from .fields import (  # noqa: E402
    STATE_NAMES,
    ControlAffineSystem,
    OperatingPoint,
    VectorField,
    heisenberg_system,
    operating_point,
    unicycle_system,
)
from .rank import SpanRank, span_rank  # noqa: E402
from .structure import StructureCheck, check_fin_brackets  # noqa: E402

__all__ = [
    "STATE_NAMES",
    "Bracket",
    "ControlAffineSystem",
    "OperatingPoint",
    "SpanRank",
    "StructureCheck",
    "VectorField",
    "bracket_field",
    "check_fin_brackets",
    "evaluate_bracket",
    "evaluate_brackets",
    "finite_difference_bracket",
    "format_bracket",
    "heisenberg_system",
    "operating_point",
    "parse_bracket",
    "span_rank",
    "unicycle_system",
]
