"""The TLISMNI inner loop (paper §6.2–6.3, eqs. 17–19; DESIGN §5), distributed on PETSc.

Given a time t, a guess of the coordinates q and of the independent velocities q̇_i, the core
returns the consistent state (q, q̇, q̈, λ):

1. **Coordinate partitioning.** The columns of C_q (m × n_free) are split into m dependent and
   n − m independent ones by a QR factorization with column pivoting of C_q (the pivot columns
   are the best conditioned dependent set, as the LU with full pivoting of Wehage and Haug).
   C_q is gathered to rank 0 as a dense m × n array (its nonzeros travel as triples),
   factorized by ``scipy.linalg.qr(pivoting=True)`` and the choice broadcast, so every rank
   agrees. The columns are ordered by *global coordinate id* before pivoting, so the
   partition (ties included) does not depend on the number of ranks. A rank-deficient C_q
   (redundant constraints) is an error. At every call (``check_condition``) the 1-norm
   condition number of the dependent block C_qd at the guess is estimated; if it exceeds
   ``cond_max``, or the Newton loop fails, the coordinates are **repartitioned** at the guess
   (``repartitions`` counts it; the independent values of the guess are kept). When the best
   partition is the current one, nothing changes and nothing is counted.
2. **Newton on eq. 18** for the dependent coordinates, C_qd Δq_d = −C with the independent
   coordinates fixed; converged when ‖C‖∞ ≤ tol·max(1, ‖q‖∞).
3. **Eq. 19** for the velocities: C_qd q̇_d = −C_t − C_qi q̇_i at the converged q.
4. **Eq. 17** for accelerations and multipliers, [[M, C_qᵀ], [C_q, 0]] [q̈; λ] = [Q; Q_c],
   Q = −R(q, q̇, t) from the model.

The linear algebra of steps 2–4 sits behind one small interface (``set_partition``,
``condition``, ``dependent_solve``, ``accelerations``), with two implementations:
:class:`~.replicated_algebra.ReplicatedAlgebra` (m ≤ ``schur_max``: the m × m blocks
replicated on every rank, eq. 17 by the Schur complement on the stored factor of M) and
:class:`~.augmented_algebra.AugmentedAlgebra` (any m: sparse augmented systems). With
``acceleration_solver = "auto"`` a singular M (a flat rigid body) switches eq. 17 to the
augmented system once (``schur_fallbacks``).

Work per call: the constraints are evaluated on owned arrays (``ConstraintSet``: one gather
of the needed coordinates per state, constant-affine joints as one product, C_q refreshed
only where it can change); factorizations are kept while C_q is unchanged; the returned
state's Vecs come from a pool (:meth:`release` gives them back) so a call creates no PETSc
objects. No dense n × n matrix is formed anywhere.

Sign convention: M q̈ + C_qᵀ λ = Q, so the generalized constraint force on the bodies is −C_qᵀλ
(for a pin: the ground reaction force on the node is −λ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from petsc4py import PETSc

from ..assembly.constraint_set import ConstraintSet
from .augmented_algebra import AugmentedAlgebra
from .collectives import Collectives
from .replicated_algebra import ReplicatedAlgebra, SingularBlock
from .partitioning import best_partition, condition_1norm
from .solvers import DirectSolver

__all__ = ["TLISMNICore", "ConsistentState", "TLISMNIError", "condition_1norm"]


class TLISMNIError(RuntimeError):
    """The inner loop failed (raised on every rank)."""


@dataclass
class ConsistentState:
    """A state satisfying the constraints at position, velocity and acceleration level."""

    t: float
    q: PETSc.Vec            # free coordinates
    qdot: PETSc.Vec
    qddot: PETSc.Vec
    lam: PETSc.Vec          # multipliers, constraint-row layout (ConstraintSet.rows)
    newton_iterations: int
    repartitioned: int      # repartitions during this call
    C_norm: float           # ‖C‖∞ at the returned q
    cond: float             # condition estimate of C_qd at the guess (1-norm)


class TLISMNICore:
    """Coordinate partitioning and the TLISMNI inner loop for ``model`` and ``constraints``.

    Parameters
    ----------
    model : :class:`ancf_petsc.model.Model`.
    constraints : list of :class:`ancf_petsc.constraints.base.Constraint`.
    tol : Newton tolerance on ‖C‖∞ (scaled by max(1, ‖q‖∞)).
    max_iter : Newton iterations before a repartition-and-retry, then failure.
    cond_max : repartition when the condition estimate of C_qd exceeds it.
    rank_tol : relative threshold on the pivots |R_kk| / |R_00| of the partitioning QR.
    t0, q0 : configuration of the initial partition (default: 0, ``model.initial_state()``).
    prefix : PETSc options prefix of the solvers (``<prefix>pos_``, ``<prefix>acc_``,
        ``<prefix>mass_``).
    acceleration_solver : "auto" (replicated algebra for m ≤ schur_max, else augmented),
        "schur" (replicated) or "augmented".

    Attributes
    ----------
    independent, dependent : free-equation indices (PETSc numbering), sorted, every rank.
    independent_coordinates : the same as global coordinate ids (layout independent).
    repartitions : repartitions after the initial partition.  cond : last condition estimate.
    newton_iterations, calls : running counters; :attr:`factorizations`.
    """

    def __init__(self, model, constraints, tol=1e-10, max_iter=25, cond_max=1e6, rank_tol=1e-10,
                 check_condition=True, t0=0.0, q0=None, prefix="tlismni_",
                 acceleration_solver="auto", schur_max=200):
        self.model = model
        self.cs = cs = ConstraintSet(model, constraints)
        self.comm = model.comm
        self.coll = Collectives(model.comm)
        self.rank = self.comm.getRank()
        self.tol, self.max_iter = float(tol), int(max_iter)
        self.cond_max, self.rank_tol = float(cond_max), float(rank_tol)
        self.check_condition = bool(check_condition)
        self.n, self.m = cs.n, cs.m
        self.n_owned, self.m_owned = cs.n_owned, cs.m_owned
        if self.m > self.n:
            raise ValueError(f"{self.m} constraint equations on {self.n} free coordinates")
        if acceleration_solver not in ("auto", "schur", "augmented"):
            raise ValueError(f"acceleration_solver must be auto, schur or augmented, "
                             f"got {acceleration_solver!r}")
        self._auto = acceleration_solver == "auto"
        self.acceleration_solver = (acceleration_solver if not self._auto else
                                    ("schur" if self.m <= schur_max else "augmented"))
        self.repartitions = self.newton_iterations = self.calls = 0
        self.schur_fallbacks = 0
        self.factorizations_offset = 0     # those of the run before a restart (checkpointing)
        self.cond = np.nan
        self._prefix = prefix
        self._mass = None
        self.algebra = (ReplicatedAlgebra(cs, self.mass_solver)
                        if self.acceleration_solver == "schur"
                        else AugmentedAlgebra(cs, model, prefix))
        self._acc_algebra = self.algebra
        self._constant = None              # the lean path for constant C_q on one rank
        self._pool = []
        self._f = model.create_vec()
        if q0 is None:
            q0, v0 = model.initial_state()
            v0.destroy()
        if self.m:
            cs.update_cq(t0, cs.gather(q0))
        self._partition()

    # ------------------------------------------------------------------ resources
    def mass_solver(self) -> DirectSolver:
        """The factored constant mass matrix M (built on first use, kept for the run)."""
        if self._mass is None:
            self._mass = DirectSolver(self.model.mass.mat, self._prefix + "mass_")
        return self._mass

    @property
    def factorizations(self) -> int:
        n = self.factorizations_offset + self.algebra.factorizations + (
            self._mass.factorizations if self._mass else 0)
        if self._acc_algebra is not self.algebra:
            n += self._acc_algebra.factorizations
        return n

    def _vecs(self):
        """Four Vecs (q, q̇, q̈: free layout; λ: row layout) from the pool."""
        if self._pool:
            return self._pool.pop()
        q = self._f.duplicate()
        return q, q.duplicate(), q.duplicate(), self.cs.create_row_vec()

    def release(self, st: ConsistentState | None):
        """Give a state's Vecs back to the pool (the state must not be used afterwards)."""
        if st is not None:
            self._pool.append((st.q, st.qdot, st.qddot, st.lam))

    # ------------------------------------------------------------------ partitioning
    def restore_partition(self, dependent):
        """Adopt the dependent set ``dependent`` (free-equation indices) without a QR: the
        partition a checkpoint recorded."""
        self._set_partition(dependent)

    def state_from(self, t, q, qdot, qddot, lam) -> "ConsistentState":
        """A state in pool Vecs from owned arrays (a checkpoint's; :meth:`release` it)."""
        vecs = self._vecs()
        for vec, a in zip(vecs, (q, qdot, qddot, lam)):
            vec.setArray(a)
        return ConsistentState(t, *vecs, 0, 0, 0.0, self.cond)

    def _set_partition(self, dep):
        dep = np.sort(np.asarray(dep, dtype=np.int64))
        mask = np.zeros(self.n, dtype=bool)
        mask[dep] = True
        self._dep_mask = mask
        self.dependent = dep
        self.independent = np.flatnonzero(~mask)
        self.independent_coordinates = np.sort(self.cs.free_coord[self.independent])
        self._indep_owned = (~mask[self.cs.rstart:self.cs.rend]).astype(np.float64)
        self.algebra.set_partition(mask)
        if self._acc_algebra is not self.algebra:
            self._acc_algebra.set_partition(mask)
        self._constant = None

    def _partition(self, keep_same=False):
        """Partition at the current C_q values (collective); returns the condition estimate.
        With ``keep_same``, a best partition equal to the current one is kept (returns None)."""
        A = self.cs.gather_cq_dense(root=0)
        msg = None
        if self.rank == 0:
            try:
                dep, cond = best_partition(A, self.cs.free_coord, self.m, self.rank_tol)
                msg = ("ok", dep, cond)
            except Exception as exc:           # noqa: BLE001 - re-raised on every rank
                msg = ("error", repr(exc), None)
        msg = self.comm.tompi4py().bcast(msg, root=0)
        if msg[0] != "ok":
            raise TLISMNIError(f"coordinate partitioning failed: {msg[1]}")
        if keep_same and np.array_equal(msg[1], self.dependent):
            # the best partition is this one: nothing to change (the flexible slider crank's
            # best partition sits at cond 4.3-5.04 against cond_max = 5: it was rebuilt and
            # counted at every call, 612 times in 0.05 s). The QR is repeated at the next
            # check above cond_max, so a better partition is adopted as soon as there is one.
            return None
        self._set_partition(msg[1])
        self.cond = float(msg[2])
        return self.cond

    def repartition(self, t, q):
        """Recompute the independent/dependent split at (t, q); counted. Collective."""
        self.cs.update_cq(t, self.cs.gather(q))
        self.repartitions += 1
        return self._partition()

    def condition(self):
        """1-norm condition estimate of C_qd at the current C_q values (every rank)."""
        return self.algebra.condition()

    # ------------------------------------------------------------------ the inner loop
    def _newton(self, t, q, scale):
        """Newton on eq. 18 in place on q (a Vec); returns (converged, iterations, ‖C‖∞,
        need values of q)."""
        cs = self.cs
        qa = q.getArray()
        qn = cs.gather(q)
        cs.update_cq(t, qn)
        it, prev = 0, np.inf
        while True:
            C = cs.c_values(t, qn)
            cn = self.coll.max(float(np.abs(C).max(initial=0.0)))
            if not np.isfinite(cn):
                return False, it, cn, qn
            if cn <= self.tol * scale:
                return True, it, cn, qn
            # give up at max_iter, or when ‖C‖ grows after the first two steps (a diverging
            # Newton on an ill-conditioned partition; the caller repartitions and retries)
            if it >= self.max_iter or (it >= 2 and cn > prev):
                return False, it, cn, qn
            prev = cn
            dq = self.algebra.dependent_solve(-C)
            if dq is None:
                return False, it, cn, qn
            qa += dq
            q.stateIncrease()                         # written through a view
            it += 1
            qn = cs.gather(q)
            cs.update_cq(t, qn)

    def positions(self, t, q_guess, out=None):
        """Consistent coordinates from ``q_guess`` (independent ones kept) in ``out`` (a Vec;
        default a new one). Returns (q, iterations, repartitions in this call, ‖C‖∞, need
        values). Collective."""
        q = q_guess.duplicate() if out is None else out
        rep = 0
        if self.check_condition and self.m:
            self.cs.update_cq(t, self.cs.gather(q_guess))
            self.cond = self.condition()
            if not self.cond <= self.cond_max and self._partition(keep_same=True) is not None:
                self.repartitions += 1
                rep += 1
        scale = max(1.0, self.coll.max(float(np.abs(q_guess.getArray(readonly=True)).max(initial=0.0))))
        while True:
            q_guess.copy(q)
            ok, it, cn, qn = self._newton(t, q, scale)
            self.newton_iterations += it
            if ok:
                return q, it, rep, cn, qn
            if rep:
                raise TLISMNIError(f"inner loop did not converge at t = {t:g}: ‖C‖∞ = {cn:.3e} "
                                   f"after {it} Newton iterations (cond C_qd = {self.cond:.3e})")
            self.repartition(t, q_guess)
            rep += 1

    def velocities(self, t, q, qdot_guess, qs=None, out=None):
        """q̇ from eq. 19 (independent entries of ``qdot_guess`` kept) into ``out``; ``qs``:
        the need values of q when the caller has them. Collective."""
        cs = self.cs
        qn = cs.gather(q) if qs is None else qs
        v = qdot_guess.duplicate() if out is None else out
        va = v.getArray()
        np.multiply(qdot_guess.getArray(readonly=True), self._indep_owned, out=va)
        v.stateIncrease()
        rhs = -cs.ct_values(t, qn) - cs.cq_mult(cs.gather(va))
        x = self.algebra.dependent_solve(rhs)
        if x is None:
            raise TLISMNIError(f"velocity solve (eq. 19) failed at t = {t:g}: C_qd singular")
        va += x
        v.stateIncrease()
        return v

    def accelerations(self, t, q, qdot, qs=None, out=None, lam=None):
        """(q̈, λ) from eq. 17 at (t, q, q̇), into ``out`` and ``lam`` (Vecs; default new
        ones). Collective.

        ``acceleration_solver = "schur"`` reuses the constant mass-matrix factor (the default
        for m ≤ schur_max constraint equations); ``"augmented"`` factors the sparse
        [[M, C_qᵀ], [C_q, 0]] when C_q changes (any m, and M may be singular). With ``"auto"``,
        a singular M switches to the augmented system once, counted in ``schur_fallbacks``."""
        cs, model = self.cs, self.model
        qn = cs.gather(q) if qs is None else qs
        Qc = cs.qc_values(t, qn, cs.gather(qdot))
        f = self._f
        model.residual(t, q, qdot, f)                 # R = Q_int − Q_ext = −Q
        if not self.coll.all_finite(f.getArray(readonly=True)):
            raise TLISMNIError(f"generalized forces are not finite at t = {t:g}")
        a = self._f.duplicate() if out is None else out
        try:
            a, lam_rows = self._acc_algebra.accelerations(f, Qc, a)
        except SingularBlock as exc:
            # M itself singular: the augmented system is regular through C_q (say so)
            if not self._fall_back():
                raise TLISMNIError(f"acceleration solve (eq. 17) failed at t = {t:g}: {exc}") \
                    from None
            model.residual(t, q, qdot, f)
            try:
                a, lam_rows = self._acc_algebra.accelerations(f, Qc, a)
            except SingularBlock as exc2:
                raise TLISMNIError(f"acceleration solve (eq. 17) failed at t = {t:g}: "
                                   f"{exc2}") from None
        lam = cs.create_row_vec() if lam is None else lam
        lam.setArray(lam_rows)
        return a, lam

    def _constant_path(self):
        """The lean path of :mod:`.constant_constraints` if it applies (one rank, constant
        C_q, the replicated algebra with the factor of M, a well-conditioned partition)."""
        if self._constant is None:
            if not (self.comm.getSize() == 1 and self.m and self.cs.cq_constant
                    and self._acc_algebra is self.algebra
                    and isinstance(self.algebra, ReplicatedAlgebra)):
                return None
            if (self.check_condition and not self.condition() <= self.cond_max
                    and self._partition(keep_same=True) is not None):
                self.repartitions += 1
            from .constant_constraints import ConstantConstraints
            try:
                self._constant = ConstantConstraints(self.cs, self._dep_mask, self.mass_solver())
            except np.linalg.LinAlgError:
                self._constant = False           # singular M or C_qd: the general path
        return self._constant or None

    def _lean_state(self, fast, t, q_guess, qdot_guess, q, v, a, lam):
        """Eqs. 18, 19, 17 by the constant-constraint path (one rank; two numba kernels
        around the residual and one solve with the stored factor of M)."""
        from .constant_constraints import accelerations, positions_velocities

        ok, it, cn = positions_velocities(q_guess.getArray(readonly=True),
                                          qdot_guess.getArray(readonly=True), q.getArray(),
                                          v.getArray(), fast.B, fast.c, fast.Bd_inv, fast.dep,
                                          fast.indep, self.tol, self.max_iter)
        q.stateIncrease()
        v.stateIncrease()
        if not ok:
            raise TLISMNIError(f"inner loop did not converge at t = {t:g}: ‖C‖∞ = {cn:.3e} "
                               f"after {it} Newton iterations (constant C_q)")
        self.newton_iterations += it
        f = self._f
        self.model.residual(t, q, v, f)
        ksp = self._mass.ksp
        ksp.solve(f, a)                                 # a = M⁻¹R (factor kept)
        if ksp.getConvergedReason() < 0 or not accelerations(
                f.getArray(readonly=True), a.getArray(), fast.B, fast.T, fast.S_inv,
                lam.getArray()):
            a.stateIncrease()
            raise TLISMNIError(f"generalized forces or accelerations are not finite at "
                               f"t = {t:g}")
        a.stateIncrease()
        lam.stateIncrease()
        return ConsistentState(t, q, v, a, lam, it, 0, cn, self.cond)

    def project_velocities(self, t, q, v0, qs=None, out=None):
        """q̇ = v0 − M⁻¹C_qᵀ(C_q M⁻¹C_qᵀ)⁻¹(C_q v0 + C_t) at the consistent q: the velocity
        field satisfying eq. 19's constraint C_q q̇ = −C_t closest to v0 in the kinetic-energy
        norm (it minimizes ½(q̇ − v0)ᵀM(q̇ − v0)). The start of a driven mechanism: a crank
        driven at ω sets its bodies moving rigidly instead of with the crank alone (eq. 19
        keeps the given independent velocities: a flexible rod at rest would then be struck
        by its driven end). Collective."""
        cs = self.cs
        qn = cs.gather(q) if qs is None else qs
        cs.update_cq(t, qn)
        r = cs.cq_mult(cs.gather(v0)) + cs.ct_values(t, qn)
        out = v0.duplicate() if out is None else out
        try:
            return self._acc_algebra.project(v0, r, out)
        except SingularBlock as exc:
            if not self._fall_back():
                raise TLISMNIError(f"velocity projection at t = {t:g} failed: {exc}") from None
        try:
            return self._acc_algebra.project(v0, r, out)
        except SingularBlock as exc:
            raise TLISMNIError(f"velocity projection at t = {t:g} failed: {exc}") from None

    def _fall_back(self) -> bool:
        """Switch eq. 17 (and the velocity projection) to the augmented system once, when M
        itself is singular (a flat rigid body: J̄ has a zero eigenvalue) and the solver is
        "auto"; False if that is not allowed or already done."""
        if not (self._auto and self._acc_algebra is self.algebra
                and isinstance(self.algebra, ReplicatedAlgebra)):
            return False
        self._acc_algebra = AugmentedAlgebra(self.cs, self.model, self._prefix)
        self._acc_algebra.set_partition(self._dep_mask)
        self.acceleration_solver = "augmented"
        self.schur_fallbacks += 1
        self._constant = None
        PETSc.Sys.Print("tlismni: the mass matrix is singular; eq. 17 is solved with the "
                        "augmented system from now on", comm=self.comm)
        return True

    def projected_state(self, t, q_guess, v0, rigid: bool = False) -> ConsistentState:
        """:meth:`consistent_state` with the velocities v0 projected onto the velocity
        constraints (:meth:`project_velocities`) instead of eq. 19: the start of a run. With
        ``rigid``, v0 is first completed by the rigid motion of the bodies that the
        constraints ask for (:mod:`.rigid_start`)."""
        return self._state(t, q_guess, v0, "rigid" if rigid else "projection")

    def start_state(self, t, q_guess, v0, mode: str) -> ConsistentState:
        """The consistent state a run starts from; ``mode`` is the scene's
        ``initial_velocity``: "rigid", "projection" or "independent" (eq. 19)."""
        if mode == "independent":
            return self.consistent_state(t, q_guess, v0)
        return self.projected_state(t, q_guess, v0, rigid=mode == "rigid")

    def consistent_state(self, t, q_guess, qdot_guess) -> ConsistentState:
        """Full consistent (q, q̇, q̈, λ) at time t (eqs. 18, 19, 17). Collective.

        ``q_guess``: all free coordinates (independent ones are kept, dependent ones are the
        Newton start). ``qdot_guess``: a free-coordinate Vec whose independent entries are
        used. The state's Vecs come from the pool: :meth:`release` them when done.
        """
        return self._state(t, q_guess, qdot_guess, None)

    def _state(self, t, q_guess, qdot_guess, project) -> ConsistentState:
        self.calls += 1
        q, v, a, lam = self._vecs()
        try:
            if self.m == 0:
                return self._unconstrained_state(t, q_guess, qdot_guess, q, v, a, lam)
            if project:
                q, it, rep, cn, qn = self.positions(t, q_guess, out=q)
                if project == "rigid":
                    from .rigid_start import rigid_velocities
                    rigid_velocities(self, t, q, qdot_guess, qn, out=v)
                else:
                    self.project_velocities(t, q, qdot_guess, qs=qn, out=v)
                self.accelerations(t, q, v, qs=qn, out=a, lam=lam)
                return ConsistentState(t, q, v, a, lam, it, rep, cn, self.cond)
            fast = self._constant_path()
            if fast is not None:
                return self._lean_state(fast, t, q_guess, qdot_guess, q, v, a, lam)
            q, it, rep, cn, qn = self.positions(t, q_guess, out=q)
            self.velocities(t, q, qdot_guess, qs=qn, out=v)
            self.accelerations(t, q, v, qs=qn, out=a, lam=lam)
        except BaseException:
            self._pool.append((q, v, a, lam))
            raise
        return ConsistentState(t, q, v, a, lam, it, rep, cn, self.cond)

    def _unconstrained_state(self, t, q_guess, qdot_guess, q, v, a, lam) -> ConsistentState:
        """No constraint equations (clamps are eliminated coordinates): every coordinate is
        independent, q and q̇ are the guesses and eq. 17 reduces to M q̈ = Q, solved with the
        stored factor of M."""
        q_guess.copy(q)
        qdot_guess.copy(v)
        f = self._f
        self.model.residual(t, q, v, f)
        mass = self.mass_solver()
        if not mass.solve(f, a):
            raise TLISMNIError(f"acceleration solve (M q'' = Q) failed at t = {t:g}: "
                               f"{mass.failure}")
        aa = a.getArray()
        np.negative(aa, out=aa)                         # M q̈ = Q = −R
        a.stateIncrease()
        return ConsistentState(t, q, v, a, lam, 0, 0, 0.0, 1.0)

    def residuals(self, t, q, qdot, qddot):
        """(‖C‖∞, ‖C_q q̇ + C_t‖∞, ‖C_q q̈ − Q_c‖∞) at Vecs q, q̇, q̈. Collective."""
        cs = self.cs
        if self.m == 0:
            return 0.0, 0.0, 0.0
        qn = cs.gather(q)
        cs.update_cq(t, qn)
        vn = cs.gather(qdot)
        r_p = np.abs(cs.c_values(t, qn)).max(initial=0.0)
        r_v = np.abs(cs.cq_mult(vn) + cs.ct_values(t, qn)).max(initial=0.0)
        r_a = np.abs(cs.cq_mult(cs.gather(qddot)) - cs.qc_values(t, qn, vn)).max(initial=0.0)
        return tuple(self.coll.max_array(np.array([r_p, r_v, r_a])))

    def lambdas(self, lam):
        """Multipliers per constraint (list order), every rank."""
        return self.cs.rows_natural(lam)

    def destroy(self):
        for vecs in self._pool:
            for o in vecs:
                o.destroy()
        self._pool = []
        self.algebra.destroy()
        if self._acc_algebra is not self.algebra:
            self._acc_algebra.destroy()
        if self._mass is not None:
            self._mass.destroy()
        self._f.destroy()
        self.cs.destroy()
