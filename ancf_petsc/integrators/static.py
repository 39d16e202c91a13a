"""Static equilibrium Q_int(e) = Q_ext(t) by Newton (PETSc SNES) with load stepping.

The load follows the scene's ramps in pseudo-time: load steps on the grid t_k = k·dt up to
t_end (the shared :class:`~.step_control.StepController`), each solved from the previous
equilibrium. A step whose Newton iteration diverges is retried with half the increment
(counted as rejected) down to dt/2^max_halvings, the increment doubling back toward dt after
every converged sub-step; then the run fails loudly. ``max_steps`` bounds the load steps
(a grid that needs more is refused before the first solve). Newton takes full steps
(``basic`` line search; ``-ancf_snes_linesearch_type`` changes it): the load stepping is the
globalization.

**Joints and rigid bodies** (``model.constraints``): the equilibrium of the constrained
system, R(q, t) + C_qᵀλ = 0 and C(q, t) = 0, solved for U = [q; μ] (λ = s μ) on the
augmented layout of eq. 17 with the exact tangent [[K + ∂(C_qᵀλ)/∂q, s C_qᵀ], [s C_q, 0]]
(:func:`~.index3.augmented_pattern`; constant Hessians of affine and bilinear joints).
Rows and multipliers are scaled by s = the largest diagonal entry of the tangent at the
reference (at least 1), so both blocks have the magnitude of the stiffness; the start is the
reference configuration made consistent (eq. 18, the TLISMNI core). The linear solves use
MUMPS (a rigid body has no stiffness: the coordinate block alone may be singular).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .base import IntegrationError, Integrator, RunStats
from .checkpointing import StateLayout
from .solvers import configure_direct, configure_snes, factorization
from .step_control import StepController


class StaticSolver(Integrator):
    method = "static"

    def _run(self, observer, stats: RunStats):
        m, s = self.model, self.settings
        ctrl = StepController(self.method, s.t_end, s.dt, grid=True, max_steps=s.max_steps,
                              max_halvings=s.max_halvings)
        t_load = [0.0]
        eqs = _ConstrainedStatics(m, t_load) if m.constraints else None
        self.ctrl, self.eqs, self.layout = ctrl, eqs, StateLayout(m)
        if eqs is None:
            x, v = m.initial_state()
            v.destroy()
            f, J = m.create_vec(), m.create_mat()
            function = lambda snes, X, F: m.residual(t_load[0], X, None, F)      # noqa: E731
            jacobian = lambda snes, X, A, P: m.jacobian(t_load[0], X, None, 0.0, 0.0, P)  # noqa: E731
            n_global = m.dofmap.n_global
            near_null = m.near_null_space()
        else:
            x = eqs.initial(stats) if self._restored is None else eqs.create_vec()
            f, J = eqs.create_vec(), eqs.create_mat()
            function, jacobian = eqs.function, eqs.jacobian
            n_global = eqs.shape[1]
            near_null = None
        snes = PETSc.SNES().create(comm=self.comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(function, f)
        snes.setJacobian(jacobian, J, J)
        self.linear_solver = configure_snes(snes, s, n_global, near_null,
                                            symmetric=eqs is None and m.symmetric_tangent,
                                            inexact=True, nearly_symmetric=eqs is None,
                                            model=m if eqs is None else None)
        self.ksp_iterations = 0                  # Krylov iterations of the run (1 per direct solve)
        self.parameters["linear_solver"] = self.linear_solver
        # full Newton steps: the load stepping (halved on a failure) is the globalization;
        # a backtracking line search crawls on stiff and constrained equilibria (the first
        # step raises ‖F‖ through the second-order error of the scaled constraint rows)
        snes.getLineSearch().setType(PETSc.SNESLineSearch.Type.NONE)   # "basic"
        if eqs is not None:
            configure_direct(snes.getKSP(), n_global, "mumps")
        snes.setFromOptions()
        self.factorization = factorization(snes.getKSP())     # "lu", "cholesky" or None
        self.newton_ksp = snes.getKSP()           # Integrator.run records a solver switch
        self.parameters["factorization"] = self.factorization
        # the iterative solves' tolerance: Eisenstat-Walker (solvers.EW_VERSION) or fixed
        self.parameters["linear_rtol"] = (None if self.factorization in ("lu", "cholesky") else
                                          "eisenstat-walker" if snes.getUseEW()
                                          else snes.getKSP().getTolerances()[0])
        x_prev = x.duplicate()
        xq = m.create_vec() if eqs is not None else None
        view = (lambda X: eqs.split(X, xq)) if eqs is not None else (lambda X: X)
        self.x = x
        try:
            if self._restored is None:
                observer(0.0, view(x), None)
            else:
                self._resume(x)
            while not ctrl.done:
                t_new, h = ctrl.trial()
                t_load[0] = t_new
                x.copy(x_prev)
                snes.solve(None, x)
                stats.newton_iterations += snes.getIterationNumber()
                self.ksp_iterations += snes.getLinearSolveIterations()
                reason = snes.getConvergedReason()
                why = (f"Newton diverged ({snes_reason(reason)})" if reason <= 0
                       else self.inverted(t_new, view(x)))
                if why:
                    x_prev.copy(x)
                    ctrl.reject(why)
                    continue
                ctrl.accept()
                observer(ctrl.t, view(x), None)
        finally:
            stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            for o in (snes, J, f, x_prev, x, xq, near_null):
                if o is not None:
                    o.destroy()
            if eqs is not None:
                eqs.destroy()
        stats.t_final = ctrl.t


    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The base parts, the load-step controller and the equilibrium (with the scaled
        multipliers of a constrained scene)."""
        from .checkpointing import RowLayout

        d = super().checkpoint_state()
        x, L = self.x.getArray(readonly=True), self.layout
        d.update(coordinates=L.coordinates, controller=self.ctrl.state(),
                 q=L.gather(x[:L.n]))
        if self.eqs is not None:
            d["rows"] = RowLayout(self.eqs.cs).gather(x[L.n:])
        return d

    def _resume(self, x):
        from .checkpointing import RowLayout

        r, L = self._restored, self.layout
        L.check(r["coordinates"])
        self.ctrl.restore(r["controller"])
        parts = [L.scatter(r["q"])]
        if self.eqs is not None:
            parts.append(RowLayout(self.eqs.cs).scatter(r["rows"]))
        x.setArray(np.concatenate(parts))


