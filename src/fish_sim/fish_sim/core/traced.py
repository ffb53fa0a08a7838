"""A model's step as a function of its numeric constants, traced by JAX.

:mod:`.compiled` compiles the models' step with the model's constants baked in as literals,
which needs one compilation per parameter value. Here the constants are collected from the
model (:class:`ModelConstants`) and those that vary are passed as *inputs* of the traced
step (:class:`TracedModel`), so one compilation serves every value of them and the step can
be differentiated with respect to them in forward mode (one tangent per direction). The
step is the models' own
(:meth:`~fish_sim.core.integrator.PrescribedShapeIntegrator.advance`, written once for any
array namespace) in :mod:`.compiled`'s array namespace (``STEP_XP``); what is read out of
every step is the caller's ``observe(start, end, commands, xp)``. System identification
(:mod:`fish_sim.identification`) is the user.

JAX is imported when a step is first traced, not with this module.
"""

from __future__ import annotations

import copy
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .state_layout import SHAPE

__all__ = ["CHUNK_STEPS", "ModelConstants", "TracedModel", "model_signature", "traced_model"]

CHUNK_STEPS = 256
"""Steps per traced call (one compilation for every chunk of every evaluation)."""

ConstantPath = tuple[str, ...]
"""Attribute names from a model down to one of its constants."""

# Models are duck-typed here (any fish_sim model; a rebuilt one holds JAX tracers), and what
# passes through the traced step is a JAX array: both are typed Any.


def _is_part(value: object) -> bool:
    """Tell a sub-object of a model whose constants are the model's (foils, links, bases)."""
    return hasattr(value, "__dict__") and type(value).__module__.startswith("fish_sim.core")


def _is_constant(value: object) -> bool:
    return type(value) is float or (isinstance(value, np.ndarray) and value.dtype.kind == "f")


class ModelConstants:
    """The numeric constants of a model as a flat mapping, and models rebuilt from them.

    A model's step reads its constants from attributes (its own and those of its foils,
    links and shape basis). Collected here by path, they can be replaced by other arrays
    (JAX tracers), so the step becomes a function of the constants: that is what makes the
    vehicle parameters inputs of a traced, differentiable prediction without compiling
    a model per parameter value. The vehicle record and the force switches stay as they
    are (strings and switches decide the code path, not values).
    """

    @staticmethod
    def collect(model: Any) -> dict[ConstantPath, Any]:
        """Return ``{path: value}`` of every float constant of ``model``.

        A path is the attribute names from the model down; a part shared by several
        attributes (the shape basis holds the model's links) appears once, under its
        first path.
        """
        found: dict[ConstantPath, Any] = {}
        seen: set[int] = set()

        def walk(obj: object, prefix: ConstantPath) -> None:
            seen.add(id(obj))
            for name, value in vars(obj).items():
                if name in ("vehicle", "forces"):
                    continue
                if _is_constant(value):
                    found[prefix + (name,)] = value
                elif _is_part(value) and id(value) not in seen:
                    walk(value, prefix + (name,))

        walk(model, ())
        return found

    @staticmethod
    def rebuild(model: Any, values: dict[ConstantPath, Any]) -> Any:
        """Return a shallow copy of ``model`` with the constants at ``values``' paths replaced.

        Parts are copied once each (a shared part stays shared), so the original model is
        untouched.
        """
        copies: dict[int, Any] = {}

        def clone(obj: Any) -> Any:
            if id(obj) in copies:
                return copies[id(obj)]
            twin = copy.copy(obj)
            copies[id(obj)] = twin
            for name, value in vars(obj).items():
                if name not in ("vehicle", "forces") and _is_part(value):
                    object.__setattr__(twin, name, clone(value))
            return twin

        twin = clone(model)
        for path, value in values.items():
            owner = twin
            for name in path[:-1]:
                owner = getattr(owner, name)
            object.__setattr__(owner, path[-1], value)
        return twin


