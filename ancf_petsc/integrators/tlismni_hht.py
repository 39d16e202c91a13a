"""TLISMNI/HHT: the HHT-α method on the independent coordinates (method ``tlismni_hht``).

Paper §6 (eqs. 17–19) and DESIGN §5: "Newmark-type update of independent coordinates with the
HHT-α weighted equilibrium, iterated on accelerations with the constant mass matrix as the
iteration matrix (no force differentiation)". Nominal step dt on the grid t_k = k·dt (the last
step ends at t_end, never longer than dt); no error control, but a rejected step is retried
with halved steps inside the same grid interval.

Notation. For a consistent state (q, q̇) at time t the TLISMNI core
(:class:`~.tlismni_core.TLISMNICore`) solves eq. 17,
[[M, C_qᵀ], [C_q, 0]] [ã; λ] = [Q(q, q̇, t); Q_c], i.e. ã = M⁻¹(Q − C_qᵀλ): the *physical*
acceleration, M constant. The HHT method (Hilber, Hughes, Taylor 1977) carries an
*algorithmic* acceleration a (a_0 = ã_0) and, with α ∈ [−1/3, 0],

    β = (1 − α)² / 4,   γ = (1 − 2α) / 2,

advances the coordinates with the Newmark formulas (:func:`newmark_update`)

    q_{n+1} = q_n + h q̇_n + h² [(½ − β) a_n + β a_{n+1}]                    (N1)
    q̇_{n+1} = q̇_n + h [(1 − γ) a_n + γ a_{n+1}]                             (N2)

and the HHT-α weighted equilibrium, in which α weights the *whole* generalized force
F = Q − C_qᵀλ (applied, elastic and constraint forces, as in HHT-I3 of Negrut et al. 2007)
between the two ends of the step (:func:`hht_acceleration`):

    M a_{n+1} = (1 + α) F_{n+1} − α F_n,  i.e. with M constant
    a_{n+1} = (1 + α) ã_{n+1} − α ã_n                                       (H)

where ã_{n+1} = ã(q_{n+1}, q̇_{n+1}, t_{n+1}) from eq. 17 and ã_n is kept from the previous
step (one force evaluation per outer iteration; F_n is never recomputed). On the independent
coordinates this is exactly HHT-α applied to the underlying ODE q̈_i = ã_i(q_i, q̇_i, t) of
coordinate partitioning: second order for every α ∈ [−1/3, 0] (a_n approximates q̈ at
t_n + αh, which γ = ½ − α compensates), α = 0 the trapezoidal rule (no numerical damping),
α < 0 damping the high frequencies, spectral radius (1 + α)/(1 − α) at Ωh → ∞.

One step n → n+1 (:func:`hht_step`, free of PETSc):

1. predictor a⁰_{n+1} = a_n;
2. outer loop k = 0, 1, … (at most ``n_it``): (N1), (N2) with a^k_{n+1} on every free
   coordinate give q_guess, q̇_guess; the **inner loop** ``core.consistent_state(t_{n+1},
   q_guess, q̇_guess)`` keeps their independent entries and returns the consistent dependent
   coordinates (Newton on eq. 18), the velocities (eq. 19) and ã_{n+1}, λ_{n+1} (eq. 17);
   (H) gives a^{k+1}_{n+1}. This is the fixed-point iteration a ← M⁻¹[(1+α)F(a) − αF_n],
   i.e. Newton on M a − (1+α)F(a) + αF_n = 0 with the constant M as iteration matrix (the
   force derivatives dropped). Its contraction factor is ≈ (1+α)(β h² ‖M⁻¹K‖ + γ h ‖M⁻¹D‖)
   (K, D: stiffness and damping): on ẍ = −ω²x it converges iff (1 + α) β (ωh)² < 1
   (ωh < 1.84 at α = −0.3, < 2 at α = 0). Converged when
   ‖a^{k+1}_i − a^k_i‖∞ ≤ ``outer_tol`` · max(1, ‖a^{k+1}_i‖∞) over the independent entries;
   the accepted state is the last consistent state (q, q̇ consistent at position and
   velocity level, ã at acceleration level) and a_{n+1} = a^{k+1}_{n+1} (its Newmark
   mismatch with q_{n+1} is β h² times the last change, below the tolerance).
   Coordinate partition: at the predictor (first outer iteration of an attempt) the core
   re-selects the independent coordinates when the condition estimate of C_qd at the guess
   exceeds ``cond_max`` (default 5, much tighter than the core's 1e6): the contraction
   factor grows with the sensitivity of the dependent coordinates to the independent ones
   (e.g. a pendulum whose independent coordinate is −sin θ stalls near θ = −90°). The
   partition is then frozen for the remaining outer iterations (the condition check is off;
   only a failed Newton still repartitions): switching the independent set between
   iterations would mix Newmark values of different coordinates and could cycle at the level
   of the local truncation error. (N1), (N2) and (H) act on every free coordinate, so a new
   set starts from consistent values (a_n of a formerly dependent coordinate is the same
   α-weighted combination of physical accelerations).
3. rejection: no convergence within ``n_it`` outer iterations, an inner-loop failure
   (TLISMNIError) or a non-finite acceleration rejects the attempt (``steps_rejected``); it is
   retried from the same state with the step halved, at most ``max_halvings`` times below the
   nominal dt (h ≥ dt/2^max_halvings), then :class:`~.base.IntegrationError` names the time,
   the step and the last reason. After an accepted sub-step the step doubles again (never
   above dt); sub-steps end exactly on the next grid point t_k, so the run ends at t_end.
   ``max_steps`` bounds accepted + rejected attempts.

**Newton outer loop** (``outer = "newton"``, beyond the paper; :mod:`.newton_outer`): the
same residual g = a − [(1 + α) ã(a) − α ã_n] is solved by Newton's method with the analytic
tangent (M̂ = M + (1 + α)(βh² K + γh D) with the constraint terms), so the outer loop
converges at any ωh (measured on the §8.4 steel pendulum at E = 2e11, dt = 1e-4 s,
ω_max h ≈ 100: 2 outer iterations per step); on fast-rotating rigid mechanisms it converges
linearly at a rate ~ωh (the eq. 19 velocity projection is not in the tangent: 0.02 per
iteration for the rigid test pendulum at dt = 0.01 s). It is converged when the change of
the accelerations is below outer_tol·max(1, |a_i|) or moves the positions by less than the
inner loop's tolerance (β h² |Δa| ≤ newton_rtol·max(1, |q|)): stiff models carry
acceleration noise far above outer_tol·|a| (~1e-4 m/s² at E = 2e11).

Counters: ``outer_iterations`` (inner-loop solves in the steps, rejected attempts included),
``newton_iterations``, ``inner_loop_calls`` and ``repartitions`` from the core,
``steps_accepted``, ``steps_rejected``; the base class adds ``force_evaluations``
(model.residual_calls), ``jacobian_evaluations`` (0: no tangent is formed) and the wall time.
During :meth:`run` the attributes ``core`` (the TLISMNI core) and ``state`` (the accepted
:class:`~.tlismni_core.ConsistentState`, with ã and λ) are available to the observer, e.g. for
``core.residuals``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import IntegrationError, Integrator, RunStats
from .checkpointing import RowLayout, StateLayout, core_state, restore_core
from .newton_outer import FUNCTIONAL_HINT
from .step_control import StepController, grid_steps, trial_step

__all__ = ["TLISMNIHHT", "hht_parameters", "newmark_update", "hht_acceleration", "hht_step",
           "StepResult", "grid_steps", "trial_step"]


# ------------------------------------------------------------------ pure kernels
def hht_parameters(alpha: float) -> tuple[float, float]:
    """(β, γ) of HHT-α: β = (1 − α)²/4, γ = (1 − 2α)/2."""
    return (1.0 - alpha) ** 2 / 4.0, (1.0 - 2.0 * alpha) / 2.0


def newmark_update(q, v, a, a_new, h, beta, gamma):
    """(q_{n+1}, q̇_{n+1}) from (N1), (N2) for the trial acceleration ``a_new``."""
    return (q + h * v + (h * h) * ((0.5 - beta) * a + beta * a_new),
            v + h * ((1.0 - gamma) * a + gamma * a_new))


def hht_acceleration(acc_new, acc_old, alpha):
    """(H): a_{n+1} = (1 + α) ã_{n+1} − α ã_n (M a = (1+α)F_{n+1} − αF_n with M constant)."""
    return (1.0 + alpha) * acc_new - alpha * acc_old


@dataclass
class StepResult:
    """Outcome of :func:`hht_step`: the last acceleration iterate a_{n+1} (local entries)."""

    a: np.ndarray
    converged: bool
    iterations: int
    change: float            # ‖a^{k+1}_i − a^k_i‖∞ of the last iteration
    reason: str = ""         # why it did not converge


def _no_reduce(x):
    return x


def hht_step(q, v, a, acc, h, alpha, evaluate, n_it, tol, reduce_max=_no_reduce,
             newton=None, position_floor=0.0):
    """One HHT-α step by the outer iteration on the accelerations.

    ``q, v, a, acc``: arrays of q_n, q̇_n, a_n, ã_n (the local entries on this rank).
    ``evaluate(k, q_guess, v_guess) -> (ã, ind)``: the physical acceleration at t_{n+1} for
    the Newmark guess of outer iteration k (the inner loop) and the indices of the entries
    entering the convergence test (None: all). ``reduce_max``: element-wise maximum over the
    ranks of a small array (identity serially). ``newton``: None for the paper's fixed-point
    iteration a ← (1 + α) ã(a) − α ã_n, or ``newton(k, g, |g|) -> δa``, the Newton
    correction of a for the residual g = a − [(1 + α) ã(a) − α ã_n] (:mod:`.newton_outer`).
    Converged when the change of the independent accelerations is at most
    tol·max(1, max|a_i|), or (``position_floor`` > 0) when it moves the positions by at most
    ``position_floor`` (β h² |Δa| ≤ position_floor): the round-off floor of a stiff model,
    whose accelerations carry noise far above tol·|a| (~1e-4 m/s² on the §8.4 steel
    pendulum at E = 2e11), is then not mistaken for divergence.
    Pure apart from ``evaluate`` and ``newton``; collective if they and ``reduce_max`` are.
    """
    beta, gamma = hht_parameters(alpha)
    a_new = np.array(a, dtype=float, copy=True)                      # predictor a⁰ = a_n
    change = np.inf
    for k in range(n_it):
        qg, vg = newmark_update(q, v, a, a_new, h, beta, gamma)
        acc_new, ind = evaluate(k, qg, vg)
        a_next = hht_acceleration(np.asarray(acc_new, dtype=float), acc, alpha)
        sel = a_next if ind is None else a_next[ind]
        prev = a_new if ind is None else a_new[ind]
        d, amax, bad = reduce_max(np.array([np.abs(sel - prev).max(initial=0.0),
                                            np.abs(sel).max(initial=0.0),
                                            float(not np.all(np.isfinite(a_next)))]))
        if bad or not (np.isfinite(d) and np.isfinite(amax)):
            return StepResult(a_next, False, k + 1, np.nan,
                              "non-finite (NaN/Inf) accelerations in the outer loop")
        change = float(d)
        if d <= tol * max(1.0, amax) or beta * h * h * d <= position_floor:
            return StepResult(a_next, True, k + 1, change)
        a_new = a_next if newton is None else a_new + newton(k, a_new - a_next, change)
    return StepResult(a_new, False, n_it, change,
                      f"outer loop (HHT accelerations) did not converge in n_it = {n_it} "
                      f"iterations: last change {change:.3e} (outer_tol {tol:g})"
                      + ("" if newton is not None else FUNCTIONAL_HINT))


# ------------------------------------------------------------------ the integrator
class TLISMNIHHT(Integrator):
    method = "tlismni_hht"

    def __init__(self, model, settings, prefix: str = "ancf_"):
        super().__init__(model, settings, prefix)
        beta, gamma = hht_parameters(self.settings.alpha)
        self.parameters.update(beta=beta, gamma=gamma)

    def _run(self, observer, stats: RunStats):
        from .tlismni_core import TLISMNICore, TLISMNIError

        m, s = self.model, self.settings
        ctrl = StepController(self.method, s.t_end, s.dt, grid=True, max_steps=s.max_steps,
                              max_halvings=s.max_halvings)
        core = TLISMNICore(m, m.constraints, tol=s.newton_rtol, max_iter=s.newton_max_it,
                           cond_max=s.cond_max, prefix=self.prefix + "tlismni_")
        self.core = core
        q0, v0 = m.initial_state()
        st = None
        self.outer_newton = None
        self.ctrl, self.layout = ctrl, StateLayout(m)
        try:
            if self._restored is None:
                try:
                    st = self.consistent_start(core, q0, v0, stats)
                except TLISMNIError as exc:
                    raise IntegrationError(self.method, 0.0, s.dt,
                                           f"inner loop (initial state): {exc}") from None
            else:
                st, a = self._resume(core, ctrl)
            self.state = st
            if s.outer == "newton":
                from .newton_outer import OuterNewton
                self.outer_newton = OuterNewton(core, self.prefix)
            if self._restored is None:
                observer(0.0, st.q, st.qdot)
                a = st.qddot.getArray(readonly=True).copy()     # algorithmic a_0 = ã_0
            self.a = a
            qg, vg = q0, v0                                  # work Vecs for the guesses
            while not ctrl.done:
                t_new, h = ctrl.trial()
                new, reason = self._attempt(core, st, a, t_new, h, qg, vg, stats)
                if new is not None:
                    reason = self.inverted(t_new, new[0].q)
                    if reason:
                        core.release(new[0])
                        new = None
                if new is None:                              # rejected: retry with h/2
                    ctrl.reject(reason)
                    continue
                st_new, a = new
                core.release(st)
                st = st_new
                ctrl.accept()
                self.state, self.a = st, a
                observer(ctrl.t, st.q, st.qdot)
        finally:
            stats.steps_accepted, stats.steps_rejected = ctrl.accepted, ctrl.rejected
            for o in (q0, v0):
                o.destroy()
            core.release(st)
            stats.inner_loop_calls = core.calls
            stats.repartitions = core.repartitions
            stats.newton_iterations = core.newton_iterations
            stats.factorizations = core.factorizations
            if self.outer_newton is not None:
                stats.factorizations += self.outer_newton.factorizations
                self.outer_newton.destroy()
            core.destroy()
        stats.t_final = ctrl.t

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The base parts, the step controller, the accepted consistent state (q, q̇, ã, λ),
        the algorithmic acceleration a_n and the partition."""
        d = super().checkpoint_state()
        L, st, core = self.layout, self.state, self.core
        rows = RowLayout(core.cs)
        d.update(coordinates=L.coordinates, controller=self.ctrl.state(),
                 q=L.gather(st.q.getArray(readonly=True)),
                 qdot=L.gather(st.qdot.getArray(readonly=True)),
                 qddot=L.gather(st.qddot.getArray(readonly=True)),
                 lam=rows.gather(st.lam.getArray(readonly=True)), a=L.gather(self.a),
                 core=core_state(core))
        return d

    def _resume(self, core, ctrl):
        """(accepted state, a_n) from the checkpoint being restored."""
        r, L = self._restored, self.layout
        L.check(r["coordinates"])
        ctrl.restore(r["controller"])
        restore_core(core, r["core"])
        st = core.state_from(ctrl.t, *(L.scatter(r[k]) for k in ("q", "qdot", "qddot")),
                             RowLayout(core.cs).scatter(r["lam"]))
        return st, L.scatter(r["a"])

    def _attempt(self, core, st, a, t_new, h, qg, vg, stats):
        """One HHT step from the accepted state ``st`` to t_new = t + h (collective). Returns
        ((new state, a_{n+1}), "") if accepted, (None, reason) if rejected."""
        from .tlismni_core import TLISMNIError

        s = self.settings
        lo, _ = st.q.getOwnershipRange()
        n_loc = a.size
        holder = []                                   # the last inner-loop state

        def evaluate(it, q_guess, v_guess):
            qg.setArray(q_guess)
            vg.setArray(v_guess)
            core.check_condition = it == 0            # partition changes at the predictor only
            new = core.consistent_state(t_new, qg, vg)
            stats.outer_iterations += 1
            while holder:
                core.release(holder.pop())
            holder.append(new)
            ind = core.independent
            return new.qddot.getArray(readonly=True), ind[(ind >= lo) & (ind < lo + n_loc)] - lo

        newton = None
        if self.outer_newton is not None:
            beta, gamma = self.parameters["beta"], self.parameters["gamma"]
            e_q, e_v = (1.0 + s.alpha) * beta * h * h, (1.0 + s.alpha) * gamma * h
            self.outer_newton.new_step()

            def newton(k, g, g_norm):
                return self.outer_newton.correction(holder[-1], g, g_norm, e_v, e_q)

        arr = [x.getArray(readonly=True).copy() for x in (st.q, st.qdot, st.qddot)]
        try:
            floor = 0.0
            if newton is not None:     # the inner loop's own position accuracy
                floor = s.newton_rtol * max(1.0, self.coll.max(float(np.abs(arr[0]).max(initial=0.0))))
            res = hht_step(arr[0], arr[1], a, arr[2], h, s.alpha, evaluate, s.n_it,
                           s.outer_tol, self.coll.max_array, newton, floor)
        except TLISMNIError as exc:
            res = StepResult(a, False, 0, np.nan, f"inner loop: {exc}")
        except np.linalg.LinAlgError as exc:
            res = StepResult(a, False, 0, np.nan, f"outer Newton: {exc}")
        if res.converged:
            return (holder.pop(), res.a), ""
        while holder:
            core.release(holder.pop())
        return None, res.reason