def snes_reason(reason: int) -> str:
    """A SNES converged reason by name, saying what a non-finite residual is."""
    names = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}
    text = f"SNES reason {names.get(reason, 'unknown')} ({reason})"
    if reason == PETSc.SNES.ConvergedReason.DIVERGED_FUNCTION_NANORINF:
        text += ": the residual (generalized forces) is not finite (NaN/Inf)"
    return text


class _ConstrainedStatics:
    """R(q, t) + C_qᵀλ = 0, C(q, t) = 0 on U = [q; μ], λ = s μ (module docstring)."""

    def __init__(self, model, t_load):
        from ..assembly.constraint_set import ConstraintSet
        from .index3 import augmented_mat, augmented_pattern

        self.model, self.t_load = model, t_load
        self.cs = cs = ConstraintSet(model, model.constraints)
        self.no, self.mo = cs.n_owned, cs.m_owned
        self.shape = (self.no + self.mo, cs.n + cs.m)
        rows, cols, self.sl, self.G = augmented_pattern(model, cs)
        self._mat = lambda: augmented_mat(model.comm, self.shape, rows, cols)
        self.vals = np.zeros(rows.size)
        self.q, self.fq = model.create_vec(), model.create_vec()
        x, v = model.initial_state()
        diag = model.jacobian_values(0.0, x, None, 0.0, 0.0)
        mi, mj = model.dofmap.coo_pattern()
        on_diag = np.abs(diag[(mi == mj) & (mi >= 0)])
        local = float(on_diag.max(initial=0.0))
        self.s = max(1.0, model.comm.tompi4py().allreduce(local, op=_max()))
        for o in (x, v):
            o.destroy()

    def create_vec(self) -> PETSc.Vec:
        v = PETSc.Vec().createMPI(self.shape, comm=self.model.comm)
        v.set(0.0)
        return v

    def create_mat(self) -> PETSc.Mat:
        return self._mat()

    def initial(self, stats) -> PETSc.Vec:
        """[q0; 0] with q0 the reference made consistent with the constraints at t = 0."""
        from .tlismni_core import TLISMNICore, TLISMNIError

        m = self.model
        q0, v0 = m.initial_state()
        core = TLISMNICore(m, m.constraints)
        try:
            qc, *_ = core.positions(0.0, q0)
        except TLISMNIError as exc:
            raise IntegrationError("static", 0.0, 0.0, f"consistent initial configuration: "
                                   f"{exc}") from None
        finally:
            stats.inner_loop_calls += 1
        U = self.create_vec()
        U.setArray(np.concatenate([qc.getArray(readonly=True), np.zeros(self.mo)]))
        for o in (q0, v0, qc):
            o.destroy()
        core.destroy()
        return U

    def split(self, U: PETSc.Vec, q: PETSc.Vec) -> PETSc.Vec:
        q.setArray(U.getArray(readonly=True)[:self.no])
        return q

    def function(self, snes, U, F):
        t, cs, no = self.t_load[0], self.cs, self.no
        u = U.getArray(readonly=True)
        self.q.setArray(u[:no])
        self.model.residual(t, self.q, None, self.fq)
        qn = cs.gather(self.q)
        cs.update_cq(t, qn)
        cs.cqT_mult_add(self.s * u[no:], self.fq)
        f = F.getArray()
        f[:no] = self.fq.getArray(readonly=True)
        f[no:] = self.s * cs.c_values(t, qn)
        F.stateIncrease()

    def jacobian(self, snes, U, J, P):
        t, cs, no, vals, sl = self.t_load[0], self.cs, self.no, self.vals, self.sl
        u = U.getArray(readonly=True)
        self.q.setArray(u[:no])
        vals[sl["model"]] = self.model.jacobian_values(t, self.q, None, 0.0, 0.0)
        cs.update_cq(t, cs.gather(self.q))
        vals[sl["cqT"]] = self.s * cs.cq_values
        vals[sl["cq"]] = self.s * cs.cq_values
        vals[sl["hess"]] = self.G @ (self.s * u[no:])
        P.setValuesCOO(vals)                           # assembles
        if J != P:
            J.assemble()

    def destroy(self):
        for o in (self.q, self.fq):
            o.destroy()
        self.cs.destroy()


def _max():
    from mpi4py import MPI
    return MPI.MAX
