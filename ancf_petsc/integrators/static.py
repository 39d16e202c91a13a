"""Static equilibrium Q_int(e) = Q_ext(t) by Newton (PETSc SNES) with load stepping.

The load follows the scene's ramps in pseudo-time: load steps on the grid t_k = k·dt up to
t_end (the shared :class:`~.step_control.StepController`), each solved from the previous
equilibrium. A step whose Newton iteration diverges is retried with half the increment
(counted as rejected) down to dt/2^max_halvings, the increment doubling back toward dt after
every converged sub-step; then the run fails loudly. ``max_steps`` bounds the load steps
(a grid that needs more is refused before the first solve).
"""

from __future__ import annotations

from petsc4py import PETSc

from .base import IntegrationError, Integrator, RunStats
from .solvers import configure_snes
from .step_control import StepController


class StaticSolver(Integrator):
    method = "static"

    def _run(self, observer, stats: RunStats):
        m, s = self.model, self.settings
        if m.constraints:
            raise IntegrationError(self.method, 0.0, s.dt,
                                   "the static solver does not handle joints and rigid bodies "
                                   f"({len(m.constraints)} constraints); use a dynamic method")
        ctrl = StepController(self.method, s.t_end, s.dt, grid=True, max_steps=s.max_steps,
                              max_halvings=s.max_halvings)
        x, _ = m.initial_state()
        f = m.create_vec()
        J = m.create_mat()
        t_load = [0.0]
        snes = PETSc.SNES().create(comm=self.comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(lambda snes, X, F: m.residual(t_load[0], X, None, F), f)
        snes.setJacobian(lambda snes, X, A, P: m.jacobian(t_load[0], X, None, 0.0, 0.0, P), J, J)
        configure_snes(snes, s, m.dofmap.n_global)
        snes.setFromOptions()
        x_prev = x.duplicate()
        try:
            observer(0.0, x, None)
            while not ctrl.done:
                t_new, h = ctrl.trial()
                t_load[0] = t_new
                x.copy(x_prev)
                snes.solve(None, x)
                stats.newton_iterations += snes.getIterationNumber()
                reason = snes.getConvergedReason()
                if reason <= 0:
                    x_prev.copy(x)
                    ctrl.reject(f"Newton diverged (SNES reason {reason})")
                    continue
                ctrl.accept()
                observer(ctrl.t, x, None)
        finally:
            stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            for o in (snes, J, f, x_prev, x):
                o.destroy()
        stats.t_final = ctrl.t
