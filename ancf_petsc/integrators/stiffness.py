"""Stiffness (high-frequency) detection of paper §7 (eqs. 20–22), as a small pure kernel.

At each step, before advancing from t_n, the relative changes of the state derivative
ẏ = (q̇, q̈) over the last three accepted steps are

    (s_j)_k = (ẏ_n − ẏ_{n−j})_k / (ẏ_{n−j})_k,   j = 1, 2                 (eq. 20)
    w_k = max(|(s_1)_k|, |(s_2)_k|)                                       (eq. 21)

and a component with w_k > η is said to jump. The paper's stiffness counter is increased
at every step in which at least one component jumps; a sequence of ``steps`` (50)
consecutive such steps sets the stiffness flag, after which the error of eq. 22 leaves the
stiff components out.

Choices where the paper is silent (docs/notes.md):

* **Guard of eq. 20.** A component whose earlier derivative (ẏ_{n−j})_k is at most
  ``guard`` times the largest |ẏ_{n−j}| of its kind (all coordinate rates q̇, or all
  accelerations q̈, over the tested components of every rank) is not tested for that j
  (its s_j is 0): a division by a (near) zero says nothing about stiffness. Exact zeros
  (e.g. a coordinate at rest) are never tested.
* **Which components are stiff.** The paper stresses that *repeated* jumps arise from high
  frequencies while single jumps also come from round-off and zero crossings. A component is
  stiff when it jumped at least ``repeats`` (3) times within the last one to two windows of
  ``steps`` steps (two counters, no history arrays): a smooth component passing through
  zero jumps once or twice and is not excluded from the error.
* **Clearing the flag.** The flag clears after ``steps`` consecutive steps without any jump
  (hysteresis, so the error formula does not toggle from one step to the next).

Every argument and state is this rank's owned part of the state vector; the two global
reductions are done through ``allmax``/``allany`` supplied by the caller (identity for a
serial run), so the kernel itself needs no MPI.
"""

from __future__ import annotations

import numpy as np


class StiffnessDetector:
    """Eqs. 20–21 over ``n`` local state components whose first ``n_rates`` entries are rates
    q̇ and the rest accelerations q̈ (the two kinds of the guard)."""

    def __init__(self, n: int, n_rates: int, eta: float = 10.0, steps: int = 50,
                 guard: float = 1e-6, repeats: int = 3, allmax=None, allany=None):
        self.n, self.n_rates = int(n), int(n_rates)
        self.eta, self.steps, self.guard, self.repeats = float(eta), int(steps), float(guard), int(repeats)
        self.allmax = allmax or (lambda x: x)
        self.allany = allany or (lambda x: x)
        self.flag = False
        self.consecutive = 0          # steps in a row with a jump (the paper's counter)
        self.quiet = 0                # steps in a row without any jump
        self._window = 0              # steps in the current window
        self._jumps = np.zeros(self.n, dtype=np.int32)
        self._jumps_prev = np.zeros(self.n, dtype=np.int32)
        self.w = np.zeros(self.n)

    def _relative_change(self, f_n, f_old, tested):
        """|s_j| (eq. 20) with the guard: 0 where the component is not tested."""
        s = np.zeros(self.n)
        kinds = (slice(0, self.n_rates), slice(self.n_rates, self.n))
        for sl in kinds:
            old, tst = f_old[sl], tested[sl]
            scale = self.allmax(float(np.abs(old[tst]).max(initial=0.0)))
            ok = tst & (np.abs(old) > self.guard * scale) & (old != 0.0)
            s[sl][ok] = np.abs((f_n[sl][ok] - old[ok]) / old[ok])
        return s

    def update(self, f_n, f_n1, f_n2, tested) -> bool:
        """One step's test from ẏ_n, ẏ_{n−1}, ẏ_{n−2} (local arrays) over the ``tested``
        components (independent ones); returns the flag. Collective through allmax/allany."""
        tested = np.asarray(tested, dtype=bool)
        self.w = np.maximum(self._relative_change(f_n, f_n1, tested),
                            self._relative_change(f_n, f_n2, tested))      # eq. 21
        jump = self.w > self.eta
        if self.allany(bool(jump.any())):
            self.consecutive += 1
            self.quiet = 0
        else:
            self.consecutive = 0
            self.quiet += 1
        if self.consecutive >= self.steps:
            self.flag = True
        elif self.quiet >= self.steps:
            self.flag = False
        self._jumps += jump
        self._window += 1
        if self._window >= self.steps:
            self._jumps_prev, self._jumps = self._jumps, self._jumps_prev
            self._jumps[:] = 0
            self._window = 0
        return self.flag

    def state(self, gather=lambda a: a) -> dict:
        """Counters, flag and jump counts (``gather``: owned arrays -> global ones)."""
        return {"flag": bool(self.flag), "consecutive": self.consecutive, "quiet": self.quiet,
                "window": self._window, "jumps": gather(self._jumps.astype(float)),
                "jumps_prev": gather(self._jumps_prev.astype(float))}

    def restore(self, state: dict, scatter=lambda a: a) -> None:
        self.flag = bool(state["flag"])
        self.consecutive, self.quiet = int(state["consecutive"]), int(state["quiet"])
        self._window = int(state["window"])
        self._jumps = scatter(state["jumps"]).astype(np.int32)
        self._jumps_prev = scatter(state["jumps_prev"]).astype(np.int32)

    def stiff(self) -> np.ndarray:
        """Mask of the stiff components (empty unless the flag is set): jumped at least
        ``repeats`` times in the current and the previous window."""
        if not self.flag:
            return np.zeros(self.n, dtype=bool)
        return (self._jumps + self._jumps_prev) >= self.repeats
