"""Joint torques of the full model from the shape line of its Hamel equations (paper eq. 3).

With the body twist xi (a quasi-velocity) and the shape velocity r_dot as coordinates, the
kinetic energy of bodies and fluid (each link with its own added mass, DYNAMICS.md "Full
model") is

    T = 1/2 xi^T I(r) xi + xi^T H(r) r_dot + 1/2 r_dot^T M_rr(r) r_dot,

I the locked inertia, H = sum_i Ad_i^T M_i J_i (so that p = I xi + H r_dot) and
M_rr = sum_i J_i^T M_i J_i. The structure constants of the Hamel form act only on xi, so the
shape line is Lagrange's (paper eq. 3, third line):

    tau = d/dt (H^T xi + M_rr r_dot) - dT/dr - Q,

Q the generalised force of the external forces on the links (the foils' lift and drag, the
Lighthill trailing edge's wake force under that caudal model,
links' weight; the body's own forces do no work on the shape). With xi_dot from
p = I xi + H r_dot and p_dot = ad*_xi p + F (the model's body rates) the torque is affine in
the shape acceleration,

    tau = tau_0(state) + K(r) r_ddot,   K = M_rr - H^T I^-1 H,

K the shape inertia the joints feel once the free body's reaction is included (a Schur
complement of the system's mass matrix, so symmetric positive definite). Sign: tau is the
torque the servo applies on its distal link about the joint axis (body z for the tail, body
y for the fins, the joint angle's sign), N m.

Where it holds: where the model's momentum equation holds (links interact only through the
joints, strip-theory added mass of each link, quasi-static foils); it is the torque of that
model, exact to rounding, not of the real robot's fluid. Each shape-only quantity is a
trigonometric polynomial of degree two in the joint angles, expanded exactly in the
harmonics of :class:`~fish_sim.core.shape_basis.ShapeBasis`, so its derivatives in r are
harmonics too (one more cosine call).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fish_graph.joints import NUM_JOINTS

from .lie import rotation_from_quaternion
from .shape_basis import ShapeBasis
from .state_layout import JOINT_ANGLES, JOINT_RATES, MOMENTUM, QUATERNION

if TYPE_CHECKING:
    from .foils import Foils
    from .links import Links

# The methods with ``xp`` run on numpy and on JAX (traced) arrays: those are typed Any. So
# are the model (a FullModel or PlanarModel) and its shape terms: fish_sim.core.models
# imports this module, and the import graph has no circles, not even for the checker.

__all__ = ["JointTorque", "TORQUE_COLUMNS", "mechanical_power"]

TORQUE_COLUMNS: dict[str, slice] = {}
"""Columns of :meth:`_TorqueBasis.reference_terms`, in order: ``kinetic`` the moving links'
part of the system's mass matrix [[I, H], [H^T, M_rr]] in the velocities z = (xi, r_dot)
(10 x 10; the body's own inertia is constant), ``gravity`` sum_i J_i^T G_i R_i^T (4 x 3) and
``foils`` sum_f J_f^T W_f^T (4 x 6: columns (foil, chord/normal component)) and ``edge``
J_caudal^T W_te^T (4 x 2), the Lighthill trailing edge's (t, n) force on the joints (zero
without that caudal model)."""
for _name, _size in (("kinetic", 100), ("gravity", 12), ("foils", 24), ("edge", 8)):
    _start = sum(column.stop - column.start for column in TORQUE_COLUMNS.values())
    TORQUE_COLUMNS[_name] = slice(_start, _start + _size)
del _name, _size, _start

_VELOCITIES = 6 + NUM_JOINTS
"""Size of z = (xi, r_dot)."""


class _TorqueBasis(ShapeBasis):
    """The shape basis fitted to the quantities of the shape equation (TORQUE_COLUMNS).

    ``edge_wrench`` (2, 6) is the caudal link wrench of a unit (t, n) force at the
    Lighthill trailing edge (:class:`fish_sim.core.lighthill.TrailingEdge`), or zeros.
    """

    def __init__(self, links: Links, foils: Foils, edge_wrench: ArrayLike):
        self._edge_wrench = np.asarray(edge_wrench, dtype=float)
        super().__init__(links, foils)

    def reference_terms(self, r: NDArray[np.float64]) -> np.ndarray:
        """Terms of TORQUE_COLUMNS from the links' 6x6 products, (B, 4) -> (B, 136)."""
        links, foils = self.links, self.foils
        adjoint = links.adjoints(r)
        jacobian = links.jacobians(r)
        weighted = links.inertia @ adjoint
        momentum_of_rates = links.inertia @ jacobian  # M_i J_i
        locked = np.einsum("blji,bljk->bik", adjoint, weighted)
        coupling = np.einsum("blji,bljk->bik", adjoint, momentum_of_rates)
        shape_inertia = np.einsum("blji,bljk->bik", jacobian, momentum_of_rates)
        kinetic = np.concatenate(
            [
                np.concatenate([locked, coupling], axis=2),
                np.concatenate([coupling.transpose(0, 2, 1), shape_inertia], axis=2),
            ],
            axis=1,
        )
        parts = {
            "kinetic": kinetic,
            "gravity": np.einsum(
                "blji,bljk->bik", jacobian, links.gravity_map @ adjoint[..., :3, :3]
            ),
            # Foil f rides on link f + 1; W_f^T maps its (chord, normal) force to the link.
            "foils": np.einsum("bfji,fkj->bfik", jacobian[:, 1:], foils.wrench)
            .transpose(0, 2, 1, 3)
            .reshape(-1, NUM_JOINTS, 6),
            # The trailing edge rides on the caudal fin, link 1.
            "edge": np.einsum("bji,kj->bik", jacobian[:, 1], self._edge_wrench),
        }
        return np.concatenate(
            [parts[name].reshape(r.shape[0], -1) for name in TORQUE_COLUMNS], axis=1
        )

    def harmonics_and_gradient(self, r: Any, xp: Any = np) -> tuple[Any, Any]:
        """Return the harmonics (B, 33) and the factors of their gradient (B, 33).

        d harmonic_k / d r_j = gradient_k * weights[j, k]: the derivative of cos(x) is
        cos(x + pi/2).
        """
        phase = r @ self._weights + self._phases
        return xp.cos(phase), xp.cos(phase + 0.5 * np.pi)


