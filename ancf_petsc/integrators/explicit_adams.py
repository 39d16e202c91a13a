"""Explicit variable-order, variable-step Adams PECE on the TLISMNI state space.

Scene method ``explicit_adams``.

Paper §6.1 names the explicit predictor–corrector Adams method as the classical MBS
integrator; this is that method in the form of Shampine & Gordon's DE/STEP (Shampine and
Gordon 1975, see :mod:`.de_adams` for the formulas): Adams–Bashforth predictor of order k,
evaluation, Adams–Moulton corrector of order k + 1 (local extrapolation), evaluation; the
order (1..``max_order``) and the step are chosen from the error estimates at orders k − 2,
k − 1, k (and k + 1 after constant steps) formed with the modified divided differences.

The ODE is the state-space form ẏ = f(y, t), y = (q, q̇), of paper §7, evaluated by the
TLISMNI inner loop (:class:`~.state_space.TLISMNIStateSpace`, paper §6.3, eqs. 18, 19, 17):
each evaluation keeps the independent entries of its argument, recomputes the dependent
coordinates and velocities from the constraints and returns (y consistent, (q̇, q̈)). So
the two evaluations of a step are

    P:  p from the Adams–Bashforth formula on every free coordinate
    E:  (y_p, f_p) = inner loop at (t_{n+1}, p)
    C:  y = p + h g_{k+1} (f_p − φ^p_1)
    E:  (y_c, f_c) = inner loop at (t_{n+1}, y);  y_{n+1} = y_c (consistent)

and the accepted state satisfies the constraints at position, velocity and acceleration
level. The error norm is paper §7's sqrt(Σ_i [(Δy)_i / max(1, |y_i|)]²) over the
independent components (both q_i and q̇_i, the partition current at the evaluation), with
the tolerance ``tol``; the (up to three) norms of a step's error estimates are reduced in
one collective call (one more for the order-(k + 1) estimate after constant steps), and every
decision follows from these global values, so all ranks take the same steps.

Run control (the shared :class:`~.step_control.StepController`, free mode): ``dt`` is the
first step, ``dt_max`` caps the step (default t_end), a step ending within 0.1 % of t_end
(or beyond) ends exactly there; a rejected step is retried with the smaller one DE chose
(counted in ``steps_rejected``). The run fails with :class:`~.base.IntegrationError`
(naming t, the step and the reason) on an inner-loop failure, a non-finite state or
derivative, a proposed step below ``dt_min`` or exhausting ``max_steps`` (accepted plus
rejected attempts).

DE's stiffness indicator (order ≤ 4 for 50 consecutive accepted steps) sets the stiffness
flag and ``stiffness_history`` records [t, 1, 0] (a one-line warning is printed at the first
onset); the flag clears with the next step of higher order ([t, 0, 0]); the history starts
with [0, 0, 0] as for tlismni_adams. ``stiff_steps`` counts the accepted steps with the
flag set. The explicit method keeps running (it is merely inefficient on stiff problems).

Counters: ``outer_iterations`` = corrector evaluations (the second E of the accepted
steps); ``inner_loop_calls``, ``newton_iterations``, ``repartitions`` from the state space.
During :meth:`run` the attributes ``state_space`` (its ``state`` is the accepted
:class:`~.tlismni_core.ConsistentState` when the observer is called, its ``core`` the
TLISMNI core, e.g. for ``core.residuals``) and ``parameters`` are available.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .base import IntegrationError, Integrator, RunStats
from .checkpointing import StateLayout, core_state, restore_core
from .de_adams import DEAdams, DEAdamsError
from .settings import Settings, method_settings
from .state_space import TLISMNIStateSpace
from .step_control import StepController, first_step


class _NonFinite(RuntimeError):
    pass


class _Inverted(RuntimeError):
    """An evaluated state has an inverted element (the attempt is rejected)."""


def explicit_adams_parameters(table) -> "Settings":
    """The typed settings of an explicit_adams ``[integrator]`` table (schema defaults where
    a key is absent)."""
    return method_settings(table)


class ExplicitAdams(Integrator):
    method = "explicit_adams"

    def __init__(self, model, settings, prefix: str = "ancf_"):
        super().__init__(model, settings, prefix)
        self.parameters.update(dt_max=self.settings.dt_max or self.settings.t_end)

    def _run(self, observer, stats: RunStats):
        from .tlismni_core import TLISMNIError

        s, P = self.settings, self.parameters
        ss = TLISMNIStateSpace(self.model, s, self.prefix, cond_max=s.cond_max)
        self.state_space = ss
        solver = ctrl = None
        self.layout = L = StateLayout(self.model)
        r = self._restored
        try:
            if r is None:
                y, f = ss.start(ss.initial(), s.initial_velocity)
                if not ss.all_finite(y, f):
                    raise _NonFinite("non-finite initial state or derivative")
                self._record_start(ss, stats)
                n = ss.n
                self.first_step = s.dt or first_step(self.coll, s.t_end, s.dt_max, s.tol,
                                                     y[:n][ss.positions], f[n:][ss.positions])
            else:
                L.check(r["coordinates"])
                self.first_step = r["first_step"]
            ctrl = StepController(self.method, s.t_end, self.first_step, grid=False,
                                  max_steps=s.max_steps, dt_min=s.dt_min, dt_max=P["dt_max"])
            solver = DEAdams(2 * ss.n, s.tol, self._norm, s.max_order)
            self.ctrl, self.solver = ctrl, solver
            if r is None:
                ss.observe(observer, 0.0, y)
                solver.start(0.0, y, f, self.first_step)
                stats.stiffness_history.append([0.0, 0, 0])
            else:                                  # continue from a checkpoint
                ctrl.restore(r["controller"])
                restore_core(ss.core, r["core"])
                solver.start(ctrl.t, np.zeros(2 * ss.n), np.zeros(2 * ss.n), 1.0)
                solver.restore(r["solver"], L.scatter_y)
            while not ctrl.done:
                _, h = ctrl.trial(solver.h)
                ctrl.check_step(h, f"order {solver.k}, {solver.n_rejected} rejected steps")
                solver.h = h                       # DE attempts exactly the controller's step
                try:
                    res = solver.step(lambda tt, yy: self._evaluate(ss, tt, yy))
                except _Inverted as exc:           # before DE accepted anything: retry h/2
                    solver.h = 0.5 * h
                    solver.n_rejected += 1
                    ctrl.reject(str(exc), 0.5)
                    continue
                if not res.accepted:
                    ctrl.reject(f"local error {res.error:.3e} > tol = {s.tol:g}",
                                res.h_next / h)
                    continue
                ctrl.accept(res.h_next)
                solver.t = ctrl.t                  # exactly t_end at the end
                self._record_stiffness(stats, res)
                ss.observe(observer, ctrl.t, solver.y)
        except TLISMNIError as exc:
            t, h = (ctrl.t, ctrl.h) if ctrl else (0.0, s.dt or 0.0)
            raise IntegrationError(self.method, t, h, f"inner loop: {exc}") from None
        except (_NonFinite, DEAdamsError) as exc:
            t, h = (ctrl.t, ctrl.h) if ctrl else (0.0, s.dt or 0.0)
            raise IntegrationError(self.method, t, h, str(exc)) from None
        finally:
            if ctrl is not None:
                stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            ss.fill_stats(stats)
            ss.destroy()
        stats.outer_iterations = solver.n_corrections
        stats.t_final = ctrl.t
        self.max_order_used = solver.max_order_used

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The base parts, the step controller, the whole DE state (y, φ, ψ, order, step,
        counters) and the partition."""
        d = super().checkpoint_state()
        d.update(coordinates=self.layout.coordinates, first_step=self.first_step,
                 controller=self.ctrl.state(), solver=self.solver.state(self.layout.gather_y),
                 core=core_state(self.state_space.core))
        return d

    # ------------------------------------------------------------------ pieces
    def _evaluate(self, ss, t, y_guess):
        """(y consistent, ẏ) by the inner loop; non-finite results fail on every rank."""
        y, f = ss.evaluate(t, y_guess)
        if not ss.all_finite(y, f):
            raise _NonFinite(f"non-finite state or derivative at t = {t:.6g}")
        why = self.inverted(t, ss.coordinates(y))
        if why:
            raise _Inverted(why)
        return y, f

    def _norm(self, rows, y):
        """Paper §7 norms of the rows of ``rows`` over the independent entries, weights
        max(1, |y_i|); reproducible collective reductions (every rank, any rank count)."""
        mask = self.state_space.independent_mask()
        w = rows[:, mask] / np.maximum(1.0, np.abs(y[mask]))
        return self.coll.norms2(w)

    def _record_stiffness(self, stats, res):
        stats.stiff_steps += int(res.stiff)
        if int(res.stiff) == stats.stiffness_history[-1][1]:
            return
        stats.stiffness_history.append([float(res.t), int(res.stiff), 0])
        if res.stiff and len(stats.stiffness_history) == 2:        # the first onset only
            PETSc.Sys.Print(f"explicit_adams: the problem appears stiff at t = {res.t:.6g} s "
                            f"(order <= 4 for 50 consecutive steps, step {res.h:.3g} s); "
                            "an implicit method (tlismni_hht, ts_alpha) may be faster",
                            comm=self.comm)
