"""Newton outer loops for the TLISMNI methods (``outer = "newton"``; beyond the paper).

The paper's outer loops (TLISMNI/HHT on the accelerations, TLISMNI/Adams on the corrector)
are fixed-point iterations with the constant mass matrix: no force derivatives, but they
contract only for h·ω_max ≲ 1 (ω_max: the highest frequency of the model). The paper avoided
force differentiation because its derivatives were numerical; ours are analytic and tested,
so the outer loop can be Newton's method. The inner loop (eqs. 18, 19, 17) is unchanged:
every iterate is a consistent state, constraints hold at all three levels.

Both outer loops solve a residual g(u) = 0 for an unknown u on every free coordinate
(TLISMNI/HHT: the accelerations a; TLISMNI/Adams: the velocities q̇) whose state moves as
δq = e_q δu, δq̇ = e_v δu, the physical acceleration ã (eq. 17) entering g. Linearizing
eq. 17 (M δã + C_qᵀδλ = −K δq − D δq̇, C_q δã = δQ_c − δC_q ã) and eliminating δã gives the
Newton system, sparse and with the layout of eq. 17:

    [ M̂                                     C_qᵀ ] [ δu ]   [ −c_a M g ]
    [ C_q − e_v Q_c,q̇ − e_q (Q_c,q − ∂(C_q ã)/∂q)   0  ] [ ν  ] = [ −C_q g   ]

    M̂ = c_a M + c_v ∂R/∂ė + ∂R/∂e + ∂(C_qᵀλ)/∂q,   c_a = 1/e_q,  c_v = e_v/e_q

(the lower row scaled like M̂ for conditioning). ∂(C_qᵀλ)/∂q and ∂(C_q ã)/∂q use the exact
constant Hessians of affine and bilinear joints; Q_c,q̇ = ∂Q_c/∂q̇ and Q_c,q = ∂Q_c/∂q are
closed-form (bilinear rows: −2 q̇ᵀH_k and 0; affine: −2Ḃ and −B̈).

* TLISMNI/HHT: g = a − [(1 + α) ã(a) − α ã_n] (the fixed-point residual of (H)) with the
  Newmark state q = … + βh² a, q̇ = … + γh a: e_q = (1 + α)βh², e_v = (1 + α)γh.
* TLISMNI/Adams: the corrector y = p + γ₀ f(y) (p: the known part of the Adams–Moulton sum,
  γ₀ its weight of f_{n+1}) with q = p_q + γ₀ q̇ enforced on the iterates, so
  g = q̇ − p_v − γ₀ ã(q, q̇): e_q = γ₀², e_v = γ₀.

Neglected (so the iteration is Newton up to these non-stiff terms): the change of the
dependent velocities that the inner loop's eq. 19 makes when the configuration moves. The
matrix is factored once per step and kept for its later iterations while the residual drops
at least fourfold per iteration (then refreshed): a modified Newton that needs one
factorization per step in the smooth case. It is a sparse direct solve sized to the system
(:mod:`.solvers`); MUMPS (pivoting) when the mass matrix may be singular.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from ..constraints.base import AffineConstraint, BilinearConstraint, ConstraintStack
from .index3 import augmented_mat, augmented_pattern, constraint_hessians
from .solvers import DirectSolver

INT = PETSc.IntType
REFRESH_RATIO = 0.25
"""Refresh the Newton matrix when ‖g‖ did not drop at least by this factor."""

__all__ = ["FUNCTIONAL_HINT", "OuterNewton", "acceleration_row_terms", "linearized_acceleration_rows"]

FUNCTIONAL_HINT = ("; the functional iteration converges only for steps h below about "
                   "1/omega_max: take a smaller dt, or outer = \"newton\" (not bounded)")
"""Appended to a functional outer loop's failure: the usual cause and the two fixes."""


def linearized_acceleration_rows(c, qs, qsdot, accs, t, e_v, e_q) -> np.ndarray:
    """−e_v ∂Q_c/∂q̇ − e_q (∂Q_c/∂q − ∂(C_q ã)/∂q) of one constraint (n_eq, n_sub) at the
    sub-vectors of q, q̇ and the physical accelerations ã (module docstring)."""
    if isinstance(c, ConstraintStack):
        return np.vstack([linearized_acceleration_rows(p, qs, qsdot, accs, t, e_v, e_q)
                          for p in c.parts])
    if isinstance(c, BilinearConstraint):
        out = np.zeros((c.n_eq, c.n_sub))
        for r, H in constraint_hessians(c):
            out[r] = 2.0 * e_v * (H @ qsdot) + e_q * (H @ accs)
        return out
    if isinstance(c, AffineConstraint):
        _, Bd, Bdd = c.B_of(t)
        return 2.0 * e_v * np.asarray(Bd, float) + e_q * np.asarray(Bdd, float)
    raise TypeError(f"outer Newton: {c!r} is neither affine nor bilinear")


