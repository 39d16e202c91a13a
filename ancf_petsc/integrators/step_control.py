"""One step controller for every method: where a step ends, what a rejection does, budgets.

Two modes share one rule set:

* **grid** (fixed-step methods: tlismni_hht, kinematic, static load stepping, fixed-step
  ts_alpha and tlismni_adams): nominal step dt, steps end on the grid t_k = k·dt, the last
  one at t_end (never longer than dt). A rejected step is retried from the same state with
  the step halved (``halve``), at most ``max_halvings`` times below dt; every accepted
  sub-step doubles it back toward dt (``grow``), sub-steps ending exactly on the next grid
  point.
* **free** (variable-step methods: tlismni_adams, explicit_adams, adaptive ts_alpha): the
  method proposes the next step from its error estimate; the controller caps it at
  ``dt_max`` and lands on t_end: a step that would end within ``stretch``·h of t_end (or
  beyond it) is set to end exactly there.

Both count attempts (accepted + rejected) against ``max_steps`` and refuse a step below
``dt_min``; each refusal raises :class:`~.base.IntegrationError` naming the time, the step
and the reason. Pure Python: every rank holds the same controller and calls it with the
same (collectively agreed) values.
"""

from __future__ import annotations

import math

from .base import IntegrationError

__all__ = ["StepController", "grid_steps", "trial_step", "first_step"]

SNAP_GRID = 1e-6        # a grid step ending within 1e-6 h of its grid point lands on it
STRETCH_FREE = 1e-3     # a free step ending within 0.1 % of t_end is stretched to end there


def grid_steps(t_end: float, dt: float) -> int:
    """Number of grid intervals: t_k = k·dt for k < n, t_n = t_end, every one ≤ dt."""
    return max(1, math.ceil(t_end / dt - 1e-9))


def first_step(coll, t_end: float, dt_max: float | None, tol: float, x, a) -> float:
    """The first step of a variable-step method from the initial positions ``x`` and their
    accelerations ``a`` (owned arrays): h = min(t_end/10, dt_max, 0.5 sqrt(2 tol max(1, |x_i|)
    / |a_i|)), the step whose first-order position error h² |a_i| / 2 is a quarter of the
    tolerance (t_end/10 when nothing accelerates). Collective (an exact maximum)."""
    import numpy as np

    ratio = np.abs(np.asarray(a)) / np.maximum(1.0, np.abs(np.asarray(x)))
    r = coll.max(float(ratio.max(initial=0.0)))
    h = t_end / 10.0 if dt_max is None else min(t_end / 10.0, dt_max)
    if r > 0.0:
        h = min(h, 0.5 * math.sqrt(2.0 * tol / r))
    return h


def trial_step(t: float, target: float, h: float, snap: float = SNAP_GRID):
    """(t_new, h, reaches) of the next attempt from t with step h towards ``target``: the
    step is clipped to it, and extended to it when it would end within snap·h short."""
    if t + h >= target - snap * h:
        return target, target - t, True
    return t + h, h, False


