"""Dynamics models of the fish robot: full (eq. 3), planar and simplified (sec 3.6).

All models share the state vector of :mod:`fish_sim.core.state_layout` (21 floats, any
leading batch shape) and the step of :mod:`fish_sim.core.integrator`. The pieces they are
built from have their own modules: the moving links' kinematics (:mod:`.links`), the foils'
lift and drag (:mod:`.foils`) and the harmonic expansion of the shape-only terms
(:mod:`.shape_basis`). Here: the body (rigid ellipsoid with added mass, drag, weight,
buoyancy), the servo model, the momentum equation of each model and :func:`make_model`.

Joint signs: tail joints turn about the body z axis (positive swings the tail to the
right, -y); fins turn about the body y axis (positive pitches the leading edge down, which
gives downward lift and a nose-down moment when swimming forward).

Array namespace: the right-hand-side building blocks (:meth:`BodyModel.vector_field`,
:meth:`BodyModel.body_rates` and the private helpers they call) take an ``xp`` module,
``numpy`` by default. With ``xp=jax.numpy`` the same code is traceable by JAX (the geometric
analysis of ``fish_sim.analysis`` differentiates it exactly); the numpy path is unchanged
(in-place updates for numpy, ``.at[]`` updates for JAX, see :mod:`fish_sim.core.array_ops`).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fish_graph.joints import NUM_JOINTS
from fish_graph.rotations import quaternion_from_rpy, rpy_from_quaternion

from .added_mass import ellipsoid_added_mass_lamb, ellipsoid_added_mass_paper
from .array_ops import add_at, set_at, spd_inverse, subtract_at
from .foils import Foils
from .integrator import PrescribedShapeIntegrator
from .joint_torque import JointTorque
from .lie import COADJOINT, QUAT_RATE, cross, hat, rotation_from_quaternion
from .lighthill import TrailingEdge
from .links import Links
from .shape_basis import FOIL_COLUMNS, SHAPE_COLUMNS, TRAILING_EDGE_COLUMNS, ShapeBasis
from .state_layout import (
    BODY,
    JOINT_ANGLES,
    JOINT_RATES,
    MOMENTUM,
    POSITION,
    QUATERNION,
    SHAPE,
    STATE_SIZE,
)
from .vehicle import Vehicle

__all__ = [
    "BodyModel",
    "ForceSwitches",
    "FullModel",
    "PlanarModel",
    "SimplifiedModel",
    "make_model",
]


class _ShapeTerms(NamedTuple):
    """The shape-only quantities of the full model's body rates (see ``FullModel._locked``)."""

    inverse: Any  # (B, 6, 6) I(r)^-1
    shape_momentum: Any  # (B, 6) h
    gravity: Any  # (B, 6, 3) links' weight wrench per unit Gamma
    foil_in: Any  # (B, 6, 6) foil velocities per unit body twist
    foil_offset: Any  # (B, 6) foil velocities of the shape motion
    foil_out: Any  # (B, 6, 6) base wrench per unit foil force
    trailing_edge: Any  # Lighthill caudal model: the edge's maps (TrailingEdge), else None


