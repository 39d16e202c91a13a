"""The equations handed to TS ALPHA2: unconstrained motion, and the index-3 constrained DAE.

**Unconstrained scenes** (:class:`MotionEquations`; clamps are eliminated coordinates): the
unknowns are the free coordinates, I2Function = M A + R(U, V, t) and I2Jacobian =
∂R/∂e + shift_v ∂R/∂ė + shift_a M.

**Constrained scenes** (:class:`Index3Equations`; paper §6.2, DESIGN §5, §7): an index-3 DAE
on the augmented unknowns U = [q; μ] (μ: scaled multipliers), laid out per rank as its
owned free coordinates followed by its owned constraint rows (the layout of
:meth:`ConstraintSet.augmented_eq <ancf_petsc.assembly.constraint_set.ConstraintSet.augmented_eq>`,
shared with the TLISMNI core). ALPHA2 solves for the end-of-step state X1 and evaluates the
residual at the blended state X_a = X0 + α(X1 − X0) (α = α_f; 1 in its start-up half steps).
With the step's row scale s = 1/(β h²) (h the step being attempted), the multipliers are
λ_{n+1} = s μ_{n+1} and the blended constraint force uses the accepted λ_n of the previous
step, exactly as every other force is blended:

    q rows:  M A_q + R(U_q, V_q, t) + C_q(U_q, t)ᵀ λ_a,
             λ_a = (1 − α) λ_n + α λ_{n+1} = (1 − α) λ_n + s (U_μ − (1 − α) μ_0)
    μ rows:  s C(q_{n+1}, t_{n+1}),
             q_{n+1} = X0_q + (U_q − X0_q)/α,  t_{n+1} = t + (1 − α) h

so the constraints hold at the *end* of every step (DESIGN §7 pitfall). Rows *and*
multipliers are scaled by s, as Bottasso, Bauchau & Cardona (2008) do for index-3 DAEs:
every block of the tangent is then O(1/h²) like M shift_a, and a Newton update of μ is the
round-off of a force times βh², so SNES's step test (newton_stol) ends the iteration at the
round-off floor of a stiff model (E = 2e11: ‖F‖ stalls near 1e-7 N). The scale follows the
step being attempted (a shorter step after a rejection, a longer one from the error
control); λ_n, kept by the equations, does not depend on it. The tangent is one AIJ matrix
on the COO pattern [model pattern + ∂(C_qᵀλ)/∂q | s C_qᵀ ; (s/α) C_q | 0 (diagonal kept)],
refilled with ``setValuesCOO``. ∂(C_qᵀλ)/∂q is exact: every joint family is affine (zero) or
bilinear (constant Σ_r λ_r (P_rᵀR_r + R_rᵀP_r), constraints/base.py), precomputed as a sparse
map λ ↦ values. Newton therefore converges quadratically (2–4 SNES iterations per step).
Initial values: the TLISMNI core's consistent state at t = 0 (eqs. 18, 19, 17),
U0 = [q0; λ0/s], V0 = [q̇0; 0]. The μ entries of ALPHA2's V and A are Newmark by-products
that no equation uses. Velocity-level constraints are not enforced (index 3): C_q q̇ + C_t
is O(h²), e.g. 1.2e-3 m/s for the rigid pendulum of the tests at h = 0.01 s; C itself is at
round-off.

PETSc facts this relies on (src/ts/impls/implicit/alpha/alpha2.c of PETSc 3.26.1):

* TSAlpha_StageTime: stage time t_n + α_f h, shift_V = γ/(hβ), shift_A = α_m/(α_f h² β),
  scale_F = 1/α_f.
* TSAlpha_StageVecs: the SNES unknown is X1, the *end-of-step* state; X_a = X0 + α_f(X1 −
  X0), V_a, A_a likewise (with α_m for A).
* SNES function = scale_F · I2Function(t_a, X_a, V_a, A_a); SNES Jacobian =
  I2Jacobian(t_a, X_a, V_a, A_a, shift_V, shift_A) unscaled. This is dF/dX1 exactly when the
  I2Jacobian returns ∂F/∂U + shift_v ∂F/∂V + shift_a ∂F/∂A at the blended arguments; hence
  the μ rows' block is C_q(q_{n+1})/α times the row scale.
* TSAlpha_Restart (the first step): two half steps (TS time step h/2) with (α_m, α_f, γ, β)
  = (1, 1, 1, ½), stage times t_n + h/2 and t_n + h, the second starting from the first
  one's result. A pre-step hook would give the wrong X0 (second half step) and the wrong α,
  and petsc4py 3.26 binds neither TSSetPreStage nor TSAlpha2SetPredictor: X0 is taken from
  the SNES initial-guess callback (called on the SNES unknown before every solve, which
  ALPHA2's same-state predictor has just set to the stage's X0); α follows from the stage
  time, (t − t_n)/h_TS ∈ {α_f, 1, 2} ↦ α = α_f, 1, 1 (else an error).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
from numba import njit
from petsc4py import PETSc

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from ..assembly.constraint_set import ConstraintSet

INT = PETSc.IntType
EPS = float(np.finfo(float).eps)

__all__ = ["MotionEquations", "Index3Equations", "constraint_hessians", "hessian_map",
           "position_mask"]


def constraint_hessians(c) -> list:
    """[(row, ∂²C_row/∂qs²)] of one constraint over its sub-vector qs (``Constraint.hessians``:
    none for an affine constraint, constant P_rᵀR_r + R_rᵀP_r for a bilinear one)."""
    try:
        return c.hessians()
    except NotImplementedError as e:
        raise TypeError(f"ts_alpha: {e}; the Newton tangent needs the second derivative of "
                        "the constraint equations in closed form") from None


def hessian_map(cs: ConstraintSet):
    """COO (rows, cols) over free equations of ∂(C_qᵀλ)/∂q for the local constraints and the
    sparse map G (entries × m_owned) with values = G @ λ_owned."""
    rows, cols, gi, gj, gv = [], [], [], [], []
    n = 0
    for k in cs.local:
        parts = constraint_hessians(cs.constraints[k])
        if not parts:
            continue
        I, J = np.meshgrid(cs.eqs[k], cs.eqs[k], indexing="ij")
        keep = (I >= 0) & (J >= 0)                      # eliminated coordinates dropped
        ne = int(keep.sum())
        rows.append(I[keep])
        cols.append(J[keep])
        for r, H in parts:
            gi.append(n + np.arange(ne))
            gj.append(np.full(ne, cs.row_start[k] + r - cs.mstart))
            gv.append(H[keep])
        n += ne
    G = scipy.sparse.csr_matrix((_cat(gv, float), (_cat(gi), _cat(gj))), shape=(n, cs.m_owned))
    return _cat(rows), _cat(cols), G


@njit(cache=True)
def constant_constraint_rows(u, x0, lam_n, s, alpha, B, c, fq, F):
    """The index-3 residual's constraint parts for constant affine constraints C = B q − c
    (one rank, B dense over the free coordinates): F[:n] = fq + Bᵀ λ_a with
    λ_a = (1 − α) λ_n + s (μ_a − (1 − α) μ_0), and F[n:] = s C(q_{n+1}),
    q_{n+1} = x0_q + (u_q − x0_q)/α (module docstring). Also returns λ_a."""
    m, n = B.shape
    lam = np.empty(m)
    for r in range(m):
        lam[r] = (1.0 - alpha) * lam_n[r] + s * (u[n + r] - (1.0 - alpha) * x0[n + r])
    for k in range(n):
        acc = fq[k]
        for r in range(m):
            acc += B[r, k] * lam[r]
        F[k] = acc
    for r in range(m):
        acc = -c[r]
        for k in range(n):
            acc += B[r, k] * (x0[k] + (u[k] - x0[k]) / alpha)
        F[n + r] = s * acc
    return lam


def augmented_pattern(model, cs: ConstraintSet):
    """COO pattern of the augmented tangent [[K + ∂(C_qᵀλ)/∂q, C_qᵀ], [C_q, 0]] in the
    augmented layout: (rows, cols, slices {"model", "diag", "cqT", "cq", "hess"} of the value
    array, the Hessian map G with hess values = G @ λ). Shared by the index-3 equations, the
    outer Newton loops and constrained statics."""
    mi, mj = model.dofmap.coo_pattern()
    d = np.arange(cs.mstart, cs.mend)
    hi, hj, G = hessian_map(cs)
    ae, ar = cs.augmented_eq, cs.augmented_row
    ci, cj = ar(cs.coo_i), ae(cs.coo_j)
    blocks = [(ae(mi), ae(mj)), (ar(d), ar(d)), (cj, ci), (ci, cj), (ae(hi), ae(hj))]
    sizes = np.cumsum([0] + [b[0].size for b in blocks])
    sl = {k: slice(sizes[i], sizes[i + 1])
          for i, k in enumerate(("model", "diag", "cqT", "cq", "hess"))}
    rows, cols = (np.concatenate([b[i] for b in blocks]).astype(INT) for i in (0, 1))
    return rows, cols, sl, G


def augmented_mat(comm, shape, rows, cols) -> PETSc.Mat:
    """An AIJ matrix of ``shape`` ((local, global) rows and columns) preallocated by COO."""
    A = PETSc.Mat().create(comm=comm)
    A.setSizes((shape, shape))
    A.setType(PETSc.Mat.Type.AIJ)
    A.setPreallocationCOO(rows, cols)
    return A


def _cat(arrays, dtype=np.int64):
    return np.concatenate(arrays).astype(dtype) if arrays else np.zeros(0, dtype)


def position_mask(model) -> np.ndarray:
    """Boolean mask of the owned free coordinates that locate material points: the position
    vectors r of the ANCF nodes (not their gradients, which carry the cross-section and
    strain modes) and every coordinate of a rigid body's reference node (its position and
    frame vectors: the frame is what moves the body's points)."""
    dm = model.dofmap
    keep = dm.global_ldofs % dm.dofs_per_node < dm.vdim
    for name in dm.node_block_names:
        ld = dm.blocks[name].ldofs
        keep[ld.ravel()] = True
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    mask = np.zeros(dm.n_owned, dtype=bool)
    mask[dm.eq_loc[owned] - dm.rstart] = keep[owned]
    return mask