class StepController:
    """Step bookkeeping of one run (module docstring).

    Parameters: ``method`` (for messages), ``t_end``, ``dt`` (grid: the nominal step; free:
    the first step), ``dt_min``, ``dt_max`` (free mode; None: t_end), ``max_steps`` (attempts),
    ``grid`` (mode), ``max_halvings`` (grid mode), ``t0`` (start time, e.g. a restart).
    """

    def __init__(self, method: str, t_end: float, dt: float, *, grid: bool, max_steps: int,
                 dt_min: float = 0.0, dt_max: float | None = None, max_halvings: int = 0,
                 t0: float = 0.0):
        self.method = method
        self.t_end, self.dt = float(t_end), float(dt)
        self.grid = bool(grid)
        self.max_steps = int(max_steps)
        self.dt_min = float(dt_min)
        self.dt_max = float(t_end if dt_max is None else dt_max)
        self.max_halvings = int(max_halvings)
        self.t = float(t0)
        self.h = min(self.dt, self.dt_max)          # next proposed step
        self.accepted = self.rejected = 0
        self.level = 0                              # grid: halvings below dt
        self.n_grid = grid_steps(self.t_end, self.dt) if self.grid else 0
        self.k = (min(self.n_grid, int(math.floor(self.t / self.dt + SNAP_GRID)) + 1)
                  if self.grid else 0)              # grid: index of the next grid point
        self.reaches = False
        self.last_reason = ""
        if self.grid and self.n_grid > self.max_steps:
            raise IntegrationError(method, self.t, self.dt,
                                   f"step budget max_steps = {self.max_steps} exhausted: the "
                                   f"grid t_k = k dt up to t_end needs {self.n_grid} steps")

    # ------------------------------------------------------------------ queries
    @property
    def done(self) -> bool:
        if self.grid:
            return self.k > self.n_grid
        return self.t >= self.t_end * (1.0 - 1e-14) or self.t_end - self.t <= 1e-15 * self.t_end

    @property
    def attempts(self) -> int:
        return self.accepted + self.rejected

    def target(self) -> float:
        """End of the current grid interval (grid) or t_end (free)."""
        if self.grid:
            return self.t_end if self.k >= self.n_grid else self.k * self.dt
        return self.t_end

    # ------------------------------------------------------------------ one attempt
    def trial(self, h: float | None = None) -> tuple[float, float]:
        """(t_new, h) of the next attempt from the current time, h = the proposed step (free
        mode: the method's proposal, default the last one; grid mode: dt/2^level). Raises
        IntegrationError when the budget is exhausted."""
        if self.attempts >= self.max_steps:
            raise IntegrationError(self.method, self.t, self.h,
                                   f"step budget max_steps = {self.max_steps} exhausted "
                                   f"(accepted + rejected steps){self._why()}")
        target = self.target()
        if self.grid:
            h, snap = self.dt / 2.0 ** self.level, SNAP_GRID
        else:
            h, snap = min(self.h if h is None else float(h), self.dt_max), STRETCH_FREE
        t_new, self.h_try, self.reaches = trial_step(self.t, target, h, snap)
        return t_new, self.h_try

    def accept(self, h_next: float | None = None) -> None:
        """The attempt was accepted; ``h_next``: the method's next proposal (free mode)."""
        self.t = self.t + self.h_try if not self.reaches else self.target()
        self.accepted += 1
        if self.grid:
            self.k += int(self.reaches)
            self.level = max(self.level - 1, 0)
        elif h_next is not None:
            self.h = float(h_next)

    def reject(self, reason: str, factor: float = 0.5) -> None:
        """The attempt failed (``reason``); retry with the step times ``factor`` (free mode) or
        halved (grid mode). Raises IntegrationError when no smaller step is allowed."""
        self.rejected += 1
        self.last_reason = reason
        h = self.h_try
        if self.grid:
            while self.dt / 2.0 ** self.level > 0.5 * h * (1.0 + 1e-6):   # h clipped: ≤ h/2
                self.level += 1
            if self.level > self.max_halvings:
                raise IntegrationError(
                    self.method, self.t, h,
                    f"{reason}; step rejected, no halving below dt/2^{self.max_halvings} = "
                    f"{self.dt / 2.0 ** self.max_halvings:.3g} s left "
                    f"(max_halvings = {self.max_halvings})")
            return
        self.h = h * factor
        if self.h < self.dt_min:
            raise IntegrationError(self.method, self.t, self.h,
                                   f"step below dt_min = {self.dt_min:g} after: {reason}")

    def check_step(self, h: float, reason: str = "") -> None:
        """Refuse a proposed step below dt_min (methods that choose steps themselves)."""
        if h < self.dt_min:
            raise IntegrationError(self.method, self.t, h, f"step below dt_min = "
                                   f"{self.dt_min:g}{': ' + reason if reason else ''}")

    # ------------------------------------------------------------------ checkpoints
    STATE = ("t", "h", "accepted", "rejected", "level", "k", "last_reason")

    def state(self) -> dict:
        """Where the run stands (after an accepted step): time, next step, counters."""
        return {k: getattr(self, k) for k in self.STATE}

    def restore(self, state: dict) -> None:
        """Continue from :meth:`state` (t_end may differ: the grid is recounted)."""
        for k in self.STATE:
            setattr(self, k, type(getattr(self, k))(state[k]))
        self.reaches = False

    def _why(self) -> str:
        return f"; last rejection: {self.last_reason}" if self.last_reason else ""
