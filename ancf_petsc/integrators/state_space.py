"""The state-space form ẏ = f(y, t) of the constrained equations (paper §7), for the Adams methods.

y = (q, q̇) on the free coordinates (this rank's owned entries, numpy arrays) and
f(y, t) = (q̇, q̈). An evaluation is one TLISMNI **inner loop** (paper §6.3, eqs. 17–19): the
independent entries of (q, q̇) are kept, the dependent coordinates come from Newton on eq. 18,
the dependent velocities from eq. 19, and q̈ (with λ) from eq. 17. The returned y is therefore
consistent at position and velocity level and q̈ at acceleration level. Integration formulas
act on every free coordinate (so the dependent entries are good Newton starts, and a change of
partition needs no history transfer); errors are measured on the **independent** entries.

Norms are collective and reproducible (:mod:`.collectives`): every rank calls them with its
owned entries and gets the same value on any number of ranks.
"""

from __future__ import annotations

import numpy as np

from .collectives import Collectives
from .tlismni_core import TLISMNICore


class TLISMNIStateSpace:
    """f(y, t) through the TLISMNI inner loop of ``model`` (all ranks construct it)."""

    def __init__(self, model, settings, prefix: str, cond_max: float | None = None):
        self.model = model
        self.coll = Collectives(model.comm)
        self.core = TLISMNICore(model, model.constraints, tol=settings.newton_rtol,
                                max_iter=settings.newton_max_it,
                                cond_max=float(settings.cond_max if cond_max is None else cond_max),
                                prefix=prefix + "tlismni_")
        self._q, self._v = model.create_vec(), model.create_vec()
        self.n = self._q.getLocalSize()
        self.lo = self._q.getOwnershipRange()[0]
        self.state = None
        self.evaluations = 0
        self._mask_key = None
        from .index3 import position_mask
        self.positions = position_mask(model)          # node positions among the q entries

    # ----------------------------------------------------------------- evaluation
    def start(self, y: np.ndarray, mode: str):
        """(y consistent, f(y, 0)) at t = 0, the velocities made consistent as the scene's
        ``initial_velocity`` asks (:meth:`TLISMNICore.start_state`)."""
        return self._consistent(0.0, y, mode)

    def evaluate(self, t: float, y: np.ndarray):
        """(y consistent, f(y, t)) from a guess y = (q, q̇). Collective; raises
        :class:`~.tlismni_core.TLISMNIError` if the inner loop fails."""
        return self._consistent(t, y, False)

    def _consistent(self, t, y, project):
        n = self.n
        self._q.setArray(y[:n])
        self._v.setArray(y[n:])
        st = (self.core.start_state(t, self._q, self._v, project) if project
              else self.core.consistent_state(t, self._q, self._v))
        self.evaluations += 1
        self.core.release(self.state)
        self.state = st
        q = st.q.getArray(readonly=True)
        v = st.qdot.getArray(readonly=True)
        a = st.qddot.getArray(readonly=True)
        return np.concatenate([q, v]), np.concatenate([v, a])

    def initial(self) -> np.ndarray:
        """y_0 = (q_0, q̇_0) of the model (a guess: evaluate() makes it consistent)."""
        q0, v0 = self.model.initial_state()
        y = np.concatenate([q0.getArray(readonly=True), v0.getArray(readonly=True)])
        q0.destroy()
        v0.destroy()
        return y

    def coordinates(self, y: np.ndarray):
        """A Vec holding the coordinates q of y (a work Vec, valid until the next call)."""
        self._q.setArray(y[:self.n])
        return self._q

    def observe(self, observer, t: float, y: np.ndarray):
        """Call observer(t, q, q̇) with PETSc Vecs holding y."""
        self._q.setArray(y[:self.n])
        self._v.setArray(y[self.n:])
        observer(t, self._q, self._v)

    # ----------------------------------------------------------------- independent entries
    def independent_mask(self) -> np.ndarray:
        """Boolean mask of the independent entries of this rank's part of y (current
        partition; kept between repartitions)."""
        key = (self.core.repartitions, id(self.core.independent))
        if key != self._mask_key:
            ind = self.core.independent
            ind = ind[(ind >= self.lo) & (ind < self.lo + self.n)] - self.lo
            m = np.zeros(self.n, dtype=bool)
            m[ind] = True
            self._mask = np.concatenate([m, m])
            self._mask.setflags(write=False)
            self._mask_key = key
        return self._mask

    @property
    def n_independent(self) -> int:
        """Number of independent coordinates N (global); y has 2N independent components."""
        return int(self.core.independent.size)

    # ----------------------------------------------------------------- collective reductions
    def weighted_norm(self, dy: np.ndarray, y: np.ndarray, mask: np.ndarray) -> float:
        """Paper §7: sqrt(Σ_i [(Δy)_i / (Y)_i]²), (Y)_i = max(1, |y_i|), over the masked entries."""
        return self.coll.norm2(dy[mask] / np.maximum(1.0, np.abs(y[mask])))

    def all_finite(self, *arrays) -> bool:
        return self.coll.all_finite(*arrays)

    def allsum(self, x):
        return self.coll.count(x) if isinstance(x, (int, np.integer)) else self.coll.sum(np.atleast_1d(x))

    def allmax(self, x):
        return self.coll.max(x)

    # ----------------------------------------------------------------- bookkeeping
    def fill_stats(self, stats):
        stats.inner_loop_calls = self.core.calls
        stats.newton_iterations = self.core.newton_iterations
        stats.repartitions = self.core.repartitions
        stats.factorizations = self.core.factorizations

    def destroy(self):
        self.core.release(self.state)
        self.state = None
        self._q.destroy()
        self._v.destroy()
        self.core.destroy()