class MotionEquations:
    """M A + R(U, V, t) = 0 over the free coordinates (unconstrained scenes)."""

    def __init__(self, model):
        self.model = model
        self.no = model.dofmap.n_owned
        self.M = model.mass.mat

    def create_vec(self) -> PETSc.Vec:
        return self.model.create_vec()

    def create_mat(self) -> PETSc.Mat:
        return self.model.create_mat()

    def initial(self, st, h: float):
        """(U0, V0) from a consistent state (q, q̇)."""
        return st.q.copy(), st.qdot.copy()

    def attach(self, ts, params):
        self.ts, self.params = ts, params

    def function(self, ts, t, U, V, A, F):
        self.model.residual(t, U, V, F)
        self.M.multAdd(A, F, F)

    def jacobian(self, ts, t, U, V, A, shift_v, shift_a, J, P):
        self.model.jacobian(t, U, V, shift_v, shift_a, P)
        if J != P:
            J.assemble()

    def accepted(self, X):
        """Bookkeeping after an accepted step (nothing to keep here)."""

    def split(self, U: PETSc.Vec, q: PETSc.Vec) -> PETSc.Vec:
        U.copy(q)
        return q

    def destroy(self):
        self.ts = None


class Index3Equations:
    """Residual and tangent of the augmented index-3 system for ALPHA2 (module docstring).

    :meth:`attach` (the TS and its checked parameters) comes before the solve;
    :meth:`accepted` after every accepted step (it keeps λ_n).
    """

    def __init__(self, model):
        self.model = model
        self.cs = cs = ConstraintSet(model, model.constraints)
        self.M = model.mass.mat
        self.no, self.mo = cs.n_owned, cs.m_owned
        self.shape = (self.no + self.mo, cs.n + cs.m)
        rows, cols, self.sl, self.G = augmented_pattern(model, cs)
        self.coo = (rows, cols)
        self.vals = np.zeros(rows.size)
        self.q, self.v, self.a, self.fq = (model.create_vec() for _ in range(4))
        self.ts = self.params = self._stage = None
        self.lam_n = np.zeros(self.mo)        # accepted multipliers λ_n (owned rows)
        self._key = None
        # one rank and constant C_q: the constraint parts by one kernel, C_q blocks kept
        self._constant = None
        if model.comm.getSize() == 1 and cs.cq_constant and cs.m:
            i, j, v = cs.cq_triples()
            B = np.zeros((cs.m, cs.n))
            np.add.at(B, (i, j), v)
            self._constant = (np.ascontiguousarray(B),
                              -cs.c_values(0.0, np.zeros(cs.need.size)).copy())
        self._blocks_at = None

    # ------------------------------------------------------------------ vectors and matrix
    def create_vec(self) -> PETSc.Vec:
        v = PETSc.Vec().createMPI(self.shape, comm=self.model.comm)
        v.set(0.0)
        return v

    def create_mat(self) -> PETSc.Mat:
        return augmented_mat(self.model.comm, self.shape, *self.coo)

    def scale(self, h: float) -> float:
        """Row and multiplier scale s = 1/(β h²) of a step h."""
        return 1.0 / (self.params["beta"] * h * h)

    def initial(self, st, h: float):
        """(U0, V0) = ([q0; λ0/s], [q̇0; 0]) from the consistent state at t = 0 and the
        first step h; λ_n = λ0."""
        self.lam_n = st.lam.getArray(readonly=True).copy()
        U, V = self.create_vec(), self.create_vec()
        U.setArray(np.concatenate([st.q.getArray(readonly=True), self.lam_n / self.scale(h)]))
        V.setArray(np.concatenate([st.qdot.getArray(readonly=True), np.zeros(self.mo)]))
        return U, V

    def split(self, U: PETSc.Vec, q: PETSc.Vec) -> PETSc.Vec:
        """Copy the owned free coordinates of U into q."""
        q.setArray(U.getArray(readonly=True)[:self.no])
        return q

    def accepted(self, X: PETSc.Vec):
        """After an accepted step: λ_{n+1} = s μ_{n+1} becomes λ_n (s of the step's last
        stage: a start-up half step for the first step)."""
        self.lam_n = self.scale(self._stage[1]) * X.getArray(readonly=True)[self.no:]

    # ------------------------------------------------------------------ stages
    def attach(self, ts: PETSc.TS, params: dict):
        """Use ALPHA2's checked parameters; record each stage's X0 from the SNES initial guess."""
        self.ts, self.params = ts, params
        ts.getSNES().setInitialGuess(self._initial_guess)

    def _initial_guess(self, snes, X):
        self._stage = (self.ts.getTime(), self.ts.getTimeStep(),
                       X.getArray(readonly=True).copy())
        self._key = None

    def stage(self, t: float):
        """(α, t_{n+1}, X0 (owned, augmented), h of the stage) of the stage at time t."""
        if self._stage is None:
            raise RuntimeError("ts_alpha: residual evaluated before any SNES initial guess")
        t0, h, x0 = self._stage
        s = (t - t0) / h
        tol = 1e-6 + 64 * EPS * abs(t) / h
        af = self.params["alpha_f"]
        for c, alpha in ((af, af), (1.0, 1.0), (2.0, 1.0)):
            if abs(s - c) <= tol:
                return alpha, t + (1.0 - alpha) * h, x0, h
        raise RuntimeError(f"ts_alpha: stage time {t!r} = t_n + {s!r} h (t_n = {t0!r}, h = {h!r}) "
                           f"is not an ALPHA2 stage (alpha_f = {af})")

    def _load(self, t, U, V):
        """q, q̇ (blended), λ_a, the need values at q_a and at q_{n+1}, C_q at q_a; cached
        for the Jacobian that follows a function evaluation at the same U."""
        key = (U.handle, U.stateGet(), V.stateGet(), t)
        if key == self._key:
            return self._loaded
        alpha, t1, x0, h = self.stage(t)
        cs, no = self.cs, self.no
        u = U.getArray(readonly=True)
        s = self.scale(h)
        self.q.setArray(u[:no])
        self.v.setArray(V.getArray(readonly=True)[:no])
        lam_a = (1.0 - alpha) * self.lam_n + s * (u[no:] - (1.0 - alpha) * x0[no:])
        qn_a = cs.gather(self.q)
        q1 = x0[:no] + (u[:no] - x0[:no]) / alpha
        qn_1 = cs.gather(q1)
        self._loaded = (alpha, t1, s, lam_a, qn_a, qn_1)
        self._key = key
        return self._loaded

    # ------------------------------------------------------------------ callbacks
    def function(self, ts, t, U, V, A, F):
        if self._constant is not None:
            return self._constant_function(t, U, V, A, F)
        alpha, t1, s, lam_a, qn_a, qn_1 = self._load(t, U, V)
        m, cs, no = self.model, self.cs, self.no
        self.a.setArray(A.getArray(readonly=True)[:no])
        m.residual(t, self.q, self.v, self.fq)
        self.M.multAdd(self.a, self.fq, self.fq)
        cs.update_cq(t, qn_a)
        cs.cqT_mult_add(lam_a, self.fq)
        C1 = cs.c_values(t1, qn_1)
        f = F.getArray()
        f[:no] = self.fq.getArray(readonly=True)
        f[no:] = s * C1
        F.stateIncrease()                               # written through a view

    def _constant_function(self, t, U, V, A, F):
        """The residual for constant affine constraints on one rank: the model residual and
        one kernel for the constraint parts (:func:`constant_constraint_rows`)."""
        alpha, _, x0, h = self.stage(t)
        no = self.no
        u = U.getArray(readonly=True)
        self.q.setArray(u[:no])
        self.v.setArray(V.getArray(readonly=True)[:no])
        self.a.setArray(A.getArray(readonly=True)[:no])
        self.model.residual(t, self.q, self.v, self.fq)
        self.M.multAdd(self.a, self.fq, self.fq)
        B, c = self._constant
        self._lam_a = constant_constraint_rows(u, x0, self.lam_n, self.scale(h), alpha, B, c,
                                               self.fq.getArray(readonly=True), F.getArray())
        F.stateIncrease()                               # written through a view
        self._key = None

    def jacobian(self, ts, t, U, V, A, shift_v, shift_a, J, P):
        if self._constant is not None:
            return self._constant_jacobian(t, U, V, shift_v, shift_a, J, P)
        alpha, t1, s, lam_a, qn_a, qn_1 = self._load(t, U, V)
        m, cs, vals, sl = self.model, self.cs, self.vals, self.sl
        vals[sl["model"]] = m.jacobian_values(t, self.q, self.v, shift_v, shift_a)
        cs.update_cq(t, qn_a)
        vals[sl["cqT"]] = s * cs.cq_values
        vals[sl["hess"]] = self.G @ lam_a
        cs.update_cq(t1, qn_1)
        vals[sl["cq"]] = (s / alpha) * cs.cq_values
        P.setValuesCOO(vals)                           # assembles
        if J != P:
            J.assemble()

    def _constant_jacobian(self, t, U, V, shift_v, shift_a, J, P):
        """The tangent for constant C_q: the model's values; the C_q blocks change only with
        the stage's (s, α), the Hessian block is empty (affine constraints)."""
        alpha, _, _, h = self.stage(t)
        vals, sl, no = self.vals, self.sl, self.no
        self.q.setArray(U.getArray(readonly=True)[:no])
        self.v.setArray(V.getArray(readonly=True)[:no])
        vals[sl["model"]] = self.model.jacobian_values(t, self.q, self.v, shift_v, shift_a)
        s = self.scale(h)
        if self._blocks_at != (s, alpha):
            cq = self.cs.cq_values
            vals[sl["cqT"]] = s * cq
            vals[sl["cq"]] = (s / alpha) * cq
            self._blocks_at = (s, alpha)
        P.setValuesCOO(vals)                           # assembles
        if J != P:
            J.assemble()

    def destroy(self):
        for o in (self.q, self.v, self.a, self.fq):
            o.destroy()
        self.cs.destroy()
        self.ts = None
