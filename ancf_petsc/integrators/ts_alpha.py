"""PETSc TS ALPHA2: the generalized-α method (Chung & Hulbert 1993) with Newton and the
analytic tangent, for M ë + R(e, ė, t) = 0 and for constrained scenes (method ``ts_alpha``).

The equations are those of :mod:`.index3` (unconstrained motion, or the index-3 DAE with the
constraints enforced at the end of every step); ρ∞ is set and checked as in :mod:`.alpha2`.
Initial values: the TLISMNI core's consistent state at t = 0 (eqs. 18, 19, 17), also for an
unconstrained scene (q̈0 = M⁻¹Q), whose acceleration starts the first error estimate.

**Time loop.** This driver takes the steps itself, one ``TSStep`` at a time, with the shared
:class:`~.step_control.StepController` (landing on t_end, dt_max, dt_min, max_steps):

* *fixed step* (no ``tol``): the grid t_k = k·dt. A Newton failure inside ALPHA2 retries the
  stage with the step ×¼ (TSAdaptCheckStage, ``-ts_adapt_scale_solve_failed``), at most
  ``max_rejections`` times in a row (``-ts_max_step_rejections``; then the run fails); the
  next TSStep attempts the rest of the grid interval again, so the step recovers at once
  instead of staying reduced for the rest of the run.
* *error control* (``tol`` set, ``error_norm = "positions"``, the default): after each
  accepted ``TSStep`` the local error is estimated with ALPHA2's own estimator
  (TSEvaluateWLTE_Alpha: the second backward difference of the solution over the last three
  steps, e = X1/a − X0/(a − 1) + X_{−1}/(a(a − 1)), a = 1 + h_{n−1}/h; for the first step
  X_{−1} is the Taylor point q0 − h q̇0 + h²q̈0/2), restricted to the coordinates that
  locate material points (the positions r of the ANCF nodes and the coordinates of rigid
  reference nodes, :func:`~.index3.position_mask`) and weighted
  err = max_i |e_i| / (tol max(1, |x_i|)). With err ≤ 1 the step is kept and the
  next is h·min(2, max(0.2, 0.9 err^(−1/2))); otherwise ``TSRollBack`` undoes it (ALPHA2 keeps
  its A0) and it is retried with h·max(0.2, min(0.9, 0.9 err^(−1/2))). This estimate is
  O(h²) per step, so the global error is proportional to tol. Gradients, multipliers and
  velocities are left out: the velocities of a vibrating steel bar would otherwise force
  steps that resolve every bending vibration (measured on the §8.4 pendulum at E = 2e11:
  1.7e-5 s steps at tol = 1e-5 with PETSc's estimate on positions and velocities).
* *PETSc's TSAdapt* (``tol`` with ``error_norm = "petsc"``): TSAdapt "basic" with
  atol = rtol = tol on every coordinate and its velocity; it accepts, rejects and proposes
  the steps, and every ``-ts_adapt_*`` option applies; the controller still lands on t_end.

Every accepted step calls the observer. Newton: SNES ``newtonls`` with the scene's
tolerances; ``jacobian_lag`` > 1 keeps the tangent for that many iterations across steps
(modified Newton; ``-snes_lag_jacobian``). Linear solves: a direct LU sized to the system
(:mod:`.solvers`). Counters: ``newton_iterations`` = SNES iterations (ALPHA2's start-up half
steps included), ``steps_rejected`` = rejected attempts (Newton failures and error-control
rejections), ``inner_loop_calls`` = 1 (the consistent start).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .alpha2 import Alpha2State, alpha_parameters, checked_parameters
from .base import IntegrationError, Integrator, RunStats
from .checkpointing import RowLayout, StateLayout
from .index3 import Index3Equations, MotionEquations, constraint_hessians, position_mask
from .solvers import configure_snes, factorization, scoped_options
from .step_control import StepController, first_step

__all__ = ["TSAlpha", "alpha_parameters", "constraint_hessians"]

SAFETY, GROW_MAX, SHRINK_MIN = 0.9, 2.0, 0.2


class TSAlpha(Integrator):
    method = "ts_alpha"

    def __init__(self, model, settings, prefix: str = "ancf_"):
        super().__init__(model, settings, prefix)
        self.parameters = alpha_parameters(self.settings.rho_infinity)

    # ------------------------------------------------------------------ run
    def _run(self, observer, stats: RunStats):
        m, s = self.model, self.settings
        adaptive = s.tol is not None
        r = self._restored
        st = core = None
        self.layout = StateLayout(m)
        if r is None:
            st, core = self._consistent_start(stats)
            dt = s.dt
            if dt is None:                             # variable steps: estimate the first
                mask = position_mask(m)
                dt = first_step(self.coll, s.t_end, s.dt_max, s.tol,
                                st.q.getArray(readonly=True)[mask],
                                st.qddot.getArray(readonly=True)[mask])
        else:
            self.layout.check(r["coordinates"])
            dt = r["first_step"]
        self.first_step = dt
        ctrl = StepController(self.method, s.t_end, dt, grid=not adaptive,
                              max_steps=s.max_steps, dt_min=s.dt_min, dt_max=s.dt_max)
        self.ctrl, self.h_next, self._snes_its0 = ctrl, dt, 0
        eqs = Index3Equations(m) if m.constraints else MotionEquations(m)
        self.eqs = eqs
        F, J = eqs.create_vec(), eqs.create_mat()
        xq, xv = m.create_vec(), m.create_vec()
        ts = U = V = estimator = self.alpha2 = near_null = None
        try:
            near_null = None if m.constraints else m.near_null_space()
            ts = self._setup_ts(eqs, F, J, m.dofmap.n_global + (eqs.cs.m if m.constraints else 0),
                                dt, near_null)
            eqs.attach(ts, self.parameters)
            self.alpha2 = Alpha2State(ts, F)
            if r is None:
                U, V = eqs.initial(st, dt)
                if adaptive and s.error_norm == "positions":
                    estimator = _PositionError(m, st)
            else:
                U, V, estimator = self._resume(ctrl, eqs, adaptive and s.error_norm == "positions")
            self.estimator = estimator
            ts.setSolution2(U, V)
            ts.setTime(ctrl.t)
            ts.setTimeStep(self.h_next)
            ts.setUp()
            if r is None:
                observer(0.0, eqs.split(U, xq), eqs.split(V, xv))
            self._loop(ts, eqs, ctrl, estimator, observer, xq, xv)
        finally:
            stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            if ts is not None:
                stats.newton_iterations = self._snes_its0 + ts.getSNESIterations()
            stats.t_final = ctrl.t
            if core is not None:
                core.release(st)
                core.destroy()
            for o in (ts, J, F, U, V, xq, xv, estimator, self.alpha2, near_null):
                if o is not None:
                    o.destroy()
            eqs.destroy()

    # ------------------------------------------------------------------ checkpoints
    def restart_caveat(self) -> str | None:
        """Why a restart of these settings continues to the tolerances rather than bit for
        bit, or None (docs/notes.md, "Checkpoints"): PETSc keeps a lagged Jacobian's state
        internally, so it is not in the checkpoint."""
        if self.settings.jacobian_lag > 1:
            return ("the continuation agrees with an uninterrupted run to the Newton and step "
                    f"tolerances, not bit for bit: the lagged Jacobian (jacobian_lag = "
                    f"{self.settings.jacobian_lag}) is rebuilt at the restart")
        return None

    def checkpoint_refusal(self) -> str | None:
        s = self.settings
        if s.tol is not None and s.error_norm == "petsc":
            return ('integrator.error_norm = "petsc" cannot be checkpointed: PETSc\'s TSAdapt '
                    "keeps its error history inside PETSc and a restarted run rejects every "
                    'step (use the default error_norm = "positions")')
        return None

    def checkpoint_state(self) -> dict:
        """The base parts, the step controller and next step, ALPHA2's (X, V, A) — A the
        next step's A0 (:class:`~.alpha2.Alpha2State`) — in the augmented layout (coordinates
        by id, multiplier rows by constraint), the accepted multipliers λ_n and the error
        estimator's history."""
        d = super().checkpoint_state()
        ts, eqs, L = self.ts, self.eqs, self.layout
        U, V = ts.getSolution2()
        A = self.alpha2.acceleration(U, U.duplicate())
        d.update(coordinates=L.coordinates, first_step=self.first_step,
                 controller=self.ctrl.state(), h_next=self.h_next,
                 snes_iterations=self._snes_its0 + ts.getSNESIterations(),
                 U=self._gather(U), V=self._gather(V), A=self._gather(A))
        A.destroy()
        if isinstance(eqs, Index3Equations):
            d["lam_n"] = RowLayout(eqs.cs).gather(eqs.lam_n)
        if self.estimator is not None:
            d["estimator"] = self.estimator.state(L)
        return d

    def _gather(self, X):
        x, no = X.getArray(readonly=True), self.eqs.no
        g = {"q": self.layout.gather(x[:no])}
        if isinstance(self.eqs, Index3Equations):
            g["rows"] = RowLayout(self.eqs.cs).gather(x[no:])
        return g

    def _scatter(self, g):
        X = self.eqs.create_vec()
        parts = [self.layout.scatter(g["q"])]
        if isinstance(self.eqs, Index3Equations):
            parts.append(RowLayout(self.eqs.cs).scatter(g["rows"]))
        X.setArray(np.concatenate(parts))
        return X

    def _resume(self, ctrl, eqs, positions):
        """(U, V, error estimator) from the checkpoint being restored; ALPHA2 is told the
        checkpoint's acceleration for its first step."""
        r = self._restored
        ctrl.restore(r["controller"])
        self.h_next, self._snes_its0 = float(r["h_next"]), int(r["snes_iterations"])
        if isinstance(eqs, Index3Equations):
            eqs.lam_n = RowLayout(eqs.cs).scatter(r["lam_n"])
        self.alpha2.restart_with(self._scatter(r["A"]))
        estimator = _PositionError.restored(self.model, r["estimator"], self.layout) \
            if positions else None
        return self._scatter(r["U"]), self._scatter(r["V"]), estimator

    def _loop(self, ts, eqs, ctrl, estimator, observer, xq, xv):
        s = self.settings
        petsc_adapt = s.tol is not None and s.error_norm == "petsc"
        h_next = self.h_next
        self.ts = ts
        while not ctrl.done:
            t = ctrl.t
            t_new, h = ctrl.trial(h_next)
            ts.setTimeStep(h)
            rejected_before = ts.getStepRejections()
            self._step(ts, t, h)
            self.alpha2.started()
            taken = ts.getTime() - t
            internal = ts.getStepRejections() - rejected_before
            ctrl.rejected += internal                  # Newton failures retried inside TSStep
            why = self.inverted(ts.getTime(), eqs.split(ts.getSolution(), xq))
            if why:                                    # reject; stop where it cannot shrink
                if ctrl.grid:
                    raise IntegrationError(self.method, ts.getTime(), taken, why)
                ts.rollBack()
                ctrl.h_try = taken
                ctrl.reject(why, 0.5)
                h_next = ctrl.h
                continue
            if estimator is not None:
                err = estimator.error(ts, eqs, taken, s.tol)
                factor = SAFETY * max(err, 1e-10) ** -0.5
                if err > 1.0:
                    ts.rollBack()
                    ctrl.h_try = taken
                    ctrl.reject(f"local error estimate {err:.3g} > 1 (tol = {s.tol:g})",
                                max(SHRINK_MIN, min(SAFETY, factor)))
                    h_next = ctrl.h
                    continue
                estimator.accept(ts, eqs)
                h_next = taken * min(GROW_MAX, max(SHRINK_MIN, factor))
            elif petsc_adapt:
                h_next = ts.getTimeStep()              # TSAdapt's proposal
            eqs.accepted(ts.getSolution())
            self._accept(ctrl, t, h, taken, h_next)
            self.h_next = h_next
            observer(ctrl.t, eqs.split(ts.getSolution(), xq),
                     eqs.split(ts.getSolution2()[1], xv))

    def _accept(self, ctrl, t, h, taken, h_next):
        """Account an accepted TSStep of length ``taken`` (≤ the attempted h: ALPHA2 shortens
        a step whose Newton iteration failed). On the grid the next TSStep attempts the rest
        of the grid interval again (ALPHA2 shortens it again if it must)."""
        if taken < h * (1.0 - 1e-12):
            ctrl.reaches = False
            ctrl.h_try = taken
        ctrl.accept(None if ctrl.grid else h_next)

    def _function(self, ts, t, U, V, A, F):
        """The I2Function: the equations' residual, zero in the start-up half steps ALPHA2
        takes after a restart (:class:`~.alpha2.Alpha2State`)."""
        if self.alpha2 is not None and self.alpha2.skipping:
            F.zeroEntries()
            return
        self.eqs.function(ts, t, U, V, A, F)

    def _step(self, ts, t, h):
        """One TSStep; a diverged TS or a failed callback raises IntegrationError."""
        try:
            ts.step()
        except PETSc.Error as exc:               # an exception raised in a callback
            cause = exc.__cause__ if exc.__cause__ is not None else exc
            if not isinstance(cause, PETSc.Error) and not isinstance(cause, RuntimeError):
                raise cause from None            # e.g. an interrupt request: unchanged
            raise IntegrationError(self.method, ts.getTime(), ts.getTimeStep(),
                                   f"TS step failed: {cause}") from exc
        reason = ts.getConvergedReason()
        if reason < 0:
            from .static import snes_reason
            raise IntegrationError(self.method, ts.getTime(), ts.getTimeStep(),
                                   f"TS diverged: {_reason_name(reason)} (reason {reason}) "
                                   f"after {ts.getStepRejections()} rejected steps (a failed "
                                   f"Newton solve retries the step with a smaller one); last "
                                   f"Newton solve: {snes_reason(ts.getSNES().getConvergedReason())}")

    def _consistent_start(self, stats):
        """The TLISMNI core's consistent state (q0, q̇0, q̈0, λ0) at t = 0 (eqs. 18, 19, 17)."""
        from .tlismni_core import TLISMNICore, TLISMNIError

        m, s = self.model, self.settings
        q0, v0 = m.initial_state()
        core = TLISMNICore(m, m.constraints, tol=s.newton_rtol, max_iter=s.newton_max_it,
                           prefix=self.prefix + "tlismni_")
        try:
            st = self.consistent_start(core, q0, v0, stats)
        except TLISMNIError as exc:
            core.destroy()
            raise IntegrationError(self.method, 0.0, s.dt or 0.0,
                                   f"consistent initial state: {exc}") from None
        finally:
            stats.inner_loop_calls = core.calls
            for o in (q0, v0):
                o.destroy()
        return st, core

    # ------------------------------------------------------------------ TS set-up
    def _setup_ts(self, eqs, F, J, n_global, dt, near_null=None) -> PETSc.TS:
        """ALPHA2 with the scene's Newton settings and ρ∞ (checked, DESIGN §7)."""
        s = self.settings
        ts = PETSc.TS().create(comm=self.comm)
        ts.setOptionsPrefix(self.prefix)
        ts.setType(PETSc.TS.Type.ALPHA2)
        ts.setI2Function(self._function, F)
        ts.setI2Jacobian(eqs.jacobian, J, J)
        ts.setTime(0.0)
        ts.setTimeStep(dt)
        ts.setMaxTime(s.t_end)
        ts.setMaxSteps(10**9)
        ts.setExactFinalTime(PETSc.TS.ExactFinalTime.MATCHSTEP)
        ts.setMaxSNESFailures(-1)
        ts.setMaxStepRejections(s.max_rejections)
        ts.setErrorIfStepFails(False)            # divergence is reported by the reason
        snes = ts.getSNES()
        self.linear_solver = configure_snes(snes, s, n_global, near_null, J,
                                            symmetric=self.model.symmetric_tangent,
                                            nearly_symmetric=not self.model.constraints,
                                            model=None if self.model.constraints else self.model)
        petsc_adapt = s.tol is not None and s.error_norm == "petsc"
        internal = {"ts_alpha_radius": s.rho_infinity,
                    "ts_adapt_type": "basic" if petsc_adapt else "none"}
        if s.jacobian_lag > 1:                   # modified Newton (SNESSetLagJacobian)
            internal.update(snes_lag_jacobian=s.jacobian_lag, snes_lag_jacobian_persists=True)
        with scoped_options(self.prefix, internal) as opts:
            ts.setFromOptions()
            rho = opts.getReal(self.prefix + "ts_alpha_radius")
        if petsc_adapt:
            ts.setTolerances(rtol=s.tol, atol=s.tol)
        checked = checked_parameters(ts, rho)
        if isinstance(checked, str):
            ts.destroy()
            raise IntegrationError(self.method, 0.0, dt, checked)
        self.parameters.update(checked)
        self.factorization = factorization(snes.getKSP())     # "lu", "cholesky" or None
        self.newton_ksp = snes.getKSP()           # Integrator.run records a solver switch
        return ts


