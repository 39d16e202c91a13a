"""The work of a set of force terms along the observed states (energy accounting).

    W = ∫ Qᵀ dq ≈ Σ_n ½ (Q_n + Q_{n+1})ᵀ (q_{n+1} − q_n)

over the accepted steps: the trapezoid rule of ∫ Qᵀ q̇ dt written on the increments
(q̇ dt = dq). It is exact for a constant force (gravity, a point load after its ramp: the
work is the change of potential Qᵀ Δq, whatever the integrator's velocity update), second
order for forces that depend on time, position or rate (ramps, follower pressure, damping),
and for the trapezoidal rule (generalized-α with ρ∞ = 1, where Δq = ½ h (q̇_n + q̇_{n+1})) it
is the discrete energy identity of the integrator itself. The rule on the power,
½ h (Q_nᵀ q̇_n + Q_{n+1}ᵀ q̇_{n+1}), is not: it samples the step-to-step oscillation of modes
the step does not resolve (docs/notes.md, "Energy accounting", has the measurement).

``Q`` is the terms' part of the residual R = Q_int − Q_ext
(:meth:`ancf_petsc.model.Model.term_residual`), times ``sign``: +1 for internal forces (the
energy a damping term removes), −1 for external loads (their work).
"""

from __future__ import annotations

__all__ = ["TermWork"]


class TermWork:
    """Accumulated work of ``terms`` (list of model terms), ``sign`` ±1; see the module."""

    def __init__(self, model, terms, sign: float):
        self.model, self.terms, self.sign = model, list(terms), float(sign)
        self.work = 0.0
        self._f, self._f_prev = model.create_vec(), model.create_vec()
        self._x_prev, self._dx = model.create_vec(), model.create_vec()
        self._started = False

    def advance(self, t: float, x, v) -> float:
        """Add the step from the previous state to (t, x, v); returns the work so far (the
        first call sets the start, work 0). Collective."""
        if not self.terms:
            return 0.0
        self.model.term_residual(t, x, v, self.terms, self._f)
        if self._started:
            x.copy(self._dx)
            self._dx.axpy(-1.0, self._x_prev)
            self._f_prev.axpy(1.0, self._f)
            self.work += 0.5 * self.sign * self._f_prev.dot(self._dx)
        self._started = True
        self._f.copy(self._f_prev)
        x.copy(self._x_prev)
        return self.work

    def checkpoint_state(self, layout) -> dict:
        """The work so far and the previous state's Q and q (global arrays in coordinate order,
        ``layout`` an :class:`~ancf_petsc.integrators.checkpointing.StateLayout`). Collective."""
        return {"work": self.work, "started": self._started,
                "f_prev": layout.gather(self._f_prev.getArray(readonly=True)),
                "x_prev": layout.gather(self._x_prev.getArray(readonly=True))}

    def restore_state(self, state: dict, layout):
        """Continue from :meth:`checkpoint_state` (written on any number of ranks)."""
        self.work, self._started = float(state["work"]), bool(state["started"])
        self._f_prev.setArray(layout.scatter(state["f_prev"]))
        self._x_prev.setArray(layout.scatter(state["x_prev"]))

    def destroy(self):
        for o in (self._f, self._f_prev, self._x_prev, self._dx):
            o.destroy()
