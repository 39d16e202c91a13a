"""Newton outer loops for the TLISMNI methods (``outer = "newton"``; beyond the paper).

The paper's outer loops (TLISMNI/HHT on the accelerations, TLISMNI/Adams on the corrector)
are fixed-point iterations with the constant mass matrix: no force derivatives, but they
contract only for h·ω_max ≲ 1 (ω_max: the highest frequency of the model). The paper avoided
force differentiation because its derivatives were numerical; ours are analytic and tested,
so the outer loop can be Newton's method. The inner loop (eqs. 18, 19, 17) is unchanged:
every iterate is a consistent state, constraints hold at all three levels.

Both outer loops solve a residual g on the independent entries whose linearization is a
reduced mass-damping-stiffness operator. With V = [I; −C_qd⁻¹C_qi] (independent
perturbations lifted onto the constraint manifold) the Newton correction δ of the unknown
(HHT: the accelerations a; Adams: the velocities q̇) solves

    Vᵀ M̂ V δ_i = −Vᵀ M V g_i,      M̂ = c_a M + c_v ∂R/∂ė + ∂R/∂e + ∂(C_qᵀλ)/∂q,

which is the augmented sparse system (λ eliminated because C_q V = 0)

    [ M̂    C_qᵀ ] [ δ ]   [ −c_a M w ]          w = V g_i: the residual's independent
    [ C_q   0   ] [ ν ] = [    0     ]          entries lifted by eq. 19's algebra.

* TLISMNI/HHT: g = a − [(1 + α) ã(a) − α ã_n] (the fixed-point residual of (H)), the Newmark
  state moving with a as q = … + βh² a, q̇ = … + γh a: c_a = 1/((1 + α)βh²),
  c_v = γ/(βh).
* TLISMNI/Adams: the corrector y = p + γ₀ f(y) (p: the known part of the Adams–Moulton sum,
  γ₀ its weight of f_{n+1}) with q = p_q + γ₀ q̇ enforced on the iterates, so
  g = q̇ − p_v − γ₀ ã(q, q̇): c_a = 1/γ₀², c_v = 1/γ₀.

Neglected in the tangent (so the iteration is Newton up to non-stiff terms): the derivative
of the dependent velocities with respect to the configuration and of Q_c (velocity-squared
terms). ∂(C_qᵀλ)/∂q is exact (constant Hessians of affine and bilinear joints). The matrix
is factored once per step and kept for its later iterations while the residual drops at
least fourfold per iteration (then refreshed): a modified Newton that needs one
factorization per step in the smooth case. It is a sparse direct solve sized to the system
(:mod:`.solvers`); MUMPS (pivoting) when the mass matrix may be singular.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .index3 import hessian_map
from .solvers import DirectSolver

INT = PETSc.IntType
REFRESH_RATIO = 0.25
"""Refresh the Newton matrix when ‖g‖ did not drop at least by this factor."""

__all__ = ["OuterNewton"]


class OuterNewton:
    """The Newton matrix of a TLISMNI outer loop on the TLISMNI core ``core`` (module
    docstring). Options prefix ``<prefix>outer_``."""

    def __init__(self, core, prefix: str):
        self.core, self.model, self.cs = core, core.model, core.cs
        cs, model = self.cs, self.model
        self.no, self.mo = cs.n_owned, cs.m_owned
        N = cs.n + cs.m
        mi, mj = model.dofmap.coo_pattern()
        d = np.arange(cs.mstart, cs.mend)
        hi, hj, self.G = hessian_map(cs)
        ae, ar = cs.augmented_eq, cs.augmented_row
        ci, cj = ar(cs.coo_i), ae(cs.coo_j)
        blocks = [(ae(mi), ae(mj)), (ar(d), ar(d)), (cj, ci), (ci, cj), (ae(hi), ae(hj))]
        sizes = np.cumsum([0] + [b[0].size for b in blocks])
        self.sl = {k: slice(sizes[i], sizes[i + 1])
                   for i, k in enumerate(("model", "diag", "cqT", "cq", "hess"))}
        self.vals = np.zeros(sizes[-1])
        self.A = PETSc.Mat().create(comm=model.comm)
        self.A.setSizes(((self.no + self.mo, N), (self.no + self.mo, N)))
        self.A.setType(PETSc.Mat.Type.AIJ)
        self.A.setPreallocationCOO(*(np.concatenate([b[i] for b in blocks]).astype(INT)
                                     for i in (0, 1)))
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

    def assemble(self, st, c_a: float, c_v: float):
        """M̂ and C_q at the consistent state ``st`` (the last inner-loop state)."""
        cs, vals, sl = self.cs, self.vals, self.sl
        vals[sl["model"]] = self.model.jacobian_values(st.t, st.q, st.qdot, c_v, c_a)
        if cs.m:
            cs.update_cq(st.t, cs.gather(st.q))
            lam = st.lam.getArray(readonly=True)
            s = c_a                                    # rows scaled like M̂ (conditioning)
            vals[sl["cqT"]] = s * cs.cq_values
            vals[sl["cq"]] = s * cs.cq_values
            vals[sl["hess"]] = self.G @ lam
        self.A.setValuesCOO(vals)
        self.A.assemble()
        self.assemblies += 1
        self.fresh = True

    def lift(self, g: np.ndarray) -> np.ndarray:
        """w = V g_i: the independent entries of g, dependent ones from C_q w = 0 (eq. 19's
        algebra at the current C_q)."""
        core, cs = self.core, self.cs
        w = g * core._indep_owned
        if cs.m:
            x = core.algebra.dependent_solve(-cs.cq_mult(cs.gather(w)))
            if x is None:
                raise np.linalg.LinAlgError("dependent block C_qd is singular")
            w = w + x
        return w

    def correction(self, st, g: np.ndarray, g_norm: float, c_a: float, c_v: float) -> np.ndarray:
        """The Newton correction δ (owned free entries; C_q δ = 0) for the residual g at the
        inner-loop state ``st``. Collective; raises LinAlgError if the solve fails."""
        if not self.fresh or g_norm > REFRESH_RATIO * self._last_norm:
            self.assemble(st, c_a, c_v)
        self._last_norm = g_norm
        w = self.lift(g)
        self._w.setArray(w)
        self.model.mass.mat.mult(self._w, self._Mw)
        rhs = self._rhs.getArray()
        rhs[:self.no] = -c_a * self._Mw.getArray(readonly=True)
        rhs[self.no:] = 0.0
        self._rhs.stateIncrease()
        if not self.solver.solve(self._rhs, self._sol):
            raise np.linalg.LinAlgError(f"Newton matrix of the outer loop: {self.solver.failure}")
        return self._sol.getArray(readonly=True)[:self.no].copy()

    def destroy(self):
        for o in (self.solver, self.A, self._rhs, self._sol, self._w, self._Mw):
            o.destroy()
