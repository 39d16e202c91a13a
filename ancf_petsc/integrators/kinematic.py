"""Kinematic analysis of a fully constrained, driven mechanism (method ``kinematic``).

A mechanism whose independent constraint equations are as many as its free coordinates
(n_free − m = 0, e.g. a crank-driven slider crank of rigid reference-node bodies) has no
degrees of freedom: its motion follows from the constraints alone. On the grid t_k = k·dt
(the last step shortened to end at t_end; the shared :class:`~.step_control.StepController`)
the TLISMNI core (:class:`~.tlismni_core.TLISMNICore`) solves

* positions: Newton on C(q, t_k) = 0 (paper eq. 18, every coordinate dependent), started
  from the second-order Taylor prediction q + h q̇ + ½ h² q̈ of the previous solution;
* velocities: C_q q̇ = −C_t (eq. 19);
* accelerations and multipliers: [[M, C_qᵀ], [C_q, 0]] [q̈; λ] = [Q; Q_c] (eq. 17), so the
  declared forces (gravity, elasticity) give the joint reactions λ;

and calls ``observer(t_k, q, q̇)``. A mechanism with degrees of freedom (n_free − m ≠ 0)
is rejected before any step with an :class:`~.base.IntegrationError` naming both counts.
Newton tolerance: ``newton_rtol`` · max(1, ‖q‖∞) on ‖C‖∞, at most ``newton_max_it``
iterations (the core repartitions once and retries before failing); a failure is an error
(no retry: the motion is prescribed).
"""

from __future__ import annotations

from .base import IntegrationError, Integrator, RunStats
from .checkpointing import StateLayout
from .step_control import StepController


class Kinematic(Integrator):
    method = "kinematic"

    def _run(self, observer, stats: RunStats):
        from .tlismni_core import TLISMNICore, TLISMNIError

        m, s = self.model, self.settings
        n = m.dofmap.n_global
        n_eq = sum(c.n_eq for c in m.constraints)
        if n - n_eq != 0:
            raise IntegrationError(
                self.method, 0.0, s.dt,
                f"the mechanism is not fully constrained: {n} free coordinates and {n_eq} "
                f"constraint equations ({n - n_eq:+d} degrees of freedom; method 'kinematic' "
                f"needs 0: add drivers/joints, or use a dynamic method)")
        ctrl = StepController(self.method, s.t_end, s.dt, grid=True, max_steps=s.max_steps)
        core = TLISMNICore(m, m.constraints, tol=s.newton_rtol, max_iter=s.newton_max_it,
                           prefix=self.prefix + "tlismni_")
        q, v = m.initial_state()
        st = None
        guess = q.duplicate()
        self.ctrl, self.core, self.layout = ctrl, core, StateLayout(m)
        try:
            if self._restored is None:
                st = core.consistent_state(0.0, q, v)
                stats.newton_iterations += st.newton_iterations
                self.state = st
                observer(0.0, st.q, st.qdot)
            else:
                st = self.state = self._resume(core, ctrl)
            while not ctrl.done:
                t_new, h = ctrl.trial()
                st.q.copy(guess)
                guess.axpy(h, st.qdot)
                guess.axpy(0.5 * h * h, st.qddot)
                new = core.consistent_state(t_new, guess, st.qdot)
                core.release(st)
                st = self.state = new
                ctrl.accept()
                stats.newton_iterations += st.newton_iterations
                observer(ctrl.t, st.q, st.qdot)
        except TLISMNIError as exc:
            raise IntegrationError(self.method, ctrl.t, ctrl.h_try if ctrl.attempts else s.dt,
                                   str(exc)) from None
        finally:
            stats.steps_accepted = ctrl.accepted
            stats.inner_loop_calls = core.calls
            stats.factorizations = core.factorizations
            core.release(st)
            for o in (q, v, guess):
                o.destroy()
            core.destroy()
        stats.t_final = ctrl.t

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The base parts, the step controller, the solved state (q, q̇, q̈, λ) and the
        core's counters."""
        from .checkpointing import RowLayout, core_state

        d = super().checkpoint_state()
        L, st = self.layout, self.state
        d.update(coordinates=L.coordinates, controller=self.ctrl.state(),
                 core=core_state(self.core),
                 lam=RowLayout(self.core.cs).gather(st.lam.getArray(readonly=True)),
                 **{k: L.gather(getattr(st, k).getArray(readonly=True))
                    for k in ("q", "qdot", "qddot")})
        return d

    def _resume(self, core, ctrl):
        from .checkpointing import RowLayout, restore_core

        r, L = self._restored, self.layout
        L.check(r["coordinates"])
        ctrl.restore(r["controller"])
        restore_core(core, r["core"])
        return core.state_from(ctrl.t, *(L.scatter(r[k]) for k in ("q", "qdot", "qddot")),
                               RowLayout(core.cs).scatter(r["lam"]))