def acceleration_row_terms(cs, t, qn, vn, an, e_v, e_q) -> np.ndarray:
    """The terms of :func:`linearized_acceleration_rows` for the local constraints of a
    ConstraintSet, in the COO order of ``cs.cq_values`` (zero for constant-affine joints)."""
    out = np.zeros_like(cs.cq_values)
    if not cs._general:
        return out
    sub, subv = cs._sub_all(qn), cs._sub_all(vn, rates=True)
    suba = cs._sub_all(an, rates=True)
    for k, o, size in cs._general:
        c = cs.constraints[k]
        out[o:o + size] = linearized_acceleration_rows(
            c, cs._sub(sub, k), cs._sub(subv, k), cs._sub(suba, k), t, e_v, e_q).ravel()
    return out



class OuterNewton:
    """The Newton matrix of a TLISMNI outer loop on the TLISMNI core ``core`` (module
    docstring). Options prefix ``<prefix>outer_``."""

    def __init__(self, core, prefix: str):
        self.core, self.model, self.cs = core, core.model, core.cs
        cs, model = self.cs, self.model
        self.no, self.mo = cs.n_owned, cs.m_owned
        N = cs.n + cs.m
        rows, cols, self.sl, self.G = augmented_pattern(model, cs)
        self.vals = np.zeros(rows.size)
        self.A = augmented_mat(model.comm, (self.no + self.mo, N), rows, cols)
        singular_mass = core.acceleration_solver == "augmented" or core.schur_fallbacks > 0
        self.solver = DirectSolver(self.A, prefix + "outer_", N,
                                   solver="mumps" if singular_mass else None)
        self._rhs = PETSc.Vec().createMPI((self.no + self.mo, N), comm=model.comm)
        self._sol = self._rhs.duplicate()
        self._w = model.create_vec()
        self._Mw = model.create_vec()
        self.assemblies = 0
        self.fresh = False
        self._last_norm = np.inf

    @property
    def factorizations(self) -> int:
        return self.solver.factorizations

    def new_step(self):
        """The next step starts: its first iteration assembles a fresh matrix."""
        self.fresh = False
        self._last_norm = np.inf

    def assemble(self, st, e_v: float, e_q: float):
        """The Newton matrix at the consistent state ``st`` (the last inner-loop state)."""
        cs, vals, sl = self.cs, self.vals, self.sl
        c_a, c_v = 1.0 / e_q, e_v / e_q
        vals[sl["model"]] = self.model.jacobian_values(st.t, st.q, st.qdot, c_v, c_a)
        if cs.m:
            qn, vn, an = cs.gather(st.q), cs.gather(st.qdot), cs.gather(st.qddot)
            cs.update_cq(st.t, qn)
            lam = st.lam.getArray(readonly=True)
            s = c_a                                    # rows scaled like M̂ (conditioning)
            vals[sl["cqT"]] = s * cs.cq_values
            vals[sl["cq"]] = s * (cs.cq_values
                                  + acceleration_row_terms(cs, st.t, qn, vn, an, e_v, e_q))
            vals[sl["hess"]] = self.G @ lam
        self.A.setValuesCOO(vals)                      # assembles
        self.assemblies += 1
        self.fresh = True

    def correction(self, st, g: np.ndarray, g_norm: float, e_v: float, e_q: float) -> np.ndarray:
        """The Newton correction δu (owned free entries) for the residual g (every owned
        free coordinate) at the inner-loop state ``st``. Collective; raises LinAlgError if the
        solve fails."""
        if not self.fresh or g_norm > REFRESH_RATIO * self._last_norm:
            self.assemble(st, e_v, e_q)
        self._last_norm = g_norm
        cs = self.cs
        c_a = 1.0 / e_q
        self._w.setArray(g)
        self.model.mass.mat.mult(self._w, self._Mw)
        rhs = self._rhs.getArray()
        rhs[:self.no] = -c_a * self._Mw.getArray(readonly=True)
        rhs[self.no:] = -c_a * cs.cq_mult(cs.gather(g)) if cs.m else 0.0
        self._rhs.stateIncrease()
        if not self.solver.solve(self._rhs, self._sol):
            raise np.linalg.LinAlgError(f"Newton matrix of the outer loop: {self.solver.failure}")
        return self._sol.getArray(readonly=True)[:self.no].copy()

    def destroy(self):
        for o in (self.solver, self.A, self._rhs, self._sol, self._w, self._Mw):
            o.destroy()
