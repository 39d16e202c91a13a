"""The power of the driving constraints' reactions, P_c = λᵀ C_t (energy accounting).

With eq. 17, M q̈ + C_qᵀ λ = Q, the reaction on the system is −C_qᵀ λ and its power is
−λᵀ C_q q̇ = λᵀ C_t (C_q q̇ + C_t = 0, eq. 19). Only rheonomic constraints (prescribed
motions, crank drivers: C_t ≠ 0) do work; a scleronomic joint's reaction does none, so its rows
add exactly zero. The multipliers are those of the state (q, q̇, t) as eq. 17 gives them (a
TLISMNI core of the model's constraints, its own ``ancf_energy_`` solvers), whatever the
integrator, so the constraint work is measured the same way for every method.
"""

from __future__ import annotations

import numpy as np

from ..constraints.base import AffineConstraint, ConstraintStack

__all__ = ["rheonomic", "ConstraintPower"]


def rheonomic(c) -> bool:
    """Whether constraint ``c`` depends on time explicitly (C_t can be nonzero): an affine
    constraint with a time-dependent B(t) or g(t) (prescribed motion, crank driver), or a stack
    holding one."""
    if isinstance(c, ConstraintStack):
        return any(rheonomic(p) for p in c.parts)
    if isinstance(c, AffineConstraint):
        cls = type(c)
        return cls.B_of is not AffineConstraint.B_of or cls.g_of is not AffineConstraint.g_of
    return False


class ConstraintPower:
    """P_c(t, q, q̇) = λᵀ C_t over all constraint rows of ``model.constraints``. Collective.

    Evaluating it calls the model's residual once (eq. 17's right-hand side); the model's
    residual counter is restored, so run statistics count the integration only.
    """

    def __init__(self, model):
        from .tlismni_core import TLISMNICore

        self.model = model
        self.core = TLISMNICore(model, model.constraints, prefix="ancf_energy_")
        self._a = model.create_vec()
        self._lam = self.core.cs.create_row_vec()

    def __call__(self, t: float, q, qdot) -> float:
        calls = self.model.residual_calls
        cs = self.core.cs
        qn = cs.gather(q)
        cs.update_cq(t, qn)                   # eq. 17 at this configuration, not the last one
        try:
            _, lam = self.core.accelerations(t, q, qdot, qs=qn, out=self._a, lam=self._lam)
        finally:
            self.model.residual_calls = calls
        ct = cs.ct_values(t, qn)
        local = float(np.dot(lam.getArray(readonly=True), ct))
        return self.model.comm.tompi4py().allreduce(local)

    def destroy(self):
        self._a.destroy()
        self._lam.destroy()
        self.core.destroy()
