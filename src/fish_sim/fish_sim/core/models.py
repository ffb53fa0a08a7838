"""Dynamics models of the fish robot: full (eq. 3), planar and simplified (sec 3.6).

State vector (last axis, length 21, any leading batch shape), identical for all models:

====== ======================================================================
index  content
====== ======================================================================
0:3    x, position of the body-ellipsoid centre in world ENU, m (depth = -z)
3:7    quaternion (x, y, z, w), rotation world <- base_link
7:10   Pi, total angular momentum of bodies and fluid about the base origin, base
       frame, kg m^2/s
10:13  P, total linear momentum of bodies and fluid, base frame, kg m/s
13:17  r, actual servo angles, rad, paper order: 0 peduncle, 1 caudal (relative to
       the peduncle), 2 right pectoral, 3 left pectoral
17:21  r_dot, servo rates, rad/s
====== ======================================================================

Joint signs: tail joints turn about the body z axis (positive swings the tail to the
right, -y); fins turn about the body y axis (positive pitches the leading edge down, which
gives downward lift and a nose-down moment when swimming forward).

Array namespace: the right-hand-side building blocks (:meth:`FullModel.vector_field`,
:meth:`FullModel.body_rates` and the private helpers they call) take an ``xp`` module,
``numpy`` by default. With ``xp=jax.numpy`` the same code is traceable by JAX (the geometric
analysis of ``fish_sim.analysis`` differentiates it exactly); the numpy path is unchanged
(in-place updates for numpy, ``.at[]`` updates for JAX, see :func:`_put` and :func:`_add`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .added_mass import ellipsoid_added_mass_lamb, ellipsoid_added_mass_paper, plate_added_mass
from .lie import (
    COADJOINT,
    HAT_MAP,
    QUAT_RATE,
    QUAT_TO_ROTATION,
    cross,
    hat,
    quaternion_from_rpy,
    rpy_from_quaternion,
    transfer_inertia,
)
from .vehicle import Vehicle

__all__ = ["ForceSwitches", "FullModel", "SimplifiedModel", "make_model", "STATE_SIZE"]

STATE_SIZE = 21
_POS, _QUAT, _MOM, _R, _RD = slice(0, 3), slice(3, 7), slice(7, 13), slice(13, 17), slice(17, 21)
_BODY, _SHAPE = slice(0, 13), slice(13, 21)
SERVO_SUBSTEP = 0.01  # s, longest servo substep: servo |lambda| h <= 0.35
_EPS_SPEED2 = 1e-12  # m^2/s^2, keeps foil coefficients finite at zero speed
# Columns of the full model's shape terms (FullModel._reference_shape_terms), in order.
_SHAPE_COLUMNS = {}
for _name, _size in (("locked", 36), ("gravity", 18), ("rate_maps", 48), ("foil_in", 36),
                     ("foil_out", 36)):
    _start = sum(column.stop - column.start for column in _SHAPE_COLUMNS.values())
    _SHAPE_COLUMNS[_name] = slice(_start, _start + _size)
del _name, _size, _start
_FOIL_COLUMNS = 12   # a foil's rows (chord, normal) x 6 in foil_in and foil_out


def _put(xp, array, index, value):
    """``array[index] = value``: in place for numpy, a functional update for JAX."""
    if xp is np:
        array[index] = value
        return array
    return array.at[index].set(value)


def _add(xp, array, index, value):
    """``array[index] += value``: in place for numpy, a functional update for JAX."""
    if xp is np:
        array[index] += value
        return array
    return array.at[index].add(value)


def _sub(xp, array, index, value):
    """``array[index] -= value``: in place for numpy, a functional update for JAX."""
    if xp is np:
        array[index] -= value
        return array
    return array.at[index].add(-value)


def _spd_inverse(matrix, xp=np):
    """Inverse of a batch of symmetric positive-definite matrices, (..., n, n) -> (..., n, n).

    LAPACK, unless the array namespace has ``unrolled = True``, as the compiled integrator's
    (:data:`fish_sim.core.compiled.STEP_XP`) has. Under XLA the batched LAPACK inverse was
    the slowest operation of a compiled step (1.5 ms for 1,000 6x6 matrices on one core,
    against 0.25 ms unrolled), so there the Cholesky factor L (A = L L^T), its inverse and
    A^-1 = L^-T L^-1 are written out entry by entry, each entry one operation vectorised over
    the batch. The analysis, which differentiates through the inverse with nested ``jvp``,
    keeps LAPACK's: its derivative rule is compact, while the unrolled graph grows too large
    there to compile quickly. The locked inertia is SPD (the body's rigid and added inertia
    plus congruences of the links' mass matrices).
    """
    if not getattr(xp, "unrolled", False):
        return xp.linalg.inv(matrix)
    n = matrix.shape[-1]
    entry = [[matrix[..., i, j] for j in range(n)] for i in range(n)]
    factor = [[None] * n for _ in range(n)]
    for j in range(n):
        factor[j][j] = xp.sqrt(entry[j][j] - sum(factor[j][k] ** 2 for k in range(j)))
        for i in range(j + 1, n):
            factor[i][j] = (entry[i][j] - sum(factor[i][k] * factor[j][k] for k in range(j))
                            ) / factor[j][j]
    inverse_factor = [[None] * n for _ in range(n)]
    for i in range(n):
        inverse_factor[i][i] = 1.0 / factor[i][i]
        for j in range(i):
            inverse_factor[i][j] = -inverse_factor[i][i] * sum(
                factor[i][k] * inverse_factor[k][j] for k in range(j, i))
    rows = [[sum(inverse_factor[k][i] * inverse_factor[k][j] for k in range(max(i, j), n))
             for j in range(n)] for i in range(n)]
    return xp.stack([xp.stack(row, axis=-1) for row in rows], axis=-2)


class _ShapeTerms(NamedTuple):
    """The shape-only quantities of the full model's body rates (see ``FullModel._locked``)."""

    inverse: Any          # (B, 6, 6) I(r)^-1
    shape_momentum: Any   # (B, 6) h
    gravity: Any          # (B, 6, 3) links' weight wrench per unit Gamma
    foil_in: Any          # (B, 6, 6) foil velocities per unit body twist
    foil_offset: Any      # (B, 6) foil velocities of the shape motion
    foil_out: Any         # (B, 6, 6) base wrench per unit foil force


@dataclass(frozen=True)
class ForceSwitches:
    """Which external forces act, and which body added mass is used.

    Attributes
    ----------
    lift : bool
        Quasi-static lift on the pectoral fins and the caudal fin (sec 3.3).
    drag : bool
        Drag on the body and pectoral fins (sec 3.4) and, if the vehicle enables it,
        rotational damping.
    buoyancy, gravity : bool
        Potential forces (sec 3.2).
    added_mass : {"paper", "lamb", "none"}
        Body-ellipsoid added mass: the paper's isotropic value, Lamb's exact ellipsoid
        coefficients, or none (vacuum).
    """

    lift: bool = True
    drag: bool = True
    buoyancy: bool = True
    gravity: bool = True
    added_mass: str = "paper"

    def __post_init__(self):
        """Reject an unknown added-mass option."""
        if self.added_mass not in ("paper", "lamb", "none"):
            raise ValueError(f"added_mass must be 'paper', 'lamb' or 'none', "
                             f"got {self.added_mass!r}")

    @classmethod
    def none(cls, added_mass: str = "paper") -> ForceSwitches:
        """Switches with every external force off (pure Kirchhoff / geometric-phase motion)."""
        return cls(lift=False, drag=False, buoyancy=False, gravity=False, added_mass=added_mass)


def _body_inertia(mass: float, semi_axes, density: float, added_mass: str) -> np.ndarray:
    """Rigid ellipsoid inertia plus the selected added mass, 6x6 about the centre."""
    a2 = np.asarray(semi_axes, dtype=float) ** 2
    rigid = np.diag([mass / 5.0 * (a2[1] + a2[2]), mass / 5.0 * (a2[0] + a2[2]),
                     mass / 5.0 * (a2[0] + a2[1]), mass, mass, mass])
    if added_mass == "paper":
        return rigid + ellipsoid_added_mass_paper(semi_axes, density)
    if added_mass == "lamb":
        return rigid + ellipsoid_added_mass_lamb(semi_axes, density)
    return rigid


def _rigid(mass: float, inertia_diag) -> np.ndarray:
    return np.diag(np.concatenate([np.asarray(inertia_diag, dtype=float), np.full(3, mass)]))


class _ModelBase:
    """Shared state accessors, servo model and RK4 stepping."""

    kind = ""

    def __init__(self, vehicle: Vehicle, forces: ForceSwitches):
        self.vehicle = vehicle
        self.forces = forces
        self.default_dt = float(vehicle.default_dt)
        self._density = vehicle.water_density
        self._g = vehicle.gravity
        tail, fin = vehicle.tail_servo, vehicle.fin_servo
        self._servo_rate = np.array([tail.rate_limit] * 2 + [fin.rate_limit] * 2)
        self._servo_tau = np.array([tail.time_constant] * 2 + [fin.time_constant] * 2)
        self._servo_tau_motor = np.array([tail.motor_time_constant] * 2
                                         + [fin.motor_time_constant] * 2)
        self._servo_travel = np.array([tail.travel] * 2 + [fin.travel] * 2)

    # ----------------------------------------------------------------- construction
    def initial_state(self, position=(0.0, 0.0, -1.0), rpy=(0.0, 0.0, 0.0),
                      velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0),
                      joints=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """State at rest in shape space.

        Parameters
        ----------
        position : array_like, shape (3,)
            Body-ellipsoid centre, world ENU, m (z = -depth).
        rpy : array_like, shape (3,)
            Roll, pitch, yaw (ZYX), rad.
        velocity, angular_velocity : array_like, shape (3,)
            Body twist V (m/s) and Omega (rad/s) in base_link.
        joints : array_like, shape (4,)
            Servo angles, rad; servo rates start at zero.

        Returns
        -------
        numpy.ndarray, shape (21,)
        """
        state = np.zeros(STATE_SIZE)
        state[_POS] = position
        state[_QUAT] = quaternion_from_rpy(np.asarray(rpy, dtype=float))
        state[_R] = joints
        twist = np.concatenate([np.asarray(angular_velocity, float),
                                np.asarray(velocity, float)])
        state[_MOM] = self._momentum_from_twist(state, twist)
        return state

    # ----------------------------------------------------------------- accessors
    @staticmethod
    def position(state) -> np.ndarray:
        """Body-ellipsoid centre, world ENU, m, shape (..., 3)."""
        return np.asarray(state)[..., _POS]

    @staticmethod
    def quaternion(state) -> np.ndarray:
        """Orientation quaternion (x, y, z, w), world <- body, shape (..., 4)."""
        return np.asarray(state)[..., _QUAT]

    @classmethod
    def rpy(cls, state) -> np.ndarray:
        """Roll, pitch, yaw (ZYX, yaw wrapped to (-pi, pi]), rad, shape (..., 3)."""
        return rpy_from_quaternion(cls.quaternion(state))

    @staticmethod
    def joint_angles(state) -> np.ndarray:
        """Actual servo angles, rad, shape (..., 4)."""
        return np.asarray(state)[..., _R]

    @staticmethod
    def joint_rates(state) -> np.ndarray:
        """Actual servo rates, rad/s, shape (..., 4)."""
        return np.asarray(state)[..., _RD]

    def body_velocity(self, state) -> tuple[np.ndarray, np.ndarray]:
        """Body twist in base_link: (V m/s, Omega rad/s), each shape (..., 3)."""
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        twist = self._twist(state.reshape(-1, STATE_SIZE)).reshape(lead + (6,))
        return twist[..., 3:], twist[..., :3]

    # ----------------------------------------------------------------- dynamics
    def _servo_acceleration(self, angles, rates, command, xp=np):
        """Servo model: velocity demand saturating at the rate limit, motor velocity lag."""
        target = xp.minimum(xp.maximum(command, -self._servo_travel), self._servo_travel)
        demand = self._servo_rate * xp.tanh((target - angles)
                                            / (self._servo_tau * self._servo_rate))
        return (demand - rates) / self._servo_tau_motor

    def derivative(self, state, t, joint_command, thrust=None) -> np.ndarray:
        """State derivative d(state)/dt at time t (s) for a held command.

        Parameters
        ----------
        state : array_like, shape (..., 21)
        t : float
            Time, s (the models are autonomous; kept for a uniform signature).
        joint_command : array_like, shape (..., 4)
            Servo targets, rad.
        thrust : tuple (magnitude, direction), optional
            Simplified model only: magnitude N, shape (...,), and body-frame direction,
            shape (..., 3).
        """
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        command = np.broadcast_to(np.asarray(joint_command, float), lead + (4,)).reshape(-1, 4)
        force = self._thrust_vector(thrust, lead)
        return self._rhs(flat, command, force).reshape(lead + (STATE_SIZE,))

    def _thrust_vector(self, thrust, lead):
        if thrust is None:
            return None
        raise ValueError(f"the {self.kind} model takes no thrust input (simplified only)")

    _terms_cache = None

    def _terms_for(self, shape):
        """Shape terms, reused when ``shape`` equals the end shape of the previous step."""
        cache = self._terms_cache
        if cache is not None and cache[0].shape == shape.shape and np.array_equal(cache[0],
                                                                                 shape):
            return cache[1]
        return self._shape_terms(shape)

    def _servo_rates(self, shape, command, xp=np):
        """d(r, r_dot)/dt of the servos, (B, 8): they do not feel the body (stiff servos)."""
        rates = xp.empty_like(shape)
        rates = _put(xp, rates, (slice(None), slice(0, 4)), shape[:, 4:])
        rates = _put(xp, rates, (slice(None), slice(4, None)),
                     self._servo_acceleration(shape[:, :4], shape[:, 4:], command, xp))
        return rates

    def step(self, state, t, dt, joint_command, thrust=None) -> np.ndarray:
        """Advance one step: RK4 for the body on the servo-prescribed shape.

        The servo states (r, r_dot) are decoupled from the body (the servos are stiff and
        position controlled, paper sec 3.5), so they are integrated first with classical
        RK4 on substeps of at most ``SERVO_SUBSTEP`` s; their values at t, t + dt/2 and
        t + dt then prescribe the shape at the stages of the body's RK4 step.
        The servo is the fastest dynamics (|lambda| = 35 rad/s): the substeps keep it
        accurate while the body takes the longer step.

        Parameters
        ----------
        state : array_like, shape (..., 21)
            Any leading batch shape; vehicles are independent.
        t, dt : float
            Current time and step, s.
        joint_command : array_like (..., 4) or callable
            Servo targets, rad. An array is held over the step (zero-order hold); a
            callable ``f(time) -> (..., 4)`` is evaluated at the stage times, which keeps
            the integration fourth order for smooth gaits.
        thrust : tuple or callable, optional
            Simplified model: ``(magnitude N, direction (3,))`` held over the step, or a
            callable of time returning that tuple.

        Returns
        -------
        numpy.ndarray
            New state, same shape; the quaternion is renormalised.
        """
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        commands = self.stage_commands(joint_command, t, dt, lead)
        forces = self.stage_thrusts(thrust, t, dt, lead)
        # The shape-only terms (I(r)^-1, Ad, ...) of a step's end shape are kept for the
        # next step, whose start shape is usually this step's end shape.
        terms_start = self._terms_for(flat[:, _SHAPE])
        new, terms_end = self.advance(flat, commands, forces, dt, terms_start)
        self._terms_cache = (new[:, _SHAPE].copy(), terms_end)
        return new.reshape(lead + (STATE_SIZE,))

    @staticmethod
    def servo_substeps(dt: float) -> int:
        """Servo RK4 substeps n in a step of ``dt`` s: the fewest of at most SERVO_SUBSTEP."""
        return max(1, int(np.ceil(dt / SERVO_SUBSTEP - 1e-9)))

    def stage_times(self, t: float, dt: float) -> np.ndarray:
        """Return the times, s, at which a step samples the command: t + j dt / 2n, j = 0..2n."""
        substeps = self.servo_substeps(dt)
        sub = dt / substeps
        starts = t + np.arange(substeps) * sub
        return np.concatenate([[t], np.column_stack([starts + 0.5 * sub,
                                                    starts + sub]).ravel()])

    def stage_commands(self, joint_command, t: float, dt: float, lead=()) -> np.ndarray:
        """Joint commands at the :meth:`stage_times` of a step, rad, (2n + 1, B, 4).

        ``joint_command`` is an array held over the step or a callable of time (see
        :meth:`step`); ``lead`` is the batch shape of the state (B its size).
        """
        command_shape = tuple(lead) + (4,)

        def as_command(value):
            value = np.asarray(value, dtype=float)
            if value.shape != command_shape:
                value = np.broadcast_to(value, command_shape)
            return value.reshape(-1, 4)

        if callable(joint_command):
            return np.stack([as_command(joint_command(time))
                             for time in self.stage_times(t, dt)])
        held = as_command(joint_command)
        return np.broadcast_to(held, (2 * self.servo_substeps(dt) + 1,) + held.shape)

    def stage_thrusts(self, thrust, t: float, dt: float, lead=()):
        """Thrust force vectors at t, t + dt/2, t + dt, N, (3, B, 3); None without thrust.

        ``thrust`` is ``(magnitude, direction)`` held over the step or a callable of time
        returning it (simplified model only).
        """
        if thrust is None:
            return None
        if not callable(thrust):
            force = self._thrust_vector(thrust, lead)
            return None if force is None else np.broadcast_to(force, (3,) + force.shape)
        return np.stack([self._thrust_vector(thrust(time), lead)
                         for time in (t, t + 0.5 * dt, t + dt)])

    def advance(self, flat, commands, forces, dt: float, terms_start=None, xp=np):
        """One step of flat states from sampled inputs; the core of :meth:`step`.

        Generic in the array namespace: with ``xp=jax.numpy`` it is traced and compiled by
        :mod:`fish_sim.core.compiled` (the same arithmetic, so the same trajectory).

        Parameters
        ----------
        flat : array, shape (B, 21)
            States at the step's start.
        commands : array, shape (2n + 1, B, 4)
            Joint commands at :meth:`stage_times`, rad.
        forces : array, shape (3, B, 3), or None
            Simplified model: thrust force at t, t + dt/2, t + dt, N, body frame.
        dt : float
            Step, s (static: it fixes the stage structure).
        terms_start : tuple, optional
            :meth:`_shape_terms` of the start shape, when the caller has them.

        Returns
        -------
        new : array, shape (B, 21)
            States at t + dt, quaternion renormalised.
        terms_end : tuple
            :meth:`_shape_terms` of the end shape (reusable as the next step's start).
        """
        # Servos: RK4 on n substeps. The body's midpoint stages need the shape at t + dt/2:
        # a substep end when n is even, else the cubic Hermite value in the middle substep,
        # (y0 + y1)/2 + h (f0 - f1)/8, whose O(h^4) error enters the body step multiplied
        # by dt, so the scheme stays fourth order.
        substeps = (commands.shape[0] - 1) // 2
        sub = dt / substeps
        middle = substeps // 2 if substeps % 2 else -1
        shape_start = flat[:, _SHAPE]
        shape, shape_mid = shape_start, None
        rates = self._servo_rates(shape, commands[0], xp)
        for index in range(substeps):
            u_mid, u_end = commands[2 * index + 1], commands[2 * index + 2]
            s2 = self._servo_rates(shape + (0.5 * sub) * rates, u_mid, xp)
            s3 = self._servo_rates(shape + (0.5 * sub) * s2, u_mid, xp)
            s4 = self._servo_rates(shape + sub * s3, u_end, xp)
            new_shape = shape + (sub / 6.0) * (rates + 2.0 * (s2 + s3) + s4)
            if index + 1 == substeps // 2 and middle < 0:
                shape_mid = new_shape
            start_rates = rates
            if index + 1 < substeps or index == middle:
                rates = self._servo_rates(new_shape, u_end, xp)
            if index == middle:
                shape_mid = 0.5 * (shape + new_shape) + (sub / 8.0) * (start_rates - rates)
            shape = new_shape
        shape_end = shape

        # Body: RK4 with the prescribed shape at the stage times; the two midpoint stages
        # share their shape terms.
        half = 0.5 * dt
        f0, f1, f2 = (None, None, None) if forces is None else (forces[0], forces[1], forces[2])
        if terms_start is None:
            terms_start = self._shape_terms(shape_start, xp)
        terms_mid = self._shape_terms(shape_mid, xp)
        terms_end = self._shape_terms(shape_end, xp)
        body = flat[:, _BODY]

        def stage(body_state, shape_state):
            return xp.concatenate([body_state, shape_state], axis=1)

        k1 = self._body_rates(stage(body, shape_start), f0, terms_start, xp)
        k2 = self._body_rates(stage(body + half * k1, shape_mid), f1, terms_mid, xp)
        k3 = self._body_rates(stage(body + half * k2, shape_mid), f1, terms_mid, xp)
        k4 = self._body_rates(stage(body + dt * k3, shape_end), f2, terms_end, xp)
        new_body = body + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        quat = new_body[:, _QUAT]
        new_body = _put(xp, new_body, (slice(None), _QUAT),
                        quat / xp.sqrt((quat * quat).sum(axis=1, keepdims=True)))
        return stage(new_body, shape_end), terms_end

    def _rhs(self, flat, command, thrust, xp=np):
        """Full state derivative (B, 21): body rates and servo rates."""
        derivative = xp.empty_like(flat)
        derivative = _put(xp, derivative, (slice(None), _BODY),
                          self._body_rates(flat, thrust, xp=xp))
        derivative = _put(xp, derivative, (slice(None), _SHAPE),
                          self._servo_rates(flat[:, _SHAPE], command, xp))
        return derivative

    def vector_field(self, flat, joint_command, thrust_force=None, xp=np):
        """State derivative of flat states, generic in the array namespace.

        The right-hand side :meth:`derivative` evaluates (:meth:`step` integrates its body
        and servo parts); with ``xp=jax.numpy`` it is traceable (jit, jvp, jacfwd) by JAX.

        Parameters
        ----------
        flat : array, shape (B, 21)
            States.
        joint_command : array, shape (B, 4)
            Servo targets, rad.
        thrust_force : array, shape (B, 3), optional
            Simplified model: body-frame thrust force, N (magnitude times unit direction).
        xp : module
            ``numpy`` (default) or ``jax.numpy``.

        Returns
        -------
        array, shape (B, 21)
        """
        return self._rhs(flat, joint_command, thrust_force, xp)

    def body_rates(self, flat, thrust_force=None, xp=np):
        """d/dt of (x, quaternion, p), (B, 13), for the shape (r, r_dot) held in ``flat``.

        The body part of :meth:`vector_field`, without the servo model: the shape rows of
        the control-affine form (shape accelerations as inputs) are added by the caller.

        Parameters
        ----------
        flat : array, shape (B, 21)
            States.
        thrust_force : array, shape (B, 3), optional
            Simplified model: body-frame thrust force, N.
        xp : module
            ``numpy`` (default) or ``jax.numpy``.
        """
        return self._body_rates(flat, thrust_force, xp=xp)

    def specific_force(self, state, t, joint_command, thrust=None) -> np.ndarray:
        """Specific force an accelerometer at the base origin reads, base_link, m/s^2.

        f = a - g, with a = V_dot + Omega x V the origin's acceleration in base_link and g
        the gravity vector (so a vehicle at rest, level, reads (0, 0, +9.81)). V_dot is the
        derivative of xi(state) along the vector field, by a central difference.
        """
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        rate = self.derivative(flat, t, np.broadcast_to(
            np.asarray(joint_command, dtype=float), lead + (4,)).reshape(-1, 4),
            None if thrust is None else thrust)
        epsilon = 1e-6
        twist_rate = (self._twist(flat + epsilon * rate)
                      - self._twist(flat - epsilon * rate)) / (2.0 * epsilon)
        twist = self._twist(flat)
        acceleration = twist_rate[:, 3:] + cross(twist[:, :3], twist[:, 3:])
        gravity_dir = -_rotation(flat[:, _QUAT] / np.linalg.norm(flat[:, _QUAT], axis=1,
                                                                 keepdims=True))[:, 2, :]
        return (acceleration - self._g * gravity_dir).reshape(lead + (3,))

    # Subclasses provide _body_rates(flat_state, thrust_force), _twist(flat_state),
    # _momentum_from_twist(state, twist).


class FullModel(_ModelBase):
    """Full 6-DOF body plus 4 servo joints in Hamel form (paper eq. 3).

    Links: 0 body ellipsoid (base), then the moving links in joint order: peduncle, caudal
    fin, right pectoral fin, left pectoral fin. Each moving link frame has its origin on its
    joint axis, axes parallel to base_link at zero angles. Each link carries a 6x6
    generalised inertia M_i (rigid + its own strip-theory added mass; links do not interact
    through the fluid). With Ad_i = Ad_{g_bi(r)^-1} and the shape twist eta_i = J_i(r) r_dot:

    * locked inertia  I(r) = M_body + sum_i Ad_i^T M_i Ad_i,
    * connection      I(r) A(r) r_dot = sum_i Ad_i^T M_i eta_i,
    * reconstruction  xi = I(r)^-1 p - A(r) r_dot,  g_dot = g xi^,
    * momentum        p_dot = ad*_xi p + sum_i Ad_i^T w_i + w_body,
      ad*_xi p = (Pi x Omega + P x V, P x Omega) (eq. 2).

    ``planar=True`` constrains the motion to the horizontal plane (x, y, yaw): only the
    (Omega_3, V_1, V_2) block of I(r) is used and the out-of-plane momentum is held at zero.
    """

    kind = "full"

    def __init__(self, vehicle: Vehicle, forces: ForceSwitches, planar: bool = False):
        super().__init__(vehicle, forces)
        self.planar = planar
        if planar:
            self.kind = "planar"
        v = vehicle
        rho = v.water_density
        self._build_links(v, rho)
        self._build_foils(v, rho)
        self._fit_shape_basis()
        self._build_body(v, rho)
        self._plane = np.array([2, 3, 4])

    # ------------------------------------------------------------------ set-up
    def _build_links(self, v: Vehicle, rho: float) -> None:
        z_axis, y_axis = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
        axes = np.array([z_axis, z_axis, y_axis, y_axis])
        self._axis_hat = hat(axes)                                   # (4, 3, 3)
        self._axis_hat_sq = self._axis_hat @ self._axis_hat
        right_shaft = np.array(v.fin_shaft_position) * np.array([1.0, -1.0, 1.0])
        self._origin_const = np.array([v.peduncle_joint_position, v.peduncle_joint_position,
                                       right_shaft, v.fin_shaft_position], dtype=float)
        self._peduncle_length = v.peduncle_length
        # Absolute link angles and the caudal relative angle from r: [r0, r0+r1, r2, r3, r1].
        self._angle_map = np.array([[1, 1, 0, 0, 0], [0, 1, 0, 0, 1], [0, 0, 1, 0, 0],
                                    [0, 0, 0, 1, 0]], dtype=float)
        # Link twists per unit joint rate, link frames: the joint axes times the absolute
        # rates; the caudal origin also rides on the peduncle (see _reference_jacobians).
        self._jacobian_axes = (np.concatenate([axes, np.zeros((4, 3))], axis=1)[:, :, None]
                               * self._angle_map[:, :4].T[:, None, :])           # (4, 6, 4)

        length, chord_t, span_t = v.peduncle_length, v.caudal_chord, v.caudal_span
        chord_f, span_f = v.fin_chord, v.fin_span
        peduncle_cm = np.array([-length / 2.0, 0.0, 0.0])
        caudal_centre = np.array([-chord_t / 2.0, 0.0, 0.0])
        fin_centre = np.array([(v.fin_shaft_chord_fraction - 0.5) * chord_f, 0.0, 0.0])
        m_p, m_t, m_f = v.peduncle_mass, v.caudal_mass, v.fin_mass
        # Rigid parts: slender rod and thin plates about their centres of mass.
        peduncle = _rigid(m_p, [m_p * 0.01**2, m_p * length**2 / 12, m_p * length**2 / 12])
        caudal = _rigid(m_t, [m_t * span_t**2 / 12, m_t * (chord_t**2 + span_t**2) / 12,
                              m_t * chord_t**2 / 12])
        fin = _rigid(m_f, [m_f * span_f**2 / 12, m_f * chord_f**2 / 12,
                           m_f * (chord_f**2 + span_f**2) / 12])
        if v.link_added_mass:
            # Caudal strips are vertical sections of height span_t stacked along the chord.
            caudal = caudal + plate_added_mass(1, 2, span_t, chord_t, rho)
            fin = fin + plate_added_mass(2, 0, chord_f, span_f, rho)
        self._link_inertia = np.array([
            transfer_inertia(peduncle, peduncle_cm),
            transfer_inertia(caudal, caudal_centre),
            transfer_inertia(fin, fin_centre),
            transfer_inertia(fin, fin_centre),
        ])
        self._link_mass = np.array([m_p, m_t, m_f, m_f])
        centres = np.array([peduncle_cm, caudal_centre, fin_centre, fin_centre])
        self._link_cm = centres
        # Gravity wrench on a link, link frame: m g (c x Gamma_i, Gamma_i) = W_g @ Gamma_i.
        weight = np.concatenate([hat(centres), np.broadcast_to(np.eye(3), (4, 3, 3))], axis=1)
        self._gravity_map = (self._link_mass * v.gravity)[:, None, None] * weight
        if not self.forces.gravity:
            self._gravity_map = np.zeros_like(self._gravity_map)
        # Caudal link origin at zero angles is peduncle joint + (-length, 0, 0).
        origins0 = self._origin_const.copy()
        origins0[1, 0] -= length
        system_moment = (self._link_mass[:, None] * (origins0 + centres)).sum(axis=0)
        self._cg_zero = system_moment / v.total_mass   # base frame, body CM at the origin

    def _build_foils(self, v: Vehicle, rho: float) -> None:
        # Foils on links 1 (caudal), 2 (right fin), 3 (left fin). Chord +x (leading edge).
        kappa = v.foil_velocity_chord_fraction
        chord_t, chord_f, shaft = v.caudal_chord, v.fin_chord, v.fin_shaft_chord_fraction
        chord_dir = np.array([1.0, 0.0, 0.0])
        normals = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
        velocity_points = np.array([[-kappa * chord_t, 0, 0], [(shaft - kappa) * chord_f, 0, 0],
                                    [(shaft - kappa) * chord_f, 0, 0]])
        lift_points = np.array([[-0.25 * chord_t, 0, 0], [(shaft - 0.25) * chord_f, 0, 0],
                                [(shaft - 0.25) * chord_f, 0, 0]])
        point_map = np.concatenate([-hat(velocity_points),
                                    np.broadcast_to(np.eye(3), (3, 3, 3))], axis=2)  # (3,3,6)
        directions = np.stack([np.broadcast_to(chord_dir, (3, 3)), normals], axis=1)  # (3,2,3)
        self._foil_projection = directions @ point_map                             # (3,2,6)
        self._foil_wrench = np.concatenate([cross(lift_points[:, None, :], directions),
                                            directions], axis=2)                     # (3,2,6)
        area = np.array([chord_t * v.caudal_span, chord_f * v.fin_span, chord_f * v.fin_span])
        self._foil_half_rho_area = 0.5 * rho * area
        lift_on = 1.0 if self.forces.lift else 0.0
        drag_on = 1.0 if self.forces.drag else 0.0
        self._foil_lift_slope = lift_on * np.array([v.caudal_lift_slope, v.fin_lift_slope,
                                                    v.fin_lift_slope])
        alpha_limit = np.array([v.caudal_alpha_limit, v.fin_alpha_limit, v.fin_alpha_limit])
        self._foil_inv_limit_sq = 1.0 / alpha_limit**2
        self._reversible_lift = v.foil_lift == "reversible"
        self._reverse_blend = 0.01
        broadside = v.fin_drag_broadside if v.angle_of_attack_drag else 0.0
        # The caudal fin works in the body's wake: no drag (sec 3.4).
        self._foil_cd0 = drag_on * np.array([0.0, v.fin_drag_zero, v.fin_drag_zero])
        self._foil_cd90 = drag_on * np.array([0.0, broadside, broadside])
        self._foil_lift_gain = self._foil_half_rho_area * self._foil_lift_slope
        self._foil_drag0 = self._foil_half_rho_area * self._foil_cd0
        self._foil_drag90 = self._foil_half_rho_area * self._foil_cd90

    def _build_body(self, v: Vehicle, rho: float) -> None:
        forces = self.forces
        self._body_inertia = _body_inertia(v.body_mass, v.semi_axes, rho, forces.added_mass)
        self._semi_axes_sq = np.asarray(v.semi_axes) ** 2
        self._largest_semi_axis = max(v.semi_axes)
        a = v.semi_axes
        areas = np.pi * np.array([a[1] * a[2], a[0] * a[2], a[0] * a[1]])
        drag_on = 1.0 if forces.drag else 0.0
        self._body_drag = drag_on * 0.5 * rho * np.asarray(v.drag_coefficients) * areas
        damping_on = drag_on if v.rotational_damping else 0.0
        self._rot_quadratic = damping_on * np.asarray(v.rotational_damping_quadratic)
        self._rot_linear = damping_on * np.asarray(v.rotational_damping_linear)
        self._body_weight = v.body_mass * v.gravity if forces.gravity else 0.0
        self._buoyancy = ((1.0 + v.buoyancy_excess) * v.total_mass * v.gravity
                          if forces.buoyancy else 0.0)
        # Trim (sec 2): centre of buoyancy h_b straight above the system CG at zero shape.
        self._buoyancy_point = self._cg_zero + np.array([0.0, 0.0, v.buoyancy_center_height])
        self._paper_torque = v.buoyancy_torque == "paper_printed"
        if self._paper_torque:
            # Buoyancy through the CG plus the printed couple -1/2 m gamma Gamma x r_b.
            self._buoyancy_point = self._cg_zero.copy()
        self._printed_lever = np.array([0.0, 0.0, v.buoyancy_center_height])
        self._printed_gain = 0.5 * v.total_mass * v.gravity
        self._surface = v.surface_boundary
        self._finish_body_constants()

    def _finish_body_constants(self) -> None:
        """Six-vector damping coefficients and the constant lever matrices."""
        self._damping_linear = np.concatenate([self._rot_linear, np.zeros(3)])
        self._damping_quadratic = np.concatenate([self._rot_quadratic, self._body_drag])
        self._buoyancy_point_hat_t = hat(self._buoyancy_point).T
        self._printed_lever_hat_t = hat(self._printed_lever).T

    # ------------------------------------------------------------------ kinematics
    def _reference_adjoints(self, r):
        """Ad_{g_bi^-1} of the moving links built from R_i and o_i, (B, 4, 6, 6)."""
        batch = r.shape[0]
        angles = r @ self._angle_map
        cos, sin = np.cos(angles), np.sin(angles)
        rot_t = (np.eye(3) - sin[:, :4, None, None] * self._axis_hat
                 + (1.0 - cos[:, :4, None, None]) * self._axis_hat_sq)     # R_i^T
        origins = np.repeat(self._origin_const[None], batch, axis=0)
        origins[:, 1, 0] -= self._peduncle_length * cos[:, 0]
        origins[:, 1, 1] -= self._peduncle_length * sin[:, 0]
        origin_hat = (origins @ HAT_MAP).reshape(batch, 4, 3, 3)
        adjoint = np.zeros((batch, 4, 6, 6))
        adjoint[:, :, :3, :3] = rot_t
        adjoint[:, :, 3:, 3:] = rot_t
        adjoint[:, :, 3:, :3] = -rot_t @ origin_hat
        return adjoint

    def _reference_jacobians(self, r):
        """J_i(r) with eta_i = J_i r_dot, the moving links' shape twists, (B, 4, 6, 4)."""
        jacobian = np.repeat(self._jacobian_axes[None], r.shape[0], axis=0)
        # The caudal origin moves with the peduncle: -l1 r0_dot (sin r1, cos r1, 0) in the
        # caudal frame.
        jacobian[:, 1, 3, 0] = -self._peduncle_length * np.sin(r[:, 1])
        jacobian[:, 1, 4, 0] = -self._peduncle_length * np.cos(r[:, 1])
        return jacobian

    def _reference_shape_terms(self, r):
        """Shape-only terms from the links' adjoints, (B, 174): the columns of _locked.

        Locked inertia of the moving links sum_i Ad_i^T M_i Ad_i (36), their weight wrench
        per unit gravity direction sum_i Ad_i^T G_i R_i^T (18), the momentum and foil
        velocities per unit joint rate sum_i (M_i Ad_i)^T J_i and P_f J_f (12 x 4), and the
        foil maps P_f Ad_f and W_f Ad_f (36 each); M_i a link's 6x6 inertia, G_i its gravity
        map, P_f the projection of a link twist on the foil's (chord, normal) velocity, W_f^T
        the map of its (chord, normal) force to the link wrench. Foil f rides on link f + 1.
        """
        adjoint = self._reference_adjoints(r)
        jacobian = self._reference_jacobians(r)
        weighted = self._link_inertia @ adjoint
        locked = np.einsum("blji,bljk->bik", adjoint, weighted)
        gravity = np.einsum("blji,bljk->bik", adjoint, self._gravity_map @ adjoint[..., :3, :3])
        momentum = np.einsum("blji,bljk->bik", weighted, jacobian)
        foil_rates = self._foil_projection @ jacobian[:, 1:]
        foil_in = self._foil_projection @ adjoint[:, 1:]
        foil_out = self._foil_wrench @ adjoint[:, 1:]
        parts = {"locked": locked, "gravity": gravity,
                 "rate_maps": np.concatenate([momentum, foil_rates.reshape(-1, 6, 4)], axis=1),
                 "foil_in": foil_in, "foil_out": foil_out}
        return np.concatenate([parts[name].reshape(r.shape[0], -1) for name in _SHAPE_COLUMNS],
                              axis=1)

    def _harmonics(self, r, xp=np):
        """Evaluate the 33 harmonics the shape terms are made of, (B, 33), in one cosine call.

        Ad_i is bilinear in (1, cos th_c, sin th_c) and (1, cos th_i, sin th_i), th_i the
        link's absolute angle and th_c the peduncle angle carrying the caudal origin, and
        every shape-only term of the body rates is at most quadratic in Ad_i and J_i. So they
        are trigonometric polynomials: for the caudal link, cos and sin of m th_i + n th_c
        with |m|, |n| <= 2 (the peduncle, th_i = th_c, is among them); for each pectoral fin,
        of th_i and 2 th_i. A sine is the cosine a quarter turn on.
        """
        return xp.cos(r @ self._harmonic_weights + self._harmonic_phases)

    def _fit_shape_basis(self):
        """Exact linear map from :meth:`_harmonics` to :meth:`_reference_shape_terms`.

        Least squares on samples of the angles; the fit is exact (to rounding), which is
        checked, so _locked evaluates every shape term with one cosine call and one matrix
        product instead of products of the links' 6x6 matrices.
        """
        caudal = self._angle_map[:, 1]                   # th_i = r0 + r1
        peduncle = self._angle_map[:, 0]                 # th_c = r0
        frequencies = [(m, n) for m in range(3) for n in range(-2, 3)
                       if m > 0 or n > 0]                # half-plane of (m, n) != 0
        weights = [np.zeros(4)] + [m * caudal + n * peduncle for m, n in frequencies]
        for joint in (2, 3):
            weights += [order * np.eye(4)[joint] for order in (1, 2)]
        weights = np.array(weights)
        sines = weights[1:]
        self._harmonic_weights = np.concatenate([weights, sines]).T         # (4, 33)
        self._harmonic_phases = np.concatenate([np.zeros(len(weights)),
                                                np.full(len(sines), -np.pi / 2.0)])
        samples = np.random.default_rng(0).uniform(-np.pi, np.pi, (256, 4))
        harmonics = self._harmonics(samples)
        reference = self._reference_shape_terms(samples)
        basis = np.linalg.lstsq(harmonics, reference, rcond=None)[0]
        basis[np.abs(basis) < 1e-14 * np.abs(basis).max()] = 0.0
        residual = np.abs(harmonics @ basis - reference).max() / np.abs(reference).max()
        if residual > 1e-13:
            raise RuntimeError(f"shape basis fit failed (relative residual {residual:.1e})")
        self._shape_basis = basis

    def _locked(self, flat, xp=np):
        """Locked inertia I(r), h and the other shape maps of flat states.

        Returns
        -------
        locked : array, shape (B, 6, 6)
        shape_momentum : array, shape (B, 6)
            h = sum Ad_i^T M_i eta_i, the momentum of the shape motion at zero body twist.
        gravity : array, shape (B, 6, 3)
            sum_i Ad_i^T G_i R_i^T: the links' weight wrench on the base per unit gravity
            direction Gamma (base frame).
        foil_in : array, shape (B, 6, 6)
            Foil (chord, normal) velocities per unit body twist, rows (foil, component).
        foil_offset : array, shape (B, 6)
            The same velocities due to the shape motion alone.
        foil_out : array, shape (B, 6, 6)
            Base wrench per unit foil (chord, normal) force, rows (foil, component).
        """
        terms = self._harmonics(flat[:, _R], xp) @ self._shape_basis        # (B, 174)

        def part(name, *shape):
            return terms[:, _SHAPE_COLUMNS[name]].reshape(-1, *shape)

        rate_terms = xp.einsum("bij,bj->bi", part("rate_maps", 12, 4), flat[:, _RD])
        return (self._body_inertia + part("locked", 6, 6), rate_terms[:, :6],
                part("gravity", 6, 3), part("foil_in", 6, 6), rate_terms[:, 6:],
                part("foil_out", 6, 6))

    def _shape_terms(self, shape, xp=np):
        """Everything that depends on the shape (r, r_dot) only, as :class:`_ShapeTerms`.

        The planar model's inverse is that of the (Omega_3, V_1, V_2) block, zero elsewhere.
        """
        # The shape columns sit where _locked reads them in a full state.
        flat = xp.concatenate([xp.zeros((shape.shape[0], _SHAPE.start)), shape], axis=1)
        locked, *maps = self._locked(flat, xp)
        if self.planar:
            plane = self._plane
            inverse = xp.zeros_like(locked)
            inverse = _put(xp, inverse, (slice(None), plane[:, None], plane[None, :]),
                           _spd_inverse(locked[:, plane[:, None], plane[None, :]], xp))
        else:
            inverse = _spd_inverse(locked, xp)
        return _ShapeTerms(inverse, *maps)

    def _solve_twist(self, locked, rhs):
        if self.planar:
            plane = self._plane
            twist = np.zeros_like(rhs)
            block = locked[:, plane[:, None], plane[None, :]]
            twist[:, plane] = np.linalg.solve(block, rhs[:, plane, None])[:, :, 0]
            return twist
        return np.linalg.solve(locked, rhs[:, :, None])[:, :, 0]

    def _twist(self, flat):
        locked, shape_momentum = self._locked(flat)[:2]
        return self._solve_twist(locked, flat[:, _MOM] - shape_momentum)

    def _momentum_from_twist(self, state, twist):
        flat = state[None, :]
        locked, shape_momentum = self._locked(flat)[:2]
        momentum = locked[0] @ twist + shape_momentum[0]
        if self.planar:
            momentum[[0, 1, 5]] = 0.0
        return momentum

    # ------------------------------------------------------------------ geometry API
    @property
    def link_inertias(self) -> np.ndarray:
        """Generalised inertias (5, 6, 6): body about its centre, moving links about joints."""
        return np.concatenate([self._body_inertia[None], self._link_inertia])

    def link_poses(self, state) -> np.ndarray:
        """World poses g_i = g g_bi(r) of the 5 links as 4x4 matrices, shape (..., 5, 4, 4)."""
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        batch = flat.shape[0]
        rot_t = self._reference_adjoints(flat[:, _R])[:, :, :3, :3]
        origins = np.repeat(self._origin_const[None], batch, axis=0)
        angles = flat[:, _R] @ self._angle_map
        origins[:, 1, 0] -= self._peduncle_length * np.cos(angles[:, 0])
        origins[:, 1, 1] -= self._peduncle_length * np.sin(angles[:, 0])
        local = np.zeros((batch, 5, 4, 4))
        local[:, :, 3, 3] = 1.0
        local[:, 0, :3, :3] = np.eye(3)
        local[:, 1:, :3, :3] = rot_t.transpose(0, 1, 3, 2)
        local[:, 1:, :3, 3] = origins
        world = np.zeros((batch, 4, 4))
        world[:, :3, :3] = _rotation(flat[:, _QUAT])
        world[:, :3, 3] = flat[:, _POS]
        world[:, 3, 3] = 1.0
        return (world[:, None] @ local).reshape(lead + (5, 4, 4))

    # ------------------------------------------------------------------ forces
    def _foil_forces(self, velocities, foils=slice(0, 3), xp=np):
        """Lift plus drag of foils in their (chord, normal) axes, (B, F, 2) -> (B, F, 2).

        ``velocities`` are v = (v_c, v_n), the foil points' velocities relative to the water
        in the chord plane (chord c toward the leading edge, normal n), for the foils
        ``foils`` of (caudal, right fin, left fin). Lift, paper sec 3.3, printed vector form
        L = 1/2 rho A C_l (v x r_le) x v = 1/2 rho A C_l v_n (v_n c - v_c n): magnitude
        C_l |v|^2 sin(angle(v, c)) with sin a ~ a, the lift coefficient limited to
        C_l(alpha_limit). Drag D = -1/2 rho A C_d(alpha) |v| v. Forces in N.
        """
        chordwise, normal = velocities[..., 0], velocities[..., 1]
        speed_sq = chordwise * chordwise + normal * normal + _EPS_SPEED2
        sin_sq = normal * normal / speed_sq
        # Smooth cap of slope * sin(a) at slope * alpha_limit, written in sin^2 a:
        # (1 + u^4)^(-1/8) with u = sin^2 a / a_max^2, by squarings and square roots (a
        # general power costs an exponential and a logarithm).
        ratio = sin_sq * self._foil_inv_limit_sq[foils]
        ratio_sq = ratio * ratio
        limit = 1.0 / xp.sqrt(xp.sqrt(xp.sqrt(1.0 + ratio_sq * ratio_sq)))
        lift = self._foil_lift_gain[foils] * limit * normal
        if self._reversible_lift:
            # Odd under flow reversal: the lift never pulls toward the trailing edge of a
            # symmetric foil meeting the flow from behind (see DYNAMICS.md).
            lift = lift * chordwise / xp.sqrt(chordwise * chordwise + self._reverse_blend
                                              * speed_sq)
        drag = (self._foil_drag0[foils] + self._foil_drag90[foils] * sin_sq) * xp.sqrt(speed_sq)
        # Lift along (v_n, -v_c) in (chord, normal) components, drag along -(v_c, v_n).
        return xp.stack([lift * normal - drag * chordwise, -lift * chordwise - drag * normal],
                        axis=-1)

    def _body_wrench(self, flat, twist, gravity_dir, xp=np):
        """Drag, damping, weight and buoyancy on the body link, base frame, (B, 6)."""
        wrench = -(self._damping_linear + self._damping_quadratic * xp.abs(twist)) * twist
        buoyancy = self._buoyancy
        if self._surface and buoyancy:
            # Below one largest semi-axis the fraction is exactly 1: numpy skips the geometry
            # (a traced JAX state has no value to test; the clipped formula gives 1 there).
            if xp is not np or not (flat[:, 2] < -self._largest_semi_axis).all():
                fraction = _submerged_fraction(flat[:, 2], gravity_dir, self._semi_axes_sq, xp)
                buoyancy = buoyancy * fraction
        # Weight down, buoyancy up (-Gamma) at r_b: torque r_b x (-B Gamma).
        linear, angular = (slice(None), slice(3, None)), (slice(None), slice(0, 3))
        wrench = _add(xp, wrench, linear, (self._body_weight - buoyancy) * gravity_dir)
        wrench = _sub(xp, wrench, angular, buoyancy * (gravity_dir @ self._buoyancy_point_hat_t))
        if self._paper_torque and self._buoyancy:
            # Printed couple -1/2 m g Gamma x r_b = +1/2 m g r_b x Gamma.
            scale = self._printed_gain * (buoyancy / self._buoyancy)
            wrench = _add(xp, wrench, angular, scale * (gravity_dir @ self._printed_lever_hat_t))
        return wrench

    def _body_rates(self, flat, thrust, terms=None, xp=np):
        """d/dt of (x, q, p), (B, 13), for the shape r, r_dot held in ``flat``.

        ``terms`` are the shape-only quantities of :meth:`_shape_terms` when the caller
        already has them for this shape.
        """
        if terms is None:
            terms = self._shape_terms(flat[:, _SHAPE], xp)
        momentum = flat[:, _MOM]
        twist = xp.einsum("bij,bj->bi", terms.inverse, momentum - terms.shape_momentum)
        rotation = _rotation(flat[:, _QUAT])
        gravity_dir = -rotation[:, 2, :]               # Gamma = R^T (0, 0, -1)

        foil_velocities = xp.einsum("bij,bj->bi", terms.foil_in, twist) + terms.foil_offset
        foil_forces = self._foil_forces(foil_velocities.reshape(-1, 3, 2), xp=xp)
        external = (xp.einsum("bi,bij->bj", foil_forces.reshape(-1, 6), terms.foil_out)
                    + xp.einsum("bij,bj->bi", terms.gravity, gravity_dir)
                    + self._body_wrench(flat, twist, gravity_dir, xp))

        derivative = xp.empty((flat.shape[0], 13))
        omega, velocity = twist[:, :3], twist[:, 3:]
        coadjoint = xp.einsum("bij,bj->bi", (twist @ COADJOINT).reshape(-1, 6, 6), momentum)
        mom_rate = coadjoint + external
        if self.planar:
            mom_rate = _put(xp, mom_rate, (slice(None), [0, 1, 5]), 0.0)
        derivative = _put(xp, derivative, (slice(None), _MOM), mom_rate)
        derivative = _put(xp, derivative, (slice(None), _POS),
                          xp.einsum("bij,bj->bi", rotation, velocity))
        derivative = _put(xp, derivative, (slice(None), _QUAT),
                          xp.einsum("bij,bj->bi", (flat[:, _QUAT] @ QUAT_RATE).reshape(-1, 4, 3),
                                    omega))
        return derivative


def _rotation(quat):
    outer = quat[:, :, None] * quat[:, None, :]
    return (outer.reshape(-1, 16) @ QUAT_TO_ROTATION).reshape(-1, 3, 3)


def _submerged_fraction(z_centre, gravity_dir, semi_axes_sq, xp=np):
    """Submerged volume fraction of the ellipsoid below the plane z = 0.

    An ellipsoid is an affine sphere, so a plane cut depends only on s = depth / h, with
    h = sqrt(sum a_j^2 Gamma_j^2) the ellipsoid's vertical half-extent; the fraction is the
    sphere's (2 + 3 s - s^3) / 4, C1 at full immersion and at emergence.
    """
    half_height = xp.sqrt((gravity_dir * gravity_dir) @ semi_axes_sq)
    s = xp.minimum(xp.maximum(-z_centre / half_height, -1.0), 1.0)
    return (0.25 * (2.0 + 3.0 * s - s * s * s))[:, None]


class SimplifiedModel(FullModel):
    """Simplified body orientation model (paper sec 3.6).

    One rigid ellipsoid (``simplified`` block of the vehicle: m = 2 kg, h_b = 0.02 m,
    a = (0.15, 0.05, 0.075) m) with its added mass; the tail is replaced by a commanded
    thrust (magnitude N along a body-frame direction, applied at ``thrust_point``); the
    pectoral fins are quasi-static force generators at their (servo) angles: their inertia
    and the shape dynamics of eq. (3) are neglected, their lift and drag use the body
    velocity at the fin. The servo states are still integrated so the fin angles lag the
    commands like the robot's.
    """

    kind = "simplified"

    def __init__(self, vehicle: Vehicle, forces: ForceSwitches):
        super().__init__(vehicle, forces, planar=False)
        v = vehicle
        self._body_inertia = _body_inertia(v.simplified_mass, v.simplified_semi_axes,
                                           v.water_density, forces.added_mass)
        self._body_inverse = np.linalg.inv(self._body_inertia)
        self._semi_axes_sq = np.asarray(v.simplified_semi_axes) ** 2
        self._largest_semi_axis = max(v.simplified_semi_axes)
        a = v.simplified_semi_axes
        areas = np.pi * np.array([a[1] * a[2], a[0] * a[2], a[0] * a[1]])
        drag_on = 1.0 if forces.drag else 0.0
        self._body_drag = drag_on * 0.5 * v.water_density * np.asarray(v.drag_coefficients) * areas
        self._body_weight = v.simplified_mass * v.gravity if forces.gravity else 0.0
        self._buoyancy = ((1.0 + v.buoyancy_excess) * v.simplified_mass * v.gravity
                          if forces.buoyancy else 0.0)
        self._cg_zero = np.zeros(3)
        height = v.simplified_buoyancy_center_height
        self._buoyancy_point = np.zeros(3) if self._paper_torque else np.array([0, 0, height])
        self._printed_lever = np.array([0.0, 0.0, height])
        self._printed_gain = 0.5 * v.simplified_mass * v.gravity
        self._thrust_point = np.asarray(v.thrust_point, dtype=float)
        self._thrust_point_hat_t = hat(self._thrust_point).T
        self._finish_body_constants()
        # The fins' rows of the full model's foil maps (foils 1, 2 of caudal, right, left).
        fin_columns = [np.arange(_SHAPE_COLUMNS[name].start + _FOIL_COLUMNS,
                                 _SHAPE_COLUMNS[name].stop) for name in ("foil_in", "foil_out")]
        self._fin_basis = self._shape_basis[:, np.concatenate(fin_columns)]

    def _locked(self, flat):
        raise NotImplementedError("the simplified model has a constant inertia")

    def _twist(self, flat):
        return flat[:, _MOM] @ self._body_inverse.T

    def _momentum_from_twist(self, state, twist):
        return self._body_inertia @ twist

    def _thrust_vector(self, thrust, lead):
        if thrust is None:
            return None
        magnitude, direction = thrust
        direction = np.broadcast_to(np.asarray(direction, dtype=float), lead + (3,))
        norm = np.sqrt((direction * direction).sum(axis=-1, keepdims=True))
        magnitude = np.broadcast_to(np.asarray(magnitude, dtype=float), lead)[..., None]
        return (magnitude * direction / norm).reshape(-1, 3)

    def _shape_terms(self, shape, xp=np):
        """Fins' velocity and wrench maps, each (B, 2 x 2, 6): all this model needs of r.

        Rows (fin, chord/normal component); the fins' own motion is neglected (sec 3.6).
        """
        maps = self._harmonics(shape[:, :4], xp) @ self._fin_basis
        return maps[:, :24].reshape(-1, 4, 6), maps[:, 24:].reshape(-1, 4, 6)

    def _body_rates(self, flat, thrust, terms=None, xp=np):
        """d/dt of (x, q, p), (B, 13); the fins' angles are read from ``flat``."""
        momentum = flat[:, _MOM]
        twist = momentum @ self._body_inverse.T
        rotation = _rotation(flat[:, _QUAT])
        gravity_dir = -rotation[:, 2, :]
        fin_in, fin_out = self._shape_terms(flat[:, _SHAPE], xp) if terms is None else terms
        fin_velocities = xp.einsum("bij,bj->bi", fin_in, twist).reshape(-1, 2, 2)
        fin_forces = self._foil_forces(fin_velocities, slice(1, 3), xp).reshape(-1, 4)
        external = (xp.einsum("bi,bij->bj", fin_forces, fin_out)
                    + self._body_wrench(flat, twist, gravity_dir, xp))
        if thrust is not None:
            external = _add(xp, external, (slice(None), slice(3, None)), thrust)
            external = _add(xp, external, (slice(None), slice(0, 3)),
                            thrust @ self._thrust_point_hat_t)

        derivative = xp.empty((flat.shape[0], 13))
        omega, velocity = twist[:, :3], twist[:, 3:]
        coadjoint = xp.einsum("bij,bj->bi", (twist @ COADJOINT).reshape(-1, 6, 6), momentum)
        derivative = _put(xp, derivative, (slice(None), _MOM), coadjoint + external)
        derivative = _put(xp, derivative, (slice(None), _POS),
                          xp.einsum("bij,bj->bi", rotation, velocity))
        derivative = _put(xp, derivative, (slice(None), _QUAT),
                          xp.einsum("bij,bj->bi", (flat[:, _QUAT] @ QUAT_RATE).reshape(-1, 4, 3),
                                    omega))
        return derivative

    def link_poses(self, state):
        """Not available: the simplified model has no link inertias."""
        raise NotImplementedError("link poses are defined for the full and planar models")


def make_model(kind: str, vehicle: Vehicle, forces: ForceSwitches | None = None):
    """Build a dynamics model.

    Parameters
    ----------
    kind : {"full", "simplified", "planar"}
    vehicle : Vehicle
        From :func:`fish_sim.core.load_vehicle`.
    forces : ForceSwitches, optional
        Defaults to every force on and the paper's added mass.

    Returns
    -------
    FullModel or SimplifiedModel
    """
    forces = ForceSwitches() if forces is None else forces
    if kind == "full":
        return FullModel(vehicle, forces)
    if kind == "planar":
        return FullModel(vehicle, forces, planar=True)
    if kind == "simplified":
        return SimplifiedModel(vehicle, forces)
    raise ValueError(f"model kind must be 'full', 'simplified' or 'planar', got {kind!r}")
