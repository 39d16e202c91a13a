"""TLISMNI/Adams (paper §6.3, §7; method ``tlismni_adams``): constant third order, variable step.

State y = (q, q̇) on the free coordinates, ẏ = f(y, t) = (q̇, q̈), every evaluation one TLISMNI
inner loop (eqs. 18, 19, 17; :class:`~.state_space.TLISMNIStateSpace`), so each accepted y is
consistent at position, velocity and acceleration level. Step t_n → t_{n+1} = t_n + h:

1. **Predictor** (Adams–Bashforth, order p = 3 once three accepted points exist):
   y_pr = y_n + Σ_j β_j f_{n−j} (variable-step weights, :mod:`.adams_weights`); E: inner loop.
2. **Outer loop** (at most ``n_it`` = 5 corrector iterations, functional iteration, no force
   differentiation): y^{k} = y_n + γ_0 f(y^{k−1}) + Σ_{j≥1} γ_j f_{n+1−j} (Adams–Moulton,
   order 3: nodes t_{n+1}, t_n, t_{n−1}); E: inner loop. Converged when
   ‖(y^k − y^{k−1}) / Y‖ ≤ ``outer_tol`` (default tol/10), the norm of the error below.
3. **Error** (§7): |e| = sqrt(Σ_i [(y_cr − y_pr)_i / Y_i]²), Y_i = max(1, |y_cr,i|), over
   the independent components of y (positions and velocities of the N independent
   coordinates; ``error_components = "coordinates"``: positions only, the sum i = 1..N read
   literally); when the stiffness flag is set, over the non-stiff ones only (eq. 22).
   Accepted if |e| ≤ ``tol``. The convergence test of step 2 keeps every independent
   component (``convergence_test = "all"``); ``"non_stiff"`` drops the stiff ones there
   too, which on the §8.4 pendulum at E = 2e11 let unconverged stiff components through and
   took ten times more steps (docs/notes.md).
4. **Stiffness detection** (eqs. 20–21, :class:`~.stiffness.StiffnessDetector`) from
   ẏ_n, ẏ_{n−1}, ẏ_{n−2} at every step, η = ``eta``, ``stiff_steps`` consecutive steps.
   ``stiffness_history`` lists [t, flag, number of stiff components] at t = 0 and at every
   change of the flag; ``step_log`` (written to the result file under /integrator) has t, h,
   |e|, outer iterations, flag and stiff-component count of every accepted step.

**Options beyond the paper.** ``outer = "newton"`` solves the corrector by Newton's
method (:mod:`.newton_outer`) on the velocities with q = p_q + γ₀ q̇ enforced, instead of the
functional iteration bounded by h·ω_max ≲ 1. ``order = 2`` uses AB2 / AM2 (the trapezoidal
corrector): AM3 is not A-stable (Dahlquist), its amplification factor tends to 1.72 as
h·ω → ∞, so on an undamped stiff model the third-order method stays bounded by stability
even with Newton (measured on the §8.4 pendulum at E = 2e11 over 0.01 s with
error_components = "coordinates": order 3 took 144 419 steps and its midpoint vibration
grew to 4e-5 m; order 2 took 128 steps, h·ω_max ≈ 80, and kept the 4.7e-7 m vibration).

**Start procedure.** The history grows from one point: the first step is Euler predictor /
trapezoidal corrector (p = 1), the second AB2 / AM3 (p = 2), then AB3 / AM3 (p = 3). The
first step is the scene's ``dt``; error control takes over from there.

**Step-size rule** (the paper defers to ref. [30]; ours, stated): after every attempt
r = 0.9 (tol / |e|)^{1/(p+1)} (the corrector − predictor difference is O(h^{p+1})).
Accepted: h ← h · min(2, max(0.5, r)), no increase if the outer loop needed all n_it
iterations, never above the cap left by the last outer-loop failure (0.9 h_fail, relaxed
by 2 % per accepted step), never above ``dt_max``; the last step shortened (or stretched by < 0.1 %) to end
at t_end. ``fixed_step``: h = dt throughout, nothing rejected, a failure is an error. Rejected for
the error: h ← h · max(0.2, min(0.9, r)). Rejected because the outer loop did not converge,
the inner loop failed or a value is not finite: h ← h/2. Below ``dt_min`` or beyond
``max_steps`` attempts the run fails with :class:`~.base.IntegrationError` (time, step,
reason). The step bookkeeping (landing on t_end, dt_max, dt_min, max_steps) is the shared
:class:`~.step_control.StepController` (free mode; grid mode for ``fixed_step``).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .adams_weights import bashforth, moulton
from .base import IntegrationError, Integrator, RunStats
from .checkpointing import StateLayout, core_state, restore_core
from .newton_outer import FUNCTIONAL_HINT
from .state_space import TLISMNIStateSpace
from .step_control import StepController, first_step
from .stiffness import StiffnessDetector

ORDER = 3
CAP_FACTOR, CAP_RELAX = 0.9, 1.02
"""After an outer-loop failure at step h, later steps stay below CAP_FACTOR·h, a cap that
relaxes by CAP_RELAX per accepted step (so the step does not oscillate about the
convergence limit of the functional iteration, where every other attempt fails)."""


class _Rejected(Exception):
    """An attempt that must be retried with a smaller step (reason, factor)."""

    def __init__(self, reason: str, factor: float):
        super().__init__(reason)
        self.reason, self.factor = reason, factor


class TLISMNIAdams(Integrator):
    method = "tlismni_adams"

    def __init__(self, model, settings, prefix: str = "ancf_"):
        super().__init__(model, settings, prefix)
        s = self.settings
        self.parameters.update(outer_tol=s.outer_tol or s.tol / 10.0,
                               dt_max=s.dt_max or s.t_end)

    def _run(self, observer, stats: RunStats):
        from .tlismni_core import TLISMNIError

        s, P = self.settings, self.parameters
        ss = TLISMNIStateSpace(self.model, s, self.prefix, s.cond_max)
        self.state_space = ss
        self.outer_newton = None
        if s.outer == "newton":
            from .newton_outer import OuterNewton
            self.outer_newton = OuterNewton(ss.core, self.prefix)
        n = ss.n
        det = StiffnessDetector(2 * n, n, s.eta, s.stiff_steps, s.s_guard, s.stiff_repeats,
                                allmax=ss.allmax, allany=self.coll.any)
        self.detector = det
        log = {"t": [], "h": [], "error": [], "outer": [], "flag": [], "stiff": []}
        self.step_log = log
        self.layout = StateLayout(self.model)
        t, ctrl = 0.0, None
        try:
            if self._restored is None:
                y, f = ss.start(ss.initial(), s.initial_velocity)
                self._record_start(ss, stats)
                self.first_step = s.dt or first_step(self.coll, s.t_end, s.dt_max, s.tol,
                                                     y[:n][ss.positions], f[n:][ss.positions])
            ctrl = StepController(self.method, s.t_end, self.first_step if self._restored is None
                                  else self._restored["first_step"], grid=s.fixed_step,
                                  max_steps=s.max_steps, dt_min=s.dt_min, dt_max=P["dt_max"])
            self.ctrl = ctrl
            if self._restored is None:
                ss.observe(observer, 0.0, y)
                times, derivs = deque([0.0], maxlen=3), deque([f], maxlen=3)   # eq. 20 needs 3
                stats.stiffness_history.append([0.0, 0, 0])
                stiff = np.zeros(2 * n, dtype=bool)
                h_cap = np.inf
            else:
                y, f, times, derivs, stiff, h_cap = self._resume(ss, ctrl, det, log)
            while not ctrl.done:
                t = ctrl.t
                t_new, h_try = ctrl.trial()
                conv_mask = ss.independent_mask().copy()
                if s.error_components == "coordinates":
                    conv_mask[n:] = False
                mask = conv_mask & ~stiff
                if s.convergence_test == "non_stiff":
                    conv_mask = mask
                try:
                    y_new, f_new, err, outer, p = self._attempt(ss, times, derivs, y, t, h_try,
                                                                 mask, conv_mask, stats)
                    why = self.inverted(t_new, ss.coordinates(y_new))
                    if why:
                        raise _Rejected(why, 0.5)
                except (_Rejected, TLISMNIError) as rej:
                    reason = rej.reason if isinstance(rej, _Rejected) else f"inner loop: {rej}"
                    if s.fixed_step:
                        raise IntegrationError(self.method, t, h_try, reason) from None
                    if isinstance(rej, _Rejected):
                        h_cap = min(h_cap, CAP_FACTOR * h_try)   # the outer loop's limit
                    ctrl.reject(reason, 0.5)
                    continue
                r = 0.9 * (s.tol / max(err, 1e-300)) ** (1.0 / (p + 1))
                if err > s.tol and not s.fixed_step:
                    ctrl.reject(f"error |e| = {err:.3e} > tol = {s.tol:g}", max(0.2, min(0.9, r)))
                    continue
                # accepted
                y, f = y_new, f_new
                grow = min(2.0, max(0.5, r)) if outer < s.n_it else min(1.0, max(0.5, r))
                ctrl.accept(None if s.fixed_step else min(h_try * grow, max(h_cap, h_try)))
                t = ctrl.t
                times.append(t)
                derivs.append(f)
                h_cap *= CAP_RELAX
                if s.stiffness_detection and len(derivs) == 3:
                    det.update(derivs[2], derivs[1], derivs[0], ss.independent_mask())
                    stiff = det.stiff()
                n_stiff = self.coll.count(int(stiff.sum()))
                stats.stiff_steps += int(det.flag)
                if int(det.flag) != stats.stiffness_history[-1][1]:
                    stats.stiffness_history.append([t, int(det.flag), n_stiff])
                for k, v in zip(log, (t, h_try, err, outer, int(det.flag), n_stiff)):
                    log[k].append(v)
                self._now = (y, times, derivs, h_cap)
                ss.observe(observer, t, y)
        except TLISMNIError as exc:             # at t = 0: no consistent initial state
            raise IntegrationError(self.method, t, s.dt or 0.0, f"inner loop: {exc}") from None
        finally:
            if ctrl is not None:
                stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            ss.fill_stats(stats)
            if self.outer_newton is not None:
                stats.factorizations += self.outer_newton.factorizations
                self.outer_newton.destroy()
        stats.t_final = ctrl.t
        self._final = y
        ss.destroy()

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The base parts, the step controller, y_n, the last three (t, ẏ) of the Adams
        history, the outer-loop cap, the stiffness detector, the partition and the step log."""
        d = super().checkpoint_state()
        y, times, derivs, h_cap = self._now
        L, det = self.layout, self.detector
        d.update(coordinates=L.coordinates, first_step=self.first_step,
                 controller=self.ctrl.state(), y=L.gather_y(y), times=list(times),
                 derivs=L.gather_y(np.array(list(derivs))), h_cap=h_cap,
                 detector=det.state(L.gather_y), core=core_state(self.state_space.core),
                 step_log={k: np.asarray(v) for k, v in self.step_log.items()})
        return d

    def _resume(self, ss, ctrl, det, log):
        """The loop variables from the checkpoint being restored (:meth:`checkpoint_state`)."""
        r, L = self._restored, self.layout
        L.check(r["coordinates"])
        self.first_step = r["first_step"]
        ctrl.restore(r["controller"])
        restore_core(ss.core, r["core"])
        det.restore(r["detector"], L.scatter_y)
        for k in log:
            log[k].extend(np.asarray(r["step_log"][k]).tolist())
        derivs = deque([L.scatter_y(row) for row in r["derivs"]], maxlen=3)
        times = deque([float(t) for t in r["times"]], maxlen=3)
        stiff = det.stiff() if self.settings.stiffness_detection else np.zeros(2 * ss.n, bool)
        return L.scatter_y(r["y"]), derivs[-1], times, derivs, stiff, float(r["h_cap"])

    def _attempt(self, ss, times, derivs, y_n, t, h, mask, conv_mask, stats):
        """One step from (t, y_n); returns (y, f, |e|, outer iterations, predictor order) or
        raises _Rejected. Collective."""
        s = self.settings
        outer_tol = self.parameters["outer_tol"]
        p = min(len(times), s.order)                     # predictor order 1, 2, (3)
        q = min(p + 1, s.order)                          # corrector order 2, (3, 3)
        beta = bashforth(times, h, p)
        gamma = moulton(times, h, q)
        t_new = t + h
        y_pr = y_n + _combine(beta, list(derivs)[-p:])
        y_pr, f_k = ss.evaluate(t_new, y_pr)
        if not ss.all_finite(y_pr, f_k):
            raise _Rejected("non-finite predictor evaluation", 0.5)
        past = y_n + _combine(gamma[:-1], list(derivs)[len(derivs) - (q - 1):])
        y_prev, converged, change = y_pr, False, np.inf
        g0, n = gamma[-1], ss.n
        newton = self.outer_newton
        if newton is not None:                # Newton on q̇ with q = p_q + γ₀ q̇ (newton_outer)
            newton.new_step()
            v = past[n:] + g0 * f_k[n:]
        for k in range(1, s.n_it + 1):
            if newton is None:
                y_k, f_k = ss.evaluate(t_new, past + g0 * f_k)
            else:
                y_k, f_k = ss.evaluate(t_new, np.concatenate([past[:n] + g0 * v, v]))
            stats.outer_iterations += 1
            if not ss.all_finite(y_k, f_k):
                raise _Rejected(f"non-finite corrector evaluation (outer iteration {k})", 0.5)
            change = ss.weighted_norm(y_k - y_prev, y_k, conv_mask)
            y_prev = y_k
            if change <= outer_tol:
                converged = True
                break
            if newton is not None:
                g = y_k[n:] - past[n:] - g0 * f_k[n:]
                g_norm = self.coll.max(float(np.abs(g[conv_mask[n:]]).max(initial=0.0)))
                try:
                    v = y_k[n:] + newton.correction(ss.state, g, g_norm, g0, g0 * g0)
                except np.linalg.LinAlgError as exc:
                    raise _Rejected(f"outer Newton: {exc}", 0.5) from None
        if not converged:
            raise _Rejected(f"outer loop did not converge in n_it = {s.n_it} iterations "
                            f"(last change {change:.3e} > outer_tol {outer_tol:.3g})"
                            + ("" if newton is not None else FUNCTIONAL_HINT), 0.5)
        err = ss.weighted_norm(y_k - y_pr, y_k, mask)
        return y_k, f_k, err, k, p


def _combine(weights, vectors):
    out = weights[0] * vectors[0]
    for w, v in zip(weights[1:], vectors[1:]):
        out = out + w * v
    return out


__all__ = ["TLISMNIAdams", "ORDER"]
