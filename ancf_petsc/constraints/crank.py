"""Crank driver: a body frame rotates at constant angular velocity about a fixed axis (§8.5).

The driven vector a is a node vector of the crank's node — by default a₁ (= r_x) of its
reference node. With θ(t) = θ₀ + ω t and the unit vectors of the rotation plane e₁, e₂
(2D: the global axes; 3D: e₁ ⟂ axis given, e₂ = axis × e₁), the driver is ONE equation

    C = n(t)·a = 0,   n(t) = −sin θ e₁ + cos θ e₂        (a ∥ u(t) = cos θ e₁ + sin θ e₂)

rather than the two equations a − u(t) = 0: the length |a| = 1 is already imposed by the
reference node's orthonormality (and, in 3D, a ⟂ axis by the revolute joint), so a − u(t) = 0
would make C_q rank-deficient. The single row is well conditioned: |C_q| = |n| = 1 and, on the
solution, n ⟂ a, so it is orthogonal to the normalization row aᵀ of a·a = 1. Newton started
near the solution stays on the branch a = +u(t) (a = −u(t) also solves it).

C is linear in q with time-dependent coefficients B(t) = nᵀ S_a:
C_t = ṅ·a = −ω u·a,  Q_c = −2 ṅ·ȧ − n̈·a = 2ω u·ȧ + ω² n·a  (eq. 17).
The same equation drives an ANCF node: its gradient keeps the direction u(t), any length.
"""

import numpy as np

from ..scene.errors import SceneError
from ..scene.kinds import FLOAT, IDENT, NODE, VEC3
from ..scene.spec import OPTIONAL, Field, Variant
from .base import AffineConstraint, embed, orthonormal_complement, selector
from .joint import JointType

__all__ = ["CrankDriver", "CRANK"]


class CrankDriver(AffineConstraint):
    """Node vector ``vector`` (1 = a₁) of ``node`` kept along u(θ₀ + ω t) in the rotation plane.

    3D: ``axis`` (rotation axis) and optionally ``reference`` (e₁, the direction of θ = 0,
    orthogonalized against the axis) are required/optional.
    """

    name = "crank"

    def __init__(self, node, omega, dim, theta0=0.0, vector=1, axis=None, reference=None,
                 dofs_per_node=None):
        super().__init__((node,), dim, dofs_per_node)
        if not 0 < int(vector) < self.vectors_per_node:
            raise ValueError("crank: the driven vector must be a gradient (1 .. vectors_per_node-1)")
        self.omega, self.theta0, self.vector = float(omega), float(theta0), int(vector)
        if dim == 2:
            self.e1, self.e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        else:
            if axis is None:
                raise ValueError("crank: a 3D crank driver needs the rotation axis")
            k = np.asarray(axis, dtype=np.float64).ravel()
            k = k / np.linalg.norm(k)
            if reference is None:
                e1 = orthonormal_complement(k)[0]
            else:
                e1 = np.asarray(reference, dtype=np.float64).ravel()
                e1 = e1 - (e1 @ k) * k
                if np.linalg.norm(e1) < 1e-12:
                    raise ValueError("crank: reference direction is parallel to the axis")
                e1 = e1 / np.linalg.norm(e1)
            self.e1, self.e2 = e1, np.cross(k, e1)
            self.axis = k
        self.n_eq = 1
        c = np.zeros(self.vectors_per_node)
        c[self.vector] = 1.0
        self._S = embed(selector(dim, self.vectors_per_node, c), 0, 1, self.dofs_per_node)

    def angle(self, t):
        """θ(t) = θ₀ + ω t."""
        return self.theta0 + self.omega * t

    def direction(self, t):
        """u(t) = cos θ e₁ + sin θ e₂, the prescribed direction of the driven vector."""
        th = self.angle(t)
        return np.cos(th) * self.e1 + np.sin(th) * self.e2

    def B_of(self, t):
        th, w = self.angle(t), self.omega
        n = -np.sin(th) * self.e1 + np.cos(th) * self.e2
        u = np.cos(th) * self.e1 + np.sin(th) * self.e2
        return (n[None, :] @ self._S, -w * u[None, :] @ self._S, -w * w * n[None, :] @ self._S)


# ------------------------------------------------------------------ scene joint "crank"

def _check(c, path, dim, bodies):
    if bodies[c["body"]]["element"] != "rigid" and c["node"] is None:
        raise SceneError(f"{path}.node", "missing required key (the node of "
                         f"ANCF body {c['body']!r})")
    if dim == 3 and c["axis"] is None:
        raise SceneError(f"{path}.axis", "missing required key (a 3D crank turns about an "
                                         "axis)")
    if dim == 2:
        for k in ("axis", "reference"):
            if c[k] is not None:
                raise SceneError(f"{path}.{k}", "a planar crank turns about z")


def _build(c, sites):
    return [CrankDriver(sites.node(c), c["omega"], sites.dim, theta0=c["theta0"],
                        axis=c["axis"], reference=c["reference"],
                        dofs_per_node=sites.dofs_per_node)]


CRANK = JointType(Variant(
    "Crank driver (rheonomic, 1 equation): the first body axis a1 (r_x) of the body's "
    "node turns at constant rate, along cos(theta) e1 + sin(theta) e2 with "
    "theta = theta0 + omega t (2D: e1, e2 the global x, y axes).",
    fields=(Field("body", IDENT, "Name of the driven body.", ref="bodies"),
            Field("node", NODE, "ANCF bodies: the driven node (rigid: omitted).",
                  default=OPTIONAL, node_of="body"),
            Field("omega", FLOAT, "Angular velocity.", unit="rad/s"),
            Field("theta0", FLOAT, "Angle at t = 0.", unit="rad", default=0.0),
            Field("axis", VEC3, "3D only (required there): rotation axis.",
                  default=OPTIONAL),
            Field("reference", VEC3, "3D only: direction of theta = 0 (default: a "
                  "normal of the axis).", default=OPTIONAL))),
    _build, sites=(), check=_check)
