"""Kinematic constraints C(q, t) = 0 on nodal coordinates (paper §6.2, DESIGN §5).

Every node — an ANCF beam/plate node or a rigid-body reference node — carries the node vectors
r, r_x, r_y (, r_z) ∈ R^d, stored contiguously as [r, r_x, r_y, (r_z)] (d(d+1) coordinates).
A constraint touches a few nodes; all its methods work on the *sub-vector* qs of the
coordinates of those nodes, concatenated in ``nodes`` order (``dofs_per_node`` each), and
return dense local blocks; the TLISMNI core scatters them into the global sparse system:

    C(q, t) = 0                                   position level    (Newton, eq. 18)
    C_q q̇ = −C_t                                  velocity level    (eq. 19)
    C_q q̈ = Q_c,  Q_c = −(C_q q̇)_q q̇ − 2 C_qt q̇ − C_tt     acceleration level (eq. 17)

so that d²C/dt² = C_q q̈ − Q_c along any motion q(t).

Two algebraic shapes cover every joint family of this package, and each gets its derivatives
in closed form once, here:

* ``AffineConstraint``: C = B(t) q − g(t). Then C_q = B, C_t = Ḃ q − ġ,
  Q_c = −2 Ḃ q̇ − B̈ q + g̈ and no Hessian (pins, spherical joints, sliders, rigid attachments,
  prescribed motion, the crank driver, and the ground-axis part of a revolute joint).
* ``BilinearConstraint``: C_k = (P_k q)·(R_k q) − c_k with constant selectors P_k, R_k (d × n_sub).
  Then C_q,k = (P_k q)ᵀ R_k + (R_k q)ᵀ P_k, C_t = 0, Q_c,k = −2 (P_k q̇)·(R_k q̇) and the
  constant Hessian P_kᵀR_k + R_kᵀP_k (orthonormality of a reference node, the axis part of a
  node-to-node revolute joint).

A joint of another shape implements the five methods itself (e.g. `distance`).

Node-local linear maps use the *selector* S(c) = cᵀ ⊗ I_d (d × dofs_per_node) with one
coefficient per node vector: c = (1, ū) gives the material point r + A ū of a rigid frame
A = [r_x r_y r_z] (exact for a reference node, the first-order Taylor point of an ANCF node),
c = (0, ā) gives the body-fixed direction A ā.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Constraint", "AffineConstraint", "BilinearConstraint", "ConstraintStack",
           "selector", "embed", "orthonormal_complement"]


def selector(dim, vectors_per_node, coeffs):
    """S = cᵀ ⊗ I_d (d, d·vectors_per_node): S q_node = Σ_k c_k e_k over the node vectors e_k.

    ``coeffs`` may be shorter than ``vectors_per_node`` (missing entries are zero).
    """
    c = np.zeros(vectors_per_node)
    coeffs = np.asarray(coeffs, dtype=np.float64).ravel()
    if coeffs.size > vectors_per_node:
        raise ValueError(f"{coeffs.size} node-vector coefficients for a node with "
                         f"{vectors_per_node} vectors")
    c[:coeffs.size] = coeffs
    return np.kron(c[None, :], np.eye(dim))


def embed(block, k, n_nodes, dofs_per_node):
    """Place a node-local block (rows, dofs_per_node) in node slot k of a (rows, n_sub) matrix."""
    block = np.atleast_2d(block)
    out = np.zeros((block.shape[0], n_nodes * dofs_per_node))
    out[:, k * dofs_per_node:(k + 1) * dofs_per_node] = block
    return out


def orthonormal_complement(u):
    """Unit vectors (d−1, d) orthogonal to u and to each other (u need not be unit)."""
    u = np.asarray(u, dtype=np.float64).ravel()
    n = np.linalg.norm(u)
    if n == 0.0:
        raise ValueError("a direction must be a non-zero vector")
    u = u / n
    if u.size == 2:
        return np.array([[-u[1], u[0]]])
    # complete with the coordinate axis least aligned with u (well conditioned)
    e = np.zeros(3)
    e[np.argmin(np.abs(u))] = 1.0
    n1 = np.cross(u, e)
    n1 /= np.linalg.norm(n1)
    return np.array([n1, np.cross(u, n1)])


class Constraint(ABC):
    """One joint: ``n_eq`` scalar equations on the coordinates of ``nodes`` (DESIGN §5).

    Attributes
    ----------
    name : str, the registry name of the joint family.
    dim : 2 (planar) or 3.
    nodes : tuple of global node ids; the sub-vector qs is their coordinates in this order.
    dofs_per_node : coordinates per node, d·(vectors per node); d(d+1) by default.
    n_eq : number of scalar equations.
    """

    name = "constraint"
    n_eq = 0

    def __init__(self, nodes, dim, dofs_per_node=None):
        dim = int(dim)
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim}")
        self.dim = dim
        self.nodes = tuple(int(n) for n in np.atleast_1d(nodes))
        dpn = dim * (dim + 1) if dofs_per_node is None else int(dofs_per_node)
        if dpn <= 0 or dpn % dim:
            raise ValueError(f"dofs_per_node = {dpn} is not a multiple of dim = {dim}")
        self.dofs_per_node = dpn
        self.vectors_per_node = dpn // dim

    # ---------------------------------------------------------------- layout
    @property
    def n_sub(self):
        """Length of the sub-vector qs."""
        return len(self.nodes) * self.dofs_per_node

    def coordinates(self, dofs_per_node=None):
        """Global coordinate indices (n_sub,) of qs, for node n at n·dofs_per_node."""
        dpn = self.dofs_per_node if dofs_per_node is None else int(dofs_per_node)
        if dpn != self.dofs_per_node:
            raise ValueError(f"{self.name}: built for {self.dofs_per_node} coordinates per node, "
                             f"the model has {dpn}")
        nodes = np.asarray(self.nodes, dtype=np.int64)
        return (nodes[:, None] * dpn + np.arange(dpn)).ravel()

    def _sub(self, qs):
        qs = np.asarray(qs, dtype=np.float64).ravel()
        if qs.size != self.n_sub:
            raise ValueError(f"{self.name}: sub-vector of length {qs.size}, expected {self.n_sub}")
        return qs

    def _point(self, k, u=None):
        """Selector (d, n_sub) of the point r + A ū of node slot k (ū = 0: the node position)."""
        c = np.concatenate([[1.0], np.zeros(0) if u is None else np.asarray(u, float).ravel()])
        return embed(selector(self.dim, self.vectors_per_node, c), k, len(self.nodes),
                     self.dofs_per_node)

    def _direction(self, k, a):
        """Selector (d, n_sub) of the body-fixed direction A ā of node slot k."""
        c = np.concatenate([[0.0], np.asarray(a, float).ravel()])
        return embed(selector(self.dim, self.vectors_per_node, c), k, len(self.nodes),
                     self.dofs_per_node)

    # ------------------------------------------------------------ equations
    @abstractmethod
    def C(self, qs, t=0.0):
        """Constraint functions (n_eq,)."""

    @abstractmethod
    def C_q(self, qs, t=0.0):
        """Jacobian ∂C/∂qs (n_eq, n_sub) (a dense local block of the sparse C_q)."""

    @abstractmethod
    def C_t(self, qs, t=0.0):
        """Partial time derivative ∂C/∂t (n_eq,); C_q q̇ = −C_t (eq. 19)."""

    @abstractmethod
    def Q_c(self, qs, qsdot, t=0.0):
        """Q_c = −(C_q q̇)_q q̇ − 2 C_qt q̇ − C_tt (n_eq,), so that C_q q̈ = Q_c (eq. 17)."""

    def hessians(self) -> list[tuple[int, np.ndarray]]:
        """[(row, ∂²C_row/∂qs²)] for the rows with a nonzero second derivative, each a constant
        (n_sub, n_sub) matrix (the Newton tangent of ts_alpha needs ∂(C_qᵀλ)/∂q); [] when C is
        affine in q. A constraint whose second derivative is not constant has none."""
        raise NotImplementedError(f"{self.name}: no closed-form (constant) Hessian")

    def __repr__(self):
        return f"{type(self).__name__}(nodes={self.nodes}, dim={self.dim}, n_eq={self.n_eq})"


class AffineConstraint(Constraint):
    """C = B(t) qs − g(t). Subclasses set ``self.B`` (constant) and ``self.g`` (constant), or
    override ``B_of``/``g_of`` returning (value, first, second time derivative)."""

    B = None
    g = None

    def B_of(self, t):
        """(B, Ḃ, B̈) at time t."""
        z = np.zeros_like(self.B)
        return self.B, z, z

    def g_of(self, t):
        """(g, ġ, g̈) at time t."""
        g = np.zeros(self.n_eq) if self.g is None else self.g
        z = np.zeros(self.n_eq)
        return g, z, z

    def C(self, qs, t=0.0):
        B, _, _ = self.B_of(t)
        return B @ self._sub(qs) - self.g_of(t)[0]

    def C_q(self, qs, t=0.0):
        return self.B_of(t)[0].copy()

    def C_t(self, qs, t=0.0):
        _, Bd, _ = self.B_of(t)
        return Bd @ self._sub(qs) - self.g_of(t)[1]

    def Q_c(self, qs, qsdot, t=0.0):
        _, Bd, Bdd = self.B_of(t)
        return -2.0 * (Bd @ self._sub(qsdot)) - Bdd @ self._sub(qs) + self.g_of(t)[2]

    def hessians(self):
        """Affine in q: no second derivative."""
        return []


class BilinearConstraint(Constraint):
    """C_k = (P_k qs)·(R_k qs) − c_k with selectors P, R (n_eq, d, n_sub) and constants c."""

    P = None
    R = None
    c = None

    def C(self, qs, t=0.0):
        qs = self._sub(qs)
        return np.einsum("ki,ki->k", self.P @ qs, self.R @ qs) - self.c

    def C_q(self, qs, t=0.0):
        qs = self._sub(qs)
        return (np.einsum("ki,kij->kj", self.P @ qs, self.R)
                + np.einsum("ki,kij->kj", self.R @ qs, self.P))

    def C_t(self, qs, t=0.0):
        return np.zeros(self.n_eq)

    def Q_c(self, qs, qsdot, t=0.0):
        v = self._sub(qsdot)
        return -2.0 * np.einsum("ki,ki->k", self.P @ v, self.R @ v)

    def hessians(self):
        """∂²C_k/∂qs² = P_kᵀR_k + R_kᵀP_k, constant, for every row k."""
        H = np.einsum("kdi,kdj->kij", self.P, self.R)
        H = H + H.transpose(0, 2, 1)
        return [(k, H[k]) for k in range(self.n_eq)]


class ConstraintStack(Constraint):
    """Equations of several constraints on the same nodes, stacked in order (e.g. the position
    and axis parts of a revolute joint)."""

    def __init__(self, parts, nodes, dim, dofs_per_node=None):
        super().__init__(nodes, dim, dofs_per_node)
        for p in parts:
            if p.nodes != self.nodes or p.dofs_per_node != self.dofs_per_node:
                raise ValueError("stacked constraints must share nodes and layout")
        self.parts = tuple(parts)
        self.n_eq = sum(p.n_eq for p in parts)

    def C(self, qs, t=0.0):
        return np.concatenate([p.C(qs, t) for p in self.parts])

    def C_q(self, qs, t=0.0):
        return np.vstack([p.C_q(qs, t) for p in self.parts])

    def C_t(self, qs, t=0.0):
        return np.concatenate([p.C_t(qs, t) for p in self.parts])

    def Q_c(self, qs, qsdot, t=0.0):
        return np.concatenate([p.Q_c(qs, qsdot, t) for p in self.parts])

    def hessians(self):
        """The parts' Hessians, rows offset by the equations of the parts before them."""
        out, offset = [], 0
        for p in self.parts:
            out += [(offset + r, H) for r, H in p.hessians()]
            offset += p.n_eq
        return out
