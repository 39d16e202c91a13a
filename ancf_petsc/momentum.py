"""Linear and angular momentum of a run (``[output] momentum = true``), about the origin.

Every ANCF body interpolates its position field with scalar shape functions and vector nodal
coordinates, r(x) = Σ_a N_a(x) e_a (a runs over the node vectors: positions r and gradients
r_x, r_y, r_z; a rigid body's reference node is the same with N = (1, ū), DESIGN §1), so the
constant mass matrix is M = M̄ ⊗ I_d with M̄_ab = ∫ρ N_a N_b dV (DESIGN §3,
:mod:`.assembly.mass`). Hence, exactly for the interpolated body (any motion, not only
rigid):

    linear     P = ∫ρ ṙ dV = Σ_a (∫ρ N_a dV) ė_a = Σ_{b position} (M̄ ė)_b
    angular    L = ∫ρ r × ṙ dV = Σ_ab M̄_ab e_a × ė_b = Σ_a e_a × (M̄ ė)_a      (about 0)

(P: the position shape functions sum to one, Σ_b c_b N_b = 1 with c_b = 1 on the position
vectors and 0 on the gradients, so ∫ρ N_a = (M̄ c)_a.) Both are summed over the element and
node blocks of the mass matrix, point masses lumped on a node included; eliminated
(clamped) coordinates take part with their fixed values and zero rates. Planar scenes
(d = 2) give P = (P_x, P_y) and the z component L_z.

Balance. With objective internal forces (elastic and Navier–Stokes or Kelvin–Voigt damping,
both functions of C and Ċ only), Σ_a e_a × Q_a = 0: the forces do no work on an
infinitesimal rotation of the whole state, δe_a = ω × e_a. Then dL/dt = Σ e_a × Q_ext,a − the
constraint reactions' moment: a free body keeps L and P, whatever its deformation. The
implicit midpoint rule keeps both bilinear invariants exactly; generalized-α with ρ∞ = 1
(α_m = α_f = ½, γ = ½, β = ¼) is that rule on (e, ė), so a free run keeps L to the Newton
tolerance (tests/test_momentum.py measures it).

Units kg·m/s and kg·m²/s; the values are identical on every rank (one Allreduce per call).
The rigid-body formula is :func:`.constraints.reference_node.angular_momentum`, here summed
over whole models.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SERIES", "MomentumAccount", "block_momentum"]

SERIES: dict[str, tuple[str, str]] = {
    "linear": ("kg m/s", "linear momentum P = integral of rho dr/dt dV (global axes)"),
    "angular": ("kg m^2/s", "angular momentum L = integral of rho r x dr/dt dV about the "
                            "origin (planar scenes: the z component)"),
}
"""The series of ``/momentum``: (unit, description)."""


def block_momentum(mbar: np.ndarray, E: np.ndarray, V: np.ndarray,
                   vectors_per_node: int) -> tuple[np.ndarray, np.ndarray]:
    """(P, L) of one block: ``mbar`` (n, na, na) element matrices M̄, ``E``, ``V`` (n, na, d)
    the node vectors and their rates in element order [node][vector]. L is (3,) in 3D, (1,)
    (the z component) in 2D."""
    MV = np.einsum("eab,ebi->eai", mbar, V)
    P = MV[:, ::vectors_per_node].sum(axis=(0, 1))
    if E.shape[2] == 2:
        L = np.array([np.sum(E[..., 0] * MV[..., 1] - E[..., 1] * MV[..., 0])])
    else:
        L = np.cross(E, MV).sum(axis=(0, 1))
    return P, L


class MomentumAccount:
    """Momenta of ``model``: ``account(t, x, v)`` returns {"linear": P (d,), "angular": L (3,)
    or (1,)} (:data:`SERIES`), the same on every rank. Collective."""

    def __init__(self, model):
        self.model = model
        dm = model.dofmap
        self.vdim, self.vpn = dm.vdim, dm.vectors_per_node
        self.blocks = [(model.mass.mbar[name], dm.blocks[name].conn_nv)
                       for name in model.mass.mbar]
        self.columns = {"linear": ["x", "y", "z"][: self.vdim],
                        "angular": ["x", "y", "z"] if self.vdim == 3 else ["z"]}
        self._e = np.zeros(dm.n_local_dofs)
        self._edot = np.zeros(dm.n_local_dofs)
        self._zero = np.zeros(dm.n_local_dofs)
        c = np.zeros((dm.n_local_dofs // self.vdim, self.vdim))
        c[::self.vpn] = 1.0                   # the rigid translation mode per component
        m = sum(float(np.einsum("ea,eab,eb->", c[conn, 0], mbar, c[conn, 0]))
                for mbar, conn in self.blocks)
        self.total_mass = model.comm.tompi4py().allreduce(m)
        """m = cᵀ M̄ c, the model's mass (kg); P / m is the velocity of the mass centre."""

    def __call__(self, t: float, x, v) -> dict:
        dm, d = self.model.dofmap, self.vdim
        dm.gather(x, self.model.e_fixed_loc, self._e)
        if v is None:                                         # a static run: at rest
            self._edot[:] = 0.0
        else:
            dm.gather(v, self._zero, self._edot)
        e, edot = self._e.reshape(-1, d), self._edot.reshape(-1, d)
        nl = 3 if d == 3 else 1
        local = np.zeros(d + nl)
        for mbar, conn in self.blocks:
            P, L = block_momentum(mbar, e[conn], edot[conn], self.vpn)
            local[:d] += P
            local[d:] += L
        total = np.empty_like(local)
        self.model.comm.tompi4py().Allreduce(local, total)
        return {"linear": total[:d], "angular": total[d:]}