class JointTorque:
    """The joint torques tau = tau_0 + K r_ddot of a full (or planar) model.

    Parameters
    ----------
    model : FullModel
        Supplies the links, foils, locked inertia inverse (its shape terms) and body rates.
    """

    def __init__(self, model: Any):
        self._model = model
        edge = model._trailing_edge
        basis = _TorqueBasis(
            model._links, model._foils, np.zeros((2, 6)) if edge is None else edge.wrench
        )
        self._basis = basis
        self._weights_t = basis._weights.T  # (33, 4)
        harmonics = basis.matrix.shape[0]
        # z -> (M_n z) for every harmonic n: (10, 33 x 10).
        kinetic = basis.matrix[:, TORQUE_COLUMNS["kinetic"]].reshape(
            harmonics, _VELOCITIES, _VELOCITIES
        )
        self._kinetic_times = kinetic.transpose(2, 0, 1).reshape(_VELOCITIES, -1)
        # The values needed: H, M_rr (the kinetic matrix's last four columns), gravity, foils.
        index = np.arange(TORQUE_COLUMNS["kinetic"].stop).reshape(_VELOCITIES, _VELOCITIES)
        value_columns = np.concatenate(
            [
                index[:, 6:].ravel(),
                np.arange(TORQUE_COLUMNS["gravity"].start, TORQUE_COLUMNS["edge"].stop),
            ]
        )
        self._values = basis.matrix[:, value_columns]

    def affine_terms(
        self, flat: Any, body_rates: Any, terms: Any, xp: Any = np
    ) -> tuple[Any, Any]:
        """Return tau_0 (B, 4) and K (B, 4, 4) of flat states, N m and kg m^2.

        With z = (xi, r_dot) and the moving links' mass matrix M(r) = sum_n h_n(r) M_n (h_n
        the harmonics): d/dt (M z) at fixed z is D = sum_n h_n_dot M_n z, whose first six
        rows are I_dot xi + H_dot r_dot and last four d/dt (H^T xi + M_rr r_dot) - H^T xi_dot -
        M_rr r_ddot; dT/dr_j = sum_n dh_n/dr_j z^T M_n z / 2.

        Parameters
        ----------
        flat : array, shape (B, 21)
            States.
        body_rates : array, shape (B, 13)
            The model's d/dt of (x, q, p) for these states (:meth:`FullModel._body_rates`).
        terms : _ShapeTerms
            The model's shape terms of these states' shape.
        xp : module
            Array namespace.
        """
        angles, rates = flat[:, JOINT_ANGLES], flat[:, JOINT_RATES]
        batch = flat.shape[0]
        harmonics, gradient = self._basis.harmonics_and_gradient(angles, xp)
        values = harmonics @ self._values
        coupling_t = values[:, :24].reshape(batch, 6, NUM_JOINTS).transpose(0, 2, 1)
        shape_inertia = values[:, 24:40].reshape(batch, NUM_JOINTS, NUM_JOINTS)
        gravity = values[:, 40:52].reshape(batch, NUM_JOINTS, 3)
        foils = values[:, 52:76].reshape(batch, NUM_JOINTS, 6)
        edge = values[:, 76:].reshape(batch, NUM_JOINTS, 2)

        twist = self._model.shape_twist(flat, terms, xp)
        velocities = xp.concatenate([twist, rates], axis=1)
        momenta = (velocities @ self._kinetic_times).reshape(batch, -1, _VELOCITIES)  # M_n z
        energies = 0.5 * xp.einsum("bnj,bj->bn", momenta, velocities)
        rate_gradient = gradient * (rates @ self._basis._weights)  # dh_n/dt
        convective = xp.einsum("bn,bnj->bj", rate_gradient, momenta)  # D
        energy_gradient = (gradient * energies) @ self._weights_t  # dT/dr

        # xi_dot = I^-1 (p_dot - D_xi - H r_ddot).
        reaction = xp.einsum("bij,bjk->bik", coupling_t, terms.inverse)  # H^T I^-1
        generalised_force = xp.einsum(
            "bij,bj->bi", gravity, -rotation_from_quaternion(flat[:, QUATERNION])[:, 2, :]
        ) + xp.einsum("bij,bj->bi", foils, self._foil_forces(twist, terms, xp))
        trailing_edge = self._model._trailing_edge
        if trailing_edge is not None:
            # Lighthill's wake force, as the body rates apply it (models.py).
            edge_forces = trailing_edge.forces(
                trailing_edge.velocities(terms.trailing_edge, twist, xp), xp
            )
            generalised_force = generalised_force + xp.einsum("bij,bj->bi", edge, edge_forces)
        free = (
            xp.einsum("bij,bj->bi", reaction, body_rates[:, MOMENTUM] - convective[:, :6])
            + convective[:, 6:]
            - energy_gradient
            - generalised_force
        )
        inertia = shape_inertia - xp.einsum("bij,bkj->bik", reaction, coupling_t)
        return free, inertia

    def _foil_forces(self, twist: Any, terms: Any, xp: Any) -> Any:
        """Return the foils' (chord, normal) forces, (B, 6), as the body rates compute them."""
        flow = self._model.foil_flow(twist, terms, xp)
        return self._model._foils.forces(flow, xp=xp).reshape(-1, 6)


def mechanical_power(torque: Any, rates: Any, xp: Any = np) -> Any:
    """Mechanical power the servos put into the shape, W, summed over the joints (..., ).

    ``sum_j max(tau_j r_dot_j, 0)``: each servo's positive work only. Negative work (the
    water or the body's inertia driving a servo back) is not recovered by a hobby servo's
    H-bridge: it is dissipated in the motor and the gears, so it neither pays for another
    joint's work nor counts as a saving (a regenerative drive would sum tau r_dot instead).

    Parameters
    ----------
    torque : array, shape (..., 4)
        Servo torques on their distal links, N m (:meth:`FullModel.joint_torques`).
    rates : array, shape (..., 4)
        Joint rates, rad/s, same sign convention.
    xp : module
        numpy or a traced array namespace.
    """
    return xp.sum(xp.maximum(torque * rates, 0.0), axis=-1)