class _PositionError:
    """ALPHA2's local error estimate (TSEvaluateWLTE_Alpha) on the node positions (module
    docstring): keeps the last two accepted position arrays; reductions are maxima (exact,
    identical on any number of ranks)."""

    def __init__(self, model, st):
        from .collectives import Collectives

        self.coll = Collectives(model.comm)
        self.mask = position_mask(model)
        self.work = model.create_vec()
        q0 = st.q.getArray(readonly=True)[self.mask]
        v0 = st.qdot.getArray(readonly=True)[self.mask]
        a0 = st.qddot.getArray(readonly=True)[self.mask]
        self.x0 = q0.copy()
        self._taylor = (v0.copy(), a0.copy())          # for the first step's X_{-1}
        self.xm1 = None
        self.h_prev = None

    def _positions(self, ts, eqs):
        return eqs.split(ts.getSolution(), self.work).getArray(readonly=True)[self.mask]

    def error(self, ts, eqs, h, tol) -> float:
        x1 = self._positions(ts, eqs)
        if self.xm1 is None:                           # X_{-1} = q0 − h q̇0 + h² q̈0 / 2
            v0, a0 = self._taylor
            xm1, h_prev = self.x0 - h * v0 + 0.5 * h * h * a0, h
        else:
            xm1, h_prev = self.xm1, self.h_prev
        a = 1.0 + h_prev / h
        e = x1 / a - self.x0 / (a - 1.0) + xm1 / (a * (a - 1.0))
        w = np.abs(e) / (tol * np.maximum(1.0, np.abs(x1)))
        self._x1, self._h = x1, h
        return self.coll.max(float(w.max(initial=0.0)))

    def accept(self, ts, eqs):
        self.xm1, self.x0, self.h_prev = self.x0, self._x1, self._h

    def state(self, layout) -> dict:
        """The last two accepted position arrays (or the Taylor data before the first step)
        and the last step, layout-independent."""
        def full(a):
            out = np.zeros(self.mask.size)
            out[self.mask] = a
            return layout.gather(out)
        d = {"x0": full(self.x0), "h_prev": self.h_prev}
        if self.xm1 is None:
            d.update(v0=full(self._taylor[0]), a0=full(self._taylor[1]))
        else:
            d["xm1"] = full(self.xm1)
        return d

    @classmethod
    def restored(cls, model, state, layout):
        self = cls.__new__(cls)
        from .collectives import Collectives

        self.coll = Collectives(model.comm)
        self.mask = position_mask(model)
        self.work = model.create_vec()
        part = lambda k: layout.scatter(state[k])[self.mask]          # noqa: E731
        self.x0 = part("x0")
        self.h_prev = None if state["h_prev"] is None else float(state["h_prev"])
        self.xm1 = part("xm1") if "xm1" in state else None
        self._taylor = None if "xm1" in state else (part("v0"), part("a0"))
        return self

    def destroy(self):
        self.work.destroy()


def _reason_name(reason: int) -> str:
    names = {v: k for k, v in vars(PETSc.TS.ConvergedReason).items() if isinstance(v, int)}
    return names.get(reason, "unknown")
