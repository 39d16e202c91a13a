"""What an integrator's checkpoint is made of: layout-independent arrays and the shared parts.

Every integrator offers ``checkpoint_state()`` (collective: a dict, the same on every rank)
and ``restore_state(state)`` (before :meth:`~.base.Integrator.run`, which then continues
from it instead of starting at t = 0). The dict holds plain values (numbers, strings,
lists) and numpy arrays. Arrays over the coordinates are **global and in global coordinate
order** (the owned entries of every rank, sorted by their coordinate id, :class:`StateLayout`);
multipliers are in constraint-list order (:class:`RowLayout`); the TLISMNI partition is a
set of coordinate ids. None of them depends on the number of ranks or on the partition of
the mesh, so a checkpoint written on N ranks restores on M (:mod:`ancf_petsc.io.checkpoint`
writes and reads the file).

The shared parts: the step controller (:meth:`~.step_control.StepController.state`), the
run counters (:class:`~.base.RunStats`), the model's evaluation counters and the TLISMNI
core's partition and counters (:func:`core_state`, :func:`restore_core`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["StateLayout", "RowLayout", "core_state", "restore_core", "model_counters",
           "restore_model_counters"]


def _allgather(comm, a: np.ndarray) -> list:
    return comm.allgather(np.ascontiguousarray(a)) if comm.size > 1 else [np.asarray(a)]


class StateLayout:
    """This rank's owned free coordinates <-> the global array in coordinate-id order."""

    def __init__(self, model):
        dm = model.dofmap
        self.comm = model.comm.tompi4py()
        owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
        coord = np.empty(dm.n_owned, dtype=np.int64)
        coord[dm.eq_loc[owned] - dm.rstart] = dm.global_ldofs[owned]
        every = np.concatenate(_allgather(self.comm, coord))
        self.order = np.argsort(every, kind="stable")
        self.coordinates = every[self.order]             # global coordinate ids, sorted
        self.pos = np.searchsorted(self.coordinates, coord)
        self.n = coord.size

    def gather(self, a) -> np.ndarray:
        """(..., n_owned) owned entries -> (..., n_free) in coordinate order, every rank."""
        a = np.asarray(a, dtype=np.float64)
        return np.concatenate(_allgather(self.comm, a), axis=-1)[..., self.order]

    def scatter(self, g) -> np.ndarray:
        """(..., n_free) in coordinate order -> this rank's (..., n_owned)."""
        return np.ascontiguousarray(np.asarray(g, dtype=np.float64)[..., self.pos])

    def gather_y(self, y) -> np.ndarray:
        """y = (q, q̇) of the state space (two owned halves) -> (q, q̇) global halves."""
        y = np.asarray(y)
        return np.concatenate([self.gather(y[..., :self.n]), self.gather(y[..., self.n:])],
                              axis=-1)

    def scatter_y(self, g) -> np.ndarray:
        g = np.asarray(g)
        half = g.shape[-1] // 2
        return np.concatenate([self.scatter(g[..., :half]), self.scatter(g[..., half:])],
                              axis=-1)

    def check(self, coordinates):
        """Raise ValueError unless the checkpoint's coordinate ids are this model's."""
        if not np.array_equal(np.asarray(coordinates), self.coordinates):
            raise ValueError("the checkpoint's free coordinates are not those of this model")


class RowLayout:
    """Owned constraint rows (a :class:`~ancf_petsc.assembly.constraint_set.ConstraintSet`
    row layout) <-> the rows in constraint-list order."""

    def __init__(self, cs):
        self.comm = cs.comm.tompi4py()
        self.m, self.mstart, self.mend = cs.m, cs.mstart, cs.mend
        self.natural = (np.concatenate(cs.rows).astype(np.int64) if len(cs.rows)
                        else np.zeros(0, dtype=np.int64))

    def gather(self, owned) -> np.ndarray:
        full = np.concatenate(_allgather(self.comm, np.asarray(owned, dtype=np.float64)))
        return full[self.natural]

    def scatter(self, natural) -> np.ndarray:
        full = np.empty(self.m)
        full[self.natural] = np.asarray(natural, dtype=np.float64)
        return full[self.mstart:self.mend].copy()


# ------------------------------------------------------------------ shared parts
def core_state(core) -> dict:
    """The TLISMNI core's partition (dependent coordinates as coordinate ids) and counters."""
    return {"dependent": core.cs.free_coord[core.dependent].astype(np.int64),
            "calls": core.calls, "newton_iterations": core.newton_iterations,
            "repartitions": core.repartitions, "cond": float(core.cond),
            "factorizations": core.factorizations}


def restore_core(core, state: dict):
    """Set the partition and the counters saved by :func:`core_state` (collective-free: every
    rank holds the same state)."""
    dep = core.cs.eq[np.asarray(state["dependent"], dtype=np.int64)]
    if np.any(dep < 0) or dep.size != core.m:
        raise ValueError("the checkpoint's coordinate partition does not fit this model")
    if core.m:
        core.restore_partition(dep)
    core.cond = float(state["cond"])
    core.calls, core.newton_iterations = int(state["calls"]), int(state["newton_iterations"])
    core.repartitions = int(state["repartitions"])
    core.factorizations_offset = int(state["factorizations"]) - core.factorizations


def model_counters(model) -> dict:
    return {"residual_calls": model.residual_calls, "jacobian_calls": model.jacobian_calls,
            "terms": [[t.calls, t.tangent_calls] for t in model.terms]}


def restore_model_counters(model, state: dict):
    model.residual_calls = int(state["residual_calls"])
    model.jacobian_calls = int(state["jacobian_calls"])
    for t, (c, tc) in zip(model.terms, state["terms"]):
        t.calls, t.tangent_calls = int(c), int(tc)