class TracedModel:
    """The model's step traced by JAX with the varying constants as inputs.

    ``run(values, state0, commands)`` integrates chunk by chunk and returns the observables
    at every step; with ``d_values`` and ``d_state0`` (and ``d_commands``) it adds their
    forward-mode derivatives along those tangent directions of (constants, initial state,
    commands).

    Parameters
    ----------
    model
        The model whose step is traced; its constants at ``paths`` become inputs.
    paths : sequence of tuple
        Paths of :meth:`ModelConstants.collect` of the constants passed as inputs.
    dt : float
        Integration step, s.
    observe : callable
        ``observe(start, end, commands, xp) -> array (..., n)``: what is read of each step,
        from its start and end states (..., 21) and the commands (..., 4) held over it, in
        the array namespace ``xp``.
    """

    def __init__(
        self,
        model: Any,
        paths: Sequence[ConstantPath],
        dt: float,
        observe: Callable[..., Any],
    ):
        import jax  # lazy: only the fit needs JAX

        from .compiled import STEP_XP

        self._jax = jax
        self.paths = tuple(paths)
        self.dt = float(dt)
        stages = 2 * model.servo_substeps(dt) + 1
        self._stages = stages

        def chunk(values: Any, state: Any, commands: Any) -> tuple[Any, Any]:
            twin = ModelConstants.rebuild(model, dict(zip(self.paths, values, strict=True)))
            held = STEP_XP.broadcast_to(
                commands[:, None], (commands.shape[0], stages) + commands.shape[1:]
            )

            def one_step(carry: tuple[Any, Any], command: Any) -> tuple[tuple[Any, Any], Any]:
                flat, terms = carry
                new, terms_end = twin.advance(flat, command, None, self.dt, terms, xp=STEP_XP)
                return (new, terms_end), observe(flat, new, command[0], STEP_XP)

            terms = twin.shape_terms(state[:, SHAPE], STEP_XP)
            (end, _), seen = jax.lax.scan(one_step, (state, terms), held)
            return end, seen

        def chunk_tangents(
            values: Any, state: Any, commands: Any, d_values: Any, d_state: Any, d_commands: Any
        ) -> tuple[Any, Any, Any, Any]:
            def along(dv: Any, ds: Any, dc: Any) -> Any:
                return jax.jvp(chunk, (values, state, commands), (dv, ds, dc))

            (end, seen), (d_end, d_seen) = jax.vmap(along, out_axes=(None, 0))(
                d_values, d_state, d_commands
            )
            return end, seen, d_end, d_seen

        self._chunk = jax.jit(chunk)
        self._chunk_tangents = jax.jit(chunk_tangents)
        # The largest batch compiled so far: smaller batches are padded to it, so a fit, its
        # held-out predictions and its variants' fits on fewer recordings compile once.
        self._batch = 0

    def run(
        self,
        values: Sequence[Any],
        state0: ArrayLike,
        commands: np.ndarray,
        d_values: Sequence[Any] | None = None,
        d_state0: ArrayLike | None = None,
        d_commands: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Observables at every step end, (S, B, n), and their tangents (T, S, B, n) or None.

        Parameters
        ----------
        values : list of arrays
            The constants at :attr:`paths`.
        state0 : numpy.ndarray, shape (B, 21)
        commands : numpy.ndarray, shape (S, B, 4)
            Servo targets held over each step, rad.
        d_values : list of arrays, each with a leading tangent axis T, optional
        d_state0 : numpy.ndarray, shape (T, B, 21), optional
        d_commands : numpy.ndarray, shape (T, S, B, 4), optional
            The commands' tangents (zero when not given).
        """
        steps = commands.shape[0]
        length = min(CHUNK_STEPS, 1 << max(0, steps - 1).bit_length())
        pad = (-steps) % length
        if pad:
            commands = np.concatenate([commands, np.repeat(commands[-1:], pad, axis=0)])
        state = np.asarray(state0, dtype=float)
        tangent = None if d_state0 is None else np.asarray(d_state0, dtype=float)
        d_held = np.zeros((0,) + commands.shape)  # the commands' tangents, padded as they
        if tangent is not None:
            d_held = (
                np.zeros((len(tangent),) + commands.shape)
                if d_commands is None
                else np.concatenate(
                    [d_commands, np.zeros(d_commands.shape[:1] + (pad,) + d_commands.shape[2:])],
                    axis=1,
                )
            )
        batch = state.shape[0]
        self._batch = max(self._batch, batch)
        extra = self._batch - batch
        if extra:
            # Copies of the first recording fill the compiled batch; their rows are dropped.
            state = np.concatenate([state, np.repeat(state[:1], extra, axis=0)])
            commands = np.concatenate(
                [commands, np.repeat(commands[:, :1], extra, axis=1)], axis=1
            )
            if tangent is not None:
                tangent = np.concatenate(
                    [tangent, np.repeat(tangent[:, :1], extra, axis=1)], axis=1
                )
                d_held = np.concatenate(
                    [d_held, np.repeat(d_held[:, :, :1], extra, axis=2)], axis=2
                )
        seen_parts, tangent_parts = [], []
        for begin in range(0, commands.shape[0], length):
            block = commands[begin : begin + length]
            if tangent is None:
                state, seen = self._chunk(values, state, block)
            else:
                state, seen, tangent, d_seen = self._chunk_tangents(
                    values, state, block, d_values, tangent, d_held[:, begin : begin + length]
                )
                tangent_parts.append(np.asarray(d_seen))
            seen_parts.append(np.asarray(seen))
        seen = np.concatenate(seen_parts)[:steps, :batch]
        if tangent is None:
            return seen, None
        return seen, np.concatenate(tangent_parts, axis=1)[:, :steps, :batch]


_TRACED: dict[Any, TracedModel] = {}


def _signature(model: Any, paths: Sequence[ConstantPath]) -> tuple[str, tuple[Any, ...]]:
    """Everything of a model but the traced constants: equal signatures trace alike."""
    # A traced constant is known by its owner and name: a part shared by several attributes
    # is reached by another path here than in ModelConstants.collect.
    traced: set[tuple[int, str]] = set()
    for path in paths:
        owner = model
        for name in path[:-1]:
            owner = getattr(owner, name)
        traced.add((id(owner), path[-1]))
    parts: list[tuple[ConstantPath, bytes | str | None]] = []
    seen: set[int] = set()

    def walk(obj: object, prefix: ConstantPath) -> None:
        seen.add(id(obj))
        for name, value in sorted(vars(obj).items()):
            path = prefix + (name,)
            if name == "vehicle":
                continue
            if _is_constant(value):
                parts.append(
                    (path, None if (id(obj), name) in traced else np.asarray(value).tobytes())
                )
            elif _is_part(value):
                if id(value) not in seen:
                    walk(value, path)
            else:
                parts.append((path, repr(value)))

    walk(model, ())
    return (type(model).__name__, tuple(parts))


def model_signature(model: Any) -> tuple[str, tuple[Any, ...]]:
    """Everything of a model that its step depends on: equal signatures step alike.

    An ``observe`` that reads a model (its joint torques) may compare equal for models of
    one signature, so that :func:`traced_model` reuses one trace for them.
    """
    return _signature(model, ())


def traced_model(
    model: Any, paths: Sequence[ConstantPath], dt: float, observe: Callable[..., Any]
) -> TracedModel:
    """Return the traced step of ``model`` for ``paths``, reused while the rest of it is the same.

    Tracing and compiling take seconds; a fit, its held-out predictions and its plot
    evaluate models that differ only in the traced constants.
    """
    key = (_signature(model, paths), tuple(paths), float(dt), observe)
    if key not in _TRACED:
        if len(_TRACED) >= 8:
            _TRACED.pop(next(iter(_TRACED)))
        _TRACED[key] = TracedModel(model, paths, dt, observe)
    return _TRACED[key]