@dataclass(frozen=True)
class ForceSwitches:
    """Which external forces act, and which body added mass is used.

    Attributes
    ----------
    lift : bool
        Quasi-static lift on the pectoral fins and the caudal fin (sec 3.3); with the
        vehicle's ``caudal_model: lighthill`` the caudal fin's trailing-edge force instead of
        its lift.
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

    def __post_init__(self) -> None:
        """Reject an unknown added-mass option."""
        if self.added_mass not in ("paper", "lamb", "none"):
            raise ValueError(
                f"added_mass must be 'paper', 'lamb' or 'none', got {self.added_mass!r}"
            )

    @classmethod
    def none(cls, added_mass: str = "paper") -> ForceSwitches:
        """Switches with every external force off (pure Kirchhoff / geometric-phase motion)."""
        return cls(lift=False, drag=False, buoyancy=False, gravity=False, added_mass=added_mass)


def _body_inertia(
    mass: float, semi_axes: ArrayLike, density: float, added_mass: str
) -> np.ndarray:
    """Rigid ellipsoid inertia plus the selected added mass, 6x6 about the centre."""
    a2 = np.asarray(semi_axes, dtype=float) ** 2
    rigid: NDArray[np.float64] = np.diag(
        [
            mass / 5.0 * (a2[1] + a2[2]),
            mass / 5.0 * (a2[0] + a2[2]),
            mass / 5.0 * (a2[0] + a2[1]),
            mass,
            mass,
            mass,
        ]
    )
    if added_mass == "paper":
        return rigid + ellipsoid_added_mass_paper(semi_axes, density)
    if added_mass == "lamb":
        return rigid + ellipsoid_added_mass_lamb(semi_axes, density)
    return rigid


def _submerged_fraction(z_centre: Any, gravity_dir: Any, semi_axes_sq: Any, xp: Any = np) -> Any:
    """Submerged volume fraction of the ellipsoid below the plane z = 0.

    An ellipsoid is an affine sphere, so a plane cut depends only on s = depth / h, with
    h = sqrt(sum a_j^2 Gamma_j^2) the ellipsoid's vertical half-extent; the fraction is the
    sphere's (2 + 3 s - s^3) / 4, C1 at full immersion and at emergence.
    """
    half_height = xp.sqrt((gravity_dir * gravity_dir) @ semi_axes_sq)
    s = xp.minimum(xp.maximum(-z_centre / half_height, -1.0), 1.0)
    return (0.25 * (2.0 + 3.0 * s - s * s * s))[:, None]


class BodyModel(PrescribedShapeIntegrator):
    """What every model shares: the body ellipsoid, the servos, the foils and the state API.

    A body ellipsoid (rigid inertia plus added mass, drag, rotational damping, weight,
    buoyancy with the surface boundary) carries the four servo joints; the foils' velocity
    and wrench maps come from the links' kinematics through the harmonic shape basis.
    Subclasses say how the momentum p turns into the body twist (:meth:`_twist`,
    :meth:`_momentum_from_twist`) and assemble the body rates from the shape terms.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`fish_sim.core.load_vehicle`.
    forces : ForceSwitches
        The external forces that act.
    """

    kind = ""

    def __init__(self, vehicle: Vehicle, forces: ForceSwitches):
        self.vehicle = vehicle
        self.forces = forces
        self.default_dt = float(vehicle.default_dt)
        self._g = vehicle.gravity
        tail, fin = vehicle.tail_servo, vehicle.fin_servo
        self._servo_rate = np.array([tail.rate_limit] * 2 + [fin.rate_limit] * 2)
        self._servo_tau = np.array([tail.time_constant] * 2 + [fin.time_constant] * 2)
        self._servo_tau_motor = np.array(
            [tail.motor_time_constant] * 2 + [fin.motor_time_constant] * 2
        )
        self._servo_travel = np.array([tail.travel] * 2 + [fin.travel] * 2)
        self._stall_torque = np.array([tail.stall_torque] * 2 + [fin.stall_torque] * 2)
        self._no_load_speed = np.array([tail.no_load_speed] * 2 + [fin.no_load_speed] * 2)
        self._foils = Foils(vehicle, lift=forces.lift, drag=forces.drag)
        self._trailing_edge = (
            TrailingEdge(vehicle) if vehicle.caudal_model == "lighthill" and forces.lift else None
        )
        self._shape_basis = ShapeBasis(
            Links(vehicle, gravity=forces.gravity), self._foils, self._trailing_edge
        )

    def _build_body(
        self,
        mass: float,
        semi_axes: tuple[float, float, float],
        displaced_mass: float,
        centre_of_gravity: np.ndarray,
        buoyancy_center_height: float,
    ) -> None:
        """Constants of the body ellipsoid and of the potential forces on the vehicle.

        Parameters
        ----------
        mass : float
            Body ellipsoid's mass, kg (its weight acts at the base origin).
        semi_axes : array_like, shape (3,)
            Ellipsoid semi-axes along base x, y, z, m.
        displaced_mass : float
            Mass of the whole vehicle, kg: neutral buoyancy displaces that much water (times
            1 + ``buoyancy_excess``).
        centre_of_gravity : array_like, shape (3,)
            Vehicle's centre of mass at zero shape, base frame, m.
        buoyancy_center_height : float
            h_b, m: the centre of buoyancy sits that far straight above the centre of
            gravity (trim, paper sec 2).
        """
        v, forces, rho = self.vehicle, self.forces, self.vehicle.water_density
        self._body_inertia = _body_inertia(mass, semi_axes, rho, forces.added_mass)
        self._semi_axes_sq = np.asarray(semi_axes) ** 2
        self._largest_semi_axis = max(semi_axes)
        a = semi_axes
        areas = np.pi * np.array([a[1] * a[2], a[0] * a[2], a[0] * a[1]])
        drag_on = 1.0 if forces.drag else 0.0
        body_drag = drag_on * 0.5 * rho * np.asarray(v.drag_coefficients) * areas
        damping_on = drag_on if v.rotational_damping else 0.0
        rot_quadratic = damping_on * np.asarray(v.rotational_damping_quadratic)
        rot_linear = damping_on * np.asarray(v.rotational_damping_linear)
        self._damping_linear = np.concatenate([rot_linear, np.zeros(3)])
        self._damping_quadratic = np.concatenate([rot_quadratic, body_drag])
        self._body_weight = mass * v.gravity if forces.gravity else 0.0
        self._buoyancy = (
            (1.0 + v.buoyancy_excess) * displaced_mass * v.gravity if forces.buoyancy else 0.0
        )
        self._surface = v.surface_boundary
        # Trim (sec 2): centre of buoyancy h_b straight above the vehicle's CG at zero shape.
        lever = np.array([0.0, 0.0, buoyancy_center_height])
        self._paper_torque = v.buoyancy_torque == "paper_printed"
        if self._paper_torque:
            # Buoyancy through the CG plus the printed couple -1/2 m gamma Gamma x r_b.
            buoyancy_point = np.array(centre_of_gravity, dtype=float)
        else:
            buoyancy_point = centre_of_gravity + lever
        self._printed_gain = 0.5 * displaced_mass * v.gravity
        self._buoyancy_point_hat_t = hat(buoyancy_point).T
        self._printed_lever_hat_t = hat(lever).T

    # ----------------------------------------------------------------- construction
    def initial_state(
        self,
        position: ArrayLike = (0.0, 0.0, -1.0),
        rpy: ArrayLike = (0.0, 0.0, 0.0),
        velocity: ArrayLike = (0.0, 0.0, 0.0),
        angular_velocity: ArrayLike = (0.0, 0.0, 0.0),
        joints: ArrayLike = (0.0, 0.0, 0.0, 0.0),
    ) -> np.ndarray:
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
        state[POSITION] = position
        state[QUATERNION] = quaternion_from_rpy(np.asarray(rpy, dtype=float))
        state[JOINT_ANGLES] = joints
        twist = np.concatenate([np.asarray(angular_velocity, float), np.asarray(velocity, float)])
        state[MOMENTUM] = self._momentum_from_twist(state, twist)
        return state

    # ----------------------------------------------------------------- accessors
    @staticmethod
    def position(state: ArrayLike) -> np.ndarray:
        """Body-ellipsoid centre, world ENU, m, shape (..., 3)."""
        return np.asarray(state)[..., POSITION]

    @staticmethod
    def quaternion(state: ArrayLike) -> np.ndarray:
        """Orientation quaternion (x, y, z, w), world <- body, shape (..., 4)."""
        return np.asarray(state)[..., QUATERNION]

    @classmethod
    def rpy(cls, state: ArrayLike) -> np.ndarray:
        """Roll, pitch, yaw (ZYX, roll and yaw in (-pi, pi]), rad, shape (..., 3)."""
        return rpy_from_quaternion(cls.quaternion(state))

    @staticmethod
    def joint_angles(state: ArrayLike) -> np.ndarray:
        """Actual servo angles, rad, shape (..., 4)."""
        return np.asarray(state)[..., JOINT_ANGLES]

    @staticmethod
    def joint_rates(state: ArrayLike) -> np.ndarray:
        """Actual servo rates, rad/s, shape (..., 4)."""
        return np.asarray(state)[..., JOINT_RATES]

    def body_velocity(self, state: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Body twist in base_link: (V m/s, Omega rad/s), each shape (..., 3)."""
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        twist = self._twist(state.reshape(-1, STATE_SIZE)).reshape(lead + (6,))
        return twist[..., 3:], twist[..., :3]

    # ----------------------------------------------------------------- momentum and twist
    @abstractmethod
    def _twist(self, flat: np.ndarray) -> np.ndarray:
        """Body twist xi = (Omega, V), (B, 6), of flat states (B, 21) (numpy)."""

    @abstractmethod
    def _momentum_from_twist(self, state: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """Momentum p, (6,), of one state (21,) moving with body twist ``twist`` (6,)."""

    # ----------------------------------------------------------------- dynamics
    def _servo_acceleration(self, angles: Any, rates: Any, command: Any, xp: Any = np) -> Any:
        """Servo model: velocity demand saturating at the rate limit, motor velocity lag."""
        target = xp.minimum(xp.maximum(command, -self._servo_travel), self._servo_travel)
        demand = self._servo_rate * xp.tanh(
            (target - angles) / (self._servo_tau * self._servo_rate)
        )
        return (demand - rates) / self._servo_tau_motor

    def _available_torque(self, torque: Any, rates: Any, xp: Any = np) -> Any:
        """Torque the servo motors can give in the direction of ``torque``, N m, (B, 4).

        Linear DC-motor envelope at full voltage of either sign (armature current
        (+/-V - k_e w) / R): stall_torque (1 - w / w0) driving (torque and joint rate of one
        sign), stall_torque (1 + |w| / w0) braking (the load drives the motor; reverse voltage
        adds to the back EMF, no current limit modelled). Held above 1e-3 stall torque when
        the joint runs faster than the no-load speed w0 (the motor then cannot drive).
        """
        direction = xp.where(torque < 0.0, -1.0, 1.0)
        fraction = 1.0 - direction * rates / self._no_load_speed
        return self._stall_torque * xp.maximum(fraction, 1e-3)

    def _delivered_torque(self, needed: Any, rates: Any, xp: Any = np) -> Any:
        """Torque the servos deliver when their motion needs ``needed``, and how saturated.

        ``needed`` capped smoothly at the envelope (:meth:`_available_torque`):
        delivered = needed (1 + x^8)^(-1/8), x = needed / available (1 to 1e-16 below 1e-2
        of the envelope, so a huge stall torque returns ``needed`` exactly; 0.92 at the
        envelope), a smooth right-hand side for RK4. The saturation
        1 - d delivered / d needed = 1 - (1 + x^8)^(-9/8) is 0 inside the envelope, 1 deep
        beyond it (0.54 at it).

        Returns
        -------
        delivered, saturation : arrays, shape (B, 4)
            N m and dimensionless.
        """
        ratio = needed / self._available_torque(needed, rates, xp)
        ratio_sq = ratio * ratio
        ratio_4 = ratio_sq * ratio_sq
        growth = 1.0 + ratio_4 * ratio_4
        cap = 1.0 / xp.sqrt(xp.sqrt(xp.sqrt(growth)))
        return needed * cap, 1.0 - cap / growth

    def at_envelope(self, torque: ArrayLike, rates: ArrayLike) -> np.ndarray:
        """Whether servos applying ``torque`` (N m) at ``rates`` (rad/s) are at their envelope.

        Without the torque limit the torque is the one the motion needs: at the envelope
        where it exceeds :meth:`_available_torque`. With it, the delivered torque is capped,
        so a servo is at the envelope where the demanded torque exceeds the envelope, that
        is where the delivered torque exceeds 2^(-1/8) = 0.917 of it (the cap at x = 1).
        Arrays of shape (..., 4); returns bool, same shape.
        """
        torque = np.asarray(torque, dtype=float)
        threshold = 2.0**-0.125 if self.coupled_servos else 1.0
        limited: np.ndarray = np.abs(torque) > threshold * self._available_torque(
            torque, np.asarray(rates)
        )
        return limited

    def _servo_rates(self, shape: Any, command: Any, xp: Any = np) -> Any:
        """d(r, r_dot)/dt of the servos, (B, 8): they do not feel the body (stiff servos)."""
        rates = xp.empty_like(shape)
        rates = set_at(xp, rates, (slice(None), slice(0, NUM_JOINTS)), shape[:, NUM_JOINTS:])
        rates = set_at(
            xp,
            rates,
            (slice(None), slice(NUM_JOINTS, None)),
            self._servo_acceleration(shape[:, :NUM_JOINTS], shape[:, NUM_JOINTS:], command, xp),
        )
        return rates

    def _thrust_vector(self, thrust: Any, lead: tuple[int, ...]) -> np.ndarray | None:
        """Thrust force vectors; only the simplified model takes a thrust input."""
        if thrust is None:
            return None
        raise ValueError(f"the {self.kind} model takes no thrust input (simplified only)")

    def derivative(
        self, state: ArrayLike, t: float, joint_command: ArrayLike, thrust: Any = None
    ) -> np.ndarray:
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
        command = np.broadcast_to(np.asarray(joint_command, float), lead + (NUM_JOINTS,)).reshape(
            -1, NUM_JOINTS
        )
        force = self._thrust_vector(thrust, lead)
        rate: np.ndarray = self._rhs(flat, command, force).reshape(lead + (STATE_SIZE,))
        return rate

    def _rhs(self, flat: Any, command: Any, thrust: Any, xp: Any = np) -> Any:
        """Full state derivative (B, 21): body rates and servo rates."""
        if self.coupled_servos:
            return self._coupled_rates(flat, command, self.shape_terms(flat[:, SHAPE], xp), xp)
        derivative = xp.empty_like(flat)
        derivative = set_at(
            xp, derivative, (slice(None), BODY), self._body_rates(flat, thrust, xp=xp)
        )
        derivative = set_at(
            xp, derivative, (slice(None), SHAPE), self._servo_rates(flat[:, SHAPE], command, xp)
        )
        return derivative

    def vector_field(
        self, flat: Any, joint_command: Any, thrust_force: Any = None, xp: Any = np
    ) -> Any:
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

    def body_rates(self, flat: Any, thrust_force: Any = None, xp: Any = np) -> Any:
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

    def specific_force(
        self, state: ArrayLike, t: float, joint_command: ArrayLike, thrust: Any = None
    ) -> np.ndarray:
        """Specific force an accelerometer at the base origin reads, base_link, m/s^2.

        f = a - g, with a = V_dot + Omega x V the origin's acceleration in base_link and g
        the gravity vector (so a vehicle at rest, level, reads (0, 0, +9.81)). V_dot is the
        derivative of xi(state) along the vector field, by a central difference.
        """
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        rate = self.derivative(
            flat,
            t,
            np.broadcast_to(np.asarray(joint_command, dtype=float), lead + (NUM_JOINTS,)).reshape(
                -1, NUM_JOINTS
            ),
            None if thrust is None else thrust,
        )
        epsilon = 1e-6
        twist_rate = (self._twist(flat + epsilon * rate) - self._twist(flat - epsilon * rate)) / (
            2.0 * epsilon
        )
        twist = self._twist(flat)
        acceleration = twist_rate[:, 3:] + cross(twist[:, :3], twist[:, 3:])
        quat = flat[:, QUATERNION]
        gravity_dir = -rotation_from_quaternion(
            quat / np.linalg.norm(quat, axis=1, keepdims=True)
        )[:, 2, :]
        specific: np.ndarray = (acceleration - self._g * gravity_dir).reshape(lead + (3,))
        return specific

    # ----------------------------------------------------------------- forces
    def _body_wrench(self, flat: Any, twist: Any, gravity_dir: Any, xp: Any = np) -> Any:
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
        wrench = add_at(xp, wrench, linear, (self._body_weight - buoyancy) * gravity_dir)
        wrench = subtract_at(
            xp, wrench, angular, buoyancy * (gravity_dir @ self._buoyancy_point_hat_t)
        )
        if self._paper_torque and self._buoyancy:
            # Printed couple -1/2 m g Gamma x r_b = +1/2 m g r_b x Gamma.
            scale = self._printed_gain * (buoyancy / self._buoyancy)
            wrench = add_at(xp, wrench, angular, scale * (gravity_dir @ self._printed_lever_hat_t))
        return wrench

    def _pose_and_momentum_rates(
        self, flat: Any, twist: Any, rotation: Any, external: Any, xp: Any = np
    ) -> Any:
        """d/dt of (x, q, p), (B, 13), from the body twist and the external wrench.

        x_dot = R V, q_dot = 1/2 q (x) (Omega, 0) and p_dot = ad*_xi p + F (eq. 2).
        """
        momentum = flat[:, MOMENTUM]
        derivative = xp.empty((flat.shape[0], BODY.stop))
        omega, velocity = twist[:, :3], twist[:, 3:]
        coadjoint = xp.einsum("bij,bj->bi", (twist @ COADJOINT).reshape(-1, 6, 6), momentum)
        derivative = set_at(xp, derivative, (slice(None), MOMENTUM), coadjoint + external)
        derivative = set_at(
            xp, derivative, (slice(None), POSITION), xp.einsum("bij,bj->bi", rotation, velocity)
        )
        derivative = set_at(
            xp,
            derivative,
            (slice(None), QUATERNION),
            xp.einsum("bij,bj->bi", (flat[:, QUATERNION] @ QUAT_RATE).reshape(-1, 4, 3), omega),
        )
        return derivative


class FullModel(BodyModel):
    """Full 6-DOF body plus 4 servo joints in Hamel form (paper eq. 3).

    Links: 0 body ellipsoid (base), then the moving links in joint order: peduncle, caudal
    fin, right pectoral fin, left pectoral fin (:class:`~fish_sim.core.links.Links`). Each
    carries a 6x6 generalised inertia M_i (rigid + its own strip-theory added mass; links do
    not interact through the fluid). With Ad_i = Ad_{g_bi(r)^-1} and the shape twist
    eta_i = J_i(r) r_dot:

    * locked inertia  I(r) = M_body + sum_i Ad_i^T M_i Ad_i,
    * connection      I(r) A(r) r_dot = sum_i Ad_i^T M_i eta_i,
    * reconstruction  xi = I(r)^-1 p - A(r) r_dot,  g_dot = g xi^,
    * momentum        p_dot = ad*_xi p + sum_i Ad_i^T w_i + w_body,
      ad*_xi p = (Pi x Omega + P x V, P x Omega) (eq. 2).

    Under the vehicle's ``caudal_model: lighthill`` the caudal fin's w_i is the wake term of
    Lighthill's reactive force at its trailing edge instead of its lift; the other term of
    that force is the fin's added momentum, already in p (:mod:`fish_sim.core.lighthill`).
    """

    kind = "full"

    def __init__(self, vehicle: Vehicle, forces: ForceSwitches):
        super().__init__(vehicle, forces)
        self._links = self._shape_basis.links
        self._build_body(
            vehicle.body_mass,
            vehicle.semi_axes,
            vehicle.total_mass,
            self._links.centre_of_gravity,
            vehicle.buoyancy_center_height,
        )
        self._joint_torque = JointTorque(self)
        self.coupled_servos = vehicle.servo_torque_limit

    # ------------------------------------------------------------------ shape terms
    def _locked(self, flat: Any, xp: Any = np) -> Any:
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
        trailing_edge : tuple of arrays (B, 2, 6), (B, 2), (B, 2, 6), or None
            Lighthill's caudal model: the trailing edge's (t, n) velocity per unit body
            twist and of the shape motion, and the base wrench per unit (t, n) force there.
        """
        basis = self._shape_basis
        harmonics = basis.harmonics(flat[:, JOINT_ANGLES], xp)
        terms = harmonics @ basis.matrix  # (B, 174)

        def part(name: Any, *shape: Any) -> Any:
            return terms[:, SHAPE_COLUMNS[name]].reshape(-1, *shape)

        rate_terms = xp.einsum("bij,bj->bi", part("rate_maps", 12, 4), flat[:, JOINT_RATES])
        trailing_edge = None
        if self._trailing_edge is not None:
            edge = harmonics @ basis.trailing_edge_matrix  # (B, 32)
            columns = TRAILING_EDGE_COLUMNS
            trailing_edge = (
                edge[:, columns["velocity_in"]].reshape(-1, 2, 6),
                xp.einsum(
                    "bij,bj->bi",
                    edge[:, columns["rate_map"]].reshape(-1, 2, 4),
                    flat[:, JOINT_RATES],
                ),
                edge[:, columns["wrench_out"]].reshape(-1, 2, 6),
            )
        return (
            self._body_inertia + part("locked", 6, 6),
            rate_terms[:, :6],
            part("gravity", 6, 3),
            part("foil_in", 6, 6),
            rate_terms[:, 6:],
            part("foil_out", 6, 6),
            trailing_edge,
        )

    def _locked_inverse(self, locked: Any, xp: Any = np) -> Any:
        """I(r)^-1 of locked inertias (B, 6, 6)."""
        return spd_inverse(locked, xp)

    def shape_terms(self, shape: Any, xp: Any = np) -> Any:
        """Everything that depends on the shape (r, r_dot) only, as a ``_ShapeTerms`` tuple."""
        # The shape columns sit where _locked reads them in a full state.
        flat = xp.concatenate([xp.zeros((shape.shape[0], SHAPE.start)), shape], axis=1)
        locked, *maps = self._locked(flat, xp)
        return _ShapeTerms(self._locked_inverse(locked, xp), *maps)

    # ------------------------------------------------------------------ momentum and twist
    def _solve_twist(self, locked: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve I(r) xi = rhs for the twist, (B, 6, 6), (B, 6) -> (B, 6)."""
        return np.linalg.solve(locked, rhs[:, :, None])[:, :, 0]

    def _twist(self, flat: np.ndarray) -> np.ndarray:
        locked, shape_momentum = self._locked(flat)[:2]
        return self._solve_twist(locked, flat[:, MOMENTUM] - shape_momentum)

    def _momentum_from_twist(self, state: np.ndarray, twist: np.ndarray) -> np.ndarray:
        locked, shape_momentum = self._locked(state[None, :])[:2]
        momentum: np.ndarray = locked[0] @ twist + shape_momentum[0]
        return momentum

    # ------------------------------------------------------------------ geometry API
    @property
    def link_inertias(self) -> np.ndarray:
        """Generalised inertias (5, 6, 6): body about its centre, moving links about joints."""
        return np.concatenate([self._body_inertia[None], self._links.inertia])

    def link_poses(self, state: ArrayLike) -> np.ndarray:
        """World poses g_i = g g_bi(r) of the 5 links as 4x4 matrices, shape (..., 5, 4, 4)."""
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        batch = flat.shape[0]
        local = np.zeros((batch, 5, 4, 4))
        local[:, 0] = np.eye(4)
        local[:, 1:] = self._links.poses(flat[:, JOINT_ANGLES])
        world = np.zeros((batch, 4, 4))
        world[:, :3, :3] = rotation_from_quaternion(flat[:, QUATERNION])
        world[:, :3, 3] = flat[:, POSITION]
        world[:, 3, 3] = 1.0
        return (world[:, None] @ local).reshape(lead + (5, 4, 4))

    # ------------------------------------------------------------------ body rates
    def _body_rates(self, flat: Any, thrust: Any, terms: Any = None, xp: Any = np) -> Any:
        """d/dt of (x, q, p), (B, 13), for the shape r, r_dot held in ``flat``.

        ``terms`` are the shape-only quantities of :meth:`shape_terms` when the caller
        already has them for this shape; the full model takes no thrust (None).
        """
        if terms is None:
            terms = self.shape_terms(flat[:, SHAPE], xp)
        twist = self.shape_twist(flat, terms, xp)
        rotation = rotation_from_quaternion(flat[:, QUATERNION])
        gravity_dir = -rotation[:, 2, :]  # Gamma = R^T (0, 0, -1)

        foil_forces = self._foils.forces(self.foil_flow(twist, terms, xp), xp=xp)
        external = (
            xp.einsum("bi,bij->bj", foil_forces.reshape(-1, 6), terms.foil_out)
            + xp.einsum("bij,bj->bi", terms.gravity, gravity_dir)
            + self._body_wrench(flat, twist, gravity_dir, xp)
        )
        if terms.trailing_edge is not None:
            # Lighthill's wake term; the fin's lateral added momentum is in p (lighthill.py).
            # Shape terms have edge maps only for a model with a trailing edge.
            edge = cast(TrailingEdge, self._trailing_edge)
            external = external + edge.base_wrench(terms.trailing_edge, twist, xp)
        return self._pose_and_momentum_rates(flat, twist, rotation, external, xp)

    def flat_foil_velocities(self, flat: Any, xp: Any = np) -> Any:
        """Return the foils' velocities relative to the water as their forces see them.

        Shape (B, 3, 2): caudal fin, right fin, left fin; each (v_c, v_n), m/s, in its chord
        plane (chord toward the leading edge, normal), of flat states (B, 21), numpy or
        traced.
        """
        terms = self.shape_terms(flat[:, SHAPE], xp)
        return self.foil_flow(self.shape_twist(flat, terms, xp), terms, xp)

    @staticmethod
    def shape_twist(flat: Any, terms: Any, xp: Any) -> Any:
        """Return the body twist (B, 6) of flat states whose shape terms are ``terms``."""
        return xp.einsum("bij,bj->bi", terms.inverse, flat[:, MOMENTUM] - terms.shape_momentum)

    @staticmethod
    def foil_flow(twist: Any, terms: Any, xp: Any) -> Any:
        """Return the foils' (v_c, v_n) relative to the water, (B, 3, 2), at twist."""
        velocities = xp.einsum("bij,bj->bi", terms.foil_in, twist) + terms.foil_offset
        return velocities.reshape(-1, 3, 2)

    # ------------------------------------------------------------------ joint torques
    def _coupled_rates(self, flat: Any, command: Any, terms: Any, xp: Any = np) -> Any:
        """State derivative (B, 21) with the servos' torque-speed envelope (coupled shape).

        A servo inside its envelope follows its demanded acceleration a
        (:meth:`_servo_acceleration`) whatever torque that takes; a servo beyond it
        delivers its capped torque (:meth:`_delivered_torque`, of the torque
        tau_0 + K a the demanded motion needs) and the shape equation says how it moves.
        With S the saturated joints and s = delivered - needed, that is
        r_ddot = a + Delta, Delta_S = K_SS^-1 s_S, Delta_U = 0 elsewhere; written smoothly
        with the saturations w (0 inside, 1 beyond) as
        Delta = W (W K W + (1 - W^2) D)^-1 W s, W = diag(w), D = diag(K), which is that
        block solution when each w is 0 or 1 and exactly 0 when no servo is capped.
        """
        body = self._body_rates(flat, None, terms, xp)
        angles, rates = flat[:, JOINT_ANGLES], flat[:, JOINT_RATES]
        demand = self._servo_acceleration(angles, rates, command, xp)
        free, inertia = self._joint_torque.affine_terms(flat, body, terms, xp)
        needed = free + xp.einsum("bij,bj->bi", inertia, demand)
        delivered, saturation = self._delivered_torque(needed, rates, xp)
        diagonal = xp.einsum("bii->bi", inertia)
        blended = saturation[:, :, None] * inertia * saturation[:, None, :] + xp.einsum(
            "bi,ij->bij", (1.0 - saturation * saturation) * diagonal, np.eye(NUM_JOINTS)
        )
        correction = saturation * xp.einsum(
            "bij,bj->bi", spd_inverse(blended, xp), saturation * (delivered - needed)
        )
        return xp.concatenate([body, rates, demand + correction], axis=1)

    def joint_torques(
        self, state: ArrayLike, joint_command: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Torques of the servos for a held command, N m, each shape (..., 4).

        Parameters
        ----------
        state : array_like, shape (..., 21)
        joint_command : array_like, shape (..., 4)
            Servo targets, rad.

        Returns
        -------
        torque : numpy.ndarray
            The torque each servo applies on its distal link about its joint axis (the
            joint angle's sign): tau_0 + K r_ddot with the model's shape acceleration
            (:mod:`fish_sim.core.joint_torque`).
        needed : numpy.ndarray
            The torque the servo's demanded motion needs (equal to ``torque`` unless
            ``options.servo_torque_limit`` caps it).
        available : numpy.ndarray
            The envelope's torque in the direction of ``needed`` (positive); a servo is at
            its envelope where |needed| > available.
        """
        state = np.asarray(state, dtype=float)
        lead = state.shape[:-1]
        flat = state.reshape(-1, STATE_SIZE)
        command = np.broadcast_to(np.asarray(joint_command, float), lead + (NUM_JOINTS,)).reshape(
            -1, NUM_JOINTS
        )
        return tuple(
            value.reshape(lead + (NUM_JOINTS,)) for value in self.flat_joint_torques(flat, command)
        )

    def flat_joint_torques(self, flat: Any, command: Any, xp: Any = np) -> tuple[Any, Any, Any]:
        """:meth:`joint_torques` of flat states (B, 21) and commands (B, 4), in ``xp``.

        The form a traced step reads (numpy or JAX arrays): torque, needed, available.
        """
        terms = self.shape_terms(flat[:, SHAPE], xp)
        body = self._body_rates(flat, None, terms, xp)
        rates = flat[:, JOINT_RATES]
        demand = self._servo_acceleration(flat[:, JOINT_ANGLES], rates, command, xp)
        acceleration = (
            self._coupled_rates(flat, command, terms, xp)[:, JOINT_RATES]
            if self.coupled_servos
            else demand
        )
        free, inertia = self._joint_torque.affine_terms(flat, body, terms, xp)
        torque = free + xp.einsum("bij,bj->bi", inertia, acceleration)
        needed = free + xp.einsum("bij,bj->bi", inertia, demand)
        return torque, needed, self._available_torque(needed, rates, xp)


class PlanarModel(FullModel):
    """The full model constrained to the horizontal plane (x, y, yaw), for the tail gaits.

    Only the (Omega_3, V_1, V_2) block of I(r) is inverted and the out-of-plane momentum
    (Pi_1, Pi_2, P_3) is held at zero, so x3, roll and pitch stay fixed; forces out of the
    plane are dropped (the plane is a constraint).
    """

    kind = "planar"
    _PLANE = np.array([2, 3, 4])
    """Twist and momentum components in the plane: Omega_3, V_1, V_2 (Pi_3, P_1, P_2)."""
    _OUT_OF_PLANE = np.array([0, 1, 5])
    """The others: Omega_1, Omega_2, V_3 (Pi_1, Pi_2, P_3)."""

    def _locked_inverse(self, locked: Any, xp: Any = np) -> Any:
        """Inverse of the in-plane block of I(r), zero elsewhere, (B, 6, 6)."""
        plane = self._PLANE
        inverse = xp.zeros_like(locked)
        return set_at(
            xp,
            inverse,
            (slice(None), plane[:, None], plane[None, :]),
            spd_inverse(locked[:, plane[:, None], plane[None, :]], xp),
        )

    def _solve_twist(self, locked: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        plane = self._PLANE
        twist = np.zeros_like(rhs)
        block = locked[:, plane[:, None], plane[None, :]]
        twist[:, plane] = np.linalg.solve(block, rhs[:, plane, None])[:, :, 0]
        return twist

    def _momentum_from_twist(self, state: np.ndarray, twist: np.ndarray) -> np.ndarray:
        momentum = super()._momentum_from_twist(state, twist)
        momentum[self._OUT_OF_PLANE] = 0.0
        return momentum

    def _body_rates(self, flat: Any, thrust: Any, terms: Any = None, xp: Any = np) -> Any:
        derivative = super()._body_rates(flat, thrust, terms, xp)
        return set_at(xp, derivative, (slice(None), MOMENTUM.start + self._OUT_OF_PLANE), 0.0)


class SimplifiedModel(BodyModel):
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
        super().__init__(vehicle, forces)
        v = vehicle
        self._build_body(
            v.simplified_mass,
            v.simplified_semi_axes,
            v.simplified_mass,
            np.zeros(3),
            v.simplified_buoyancy_center_height,
        )
        self._body_inverse = np.linalg.inv(self._body_inertia)
        self._thrust_point_hat_t = hat(np.asarray(v.thrust_point, dtype=float)).T
        # The fins' rows of the foil maps (foils 1, 2 of caudal, right, left).
        fin_columns = [
            np.arange(SHAPE_COLUMNS[name].start + FOIL_COLUMNS, SHAPE_COLUMNS[name].stop)
            for name in ("foil_in", "foil_out")
        ]
        self._fin_basis = self._shape_basis.matrix[:, np.concatenate(fin_columns)]

    def _twist(self, flat: np.ndarray) -> np.ndarray:
        twist: np.ndarray = flat[:, MOMENTUM] @ self._body_inverse.T
        return twist

    def _momentum_from_twist(self, state: np.ndarray, twist: np.ndarray) -> np.ndarray:
        momentum: np.ndarray = self._body_inertia @ twist
        return momentum

    def _thrust_vector(self, thrust: Any, lead: tuple[int, ...]) -> np.ndarray | None:
        """Body-frame thrust force vectors (B, 3), N, of ``(magnitude, direction)``."""
        if thrust is None:
            return None
        magnitude, direction = thrust
        direction = np.broadcast_to(np.asarray(direction, dtype=float), lead + (3,))
        norm = np.sqrt((direction * direction).sum(axis=-1, keepdims=True))
        magnitude = np.broadcast_to(np.asarray(magnitude, dtype=float), lead)[..., None]
        vectors: np.ndarray = (magnitude * direction / norm).reshape(-1, 3)
        return vectors

    def shape_terms(self, shape: Any, xp: Any = np) -> Any:
        """Fins' velocity and wrench maps, each (B, 2 x 2, 6): all this model needs of r.

        Rows (fin, chord/normal component); the fins' own motion is neglected (sec 3.6).
        """
        maps = self._shape_basis.harmonics(shape[:, :NUM_JOINTS], xp) @ self._fin_basis
        return maps[:, :24].reshape(-1, 4, 6), maps[:, 24:].reshape(-1, 4, 6)

    def _body_rates(self, flat: Any, thrust: Any, terms: Any = None, xp: Any = np) -> Any:
        """d/dt of (x, q, p), (B, 13); the fins' angles are read from ``flat``."""
        twist = flat[:, MOMENTUM] @ self._body_inverse.T
        rotation = rotation_from_quaternion(flat[:, QUATERNION])
        gravity_dir = -rotation[:, 2, :]
        fin_in, fin_out = self.shape_terms(flat[:, SHAPE], xp) if terms is None else terms
        fin_velocities = xp.einsum("bij,bj->bi", fin_in, twist).reshape(-1, 2, 2)
        fin_forces = self._foils.forces(fin_velocities, slice(1, 3), xp).reshape(-1, 4)
        external = xp.einsum("bi,bij->bj", fin_forces, fin_out) + self._body_wrench(
            flat, twist, gravity_dir, xp
        )
        if thrust is not None:
            external = add_at(xp, external, (slice(None), slice(3, None)), thrust)
            external = add_at(
                xp, external, (slice(None), slice(0, 3)), thrust @ self._thrust_point_hat_t
            )
        return self._pose_and_momentum_rates(flat, twist, rotation, external, xp)


_MODELS = {"full": FullModel, "planar": PlanarModel, "simplified": SimplifiedModel}


def make_model(kind: str, vehicle: Vehicle, forces: ForceSwitches | None = None) -> BodyModel:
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
    FullModel, PlanarModel or SimplifiedModel
    """
    forces = ForceSwitches() if forces is None else forces
    if kind not in _MODELS:
        raise ValueError(f"model kind must be 'full', 'simplified' or 'planar', got {kind!r}")
    return _MODELS[kind](vehicle, forces)
