"""Gravity: the constant generalized force ∫ρ0 Sᵀ g dV0 (DESIGN §3), computed once."""

from __future__ import annotations

import numpy as np

from ..assembly.term import NodalForce


class Gravity(NodalForce):
    """Constant external force of a uniform gravitational field g on a set of element blocks.

    ``weights[name]`` are the per-element integrals ∫ρ0 s_a dV0 (n_el, n_shape); the force on
    node vector a is g·weights[a]. The vector is assembled once at construction (into the
    local coordinates) and only added afterwards.
    """

    def __init__(self, name, dofmap, weights: dict, g):
        self.g = np.asarray(g, dtype=float)
        vdim = dofmap.vdim
        acc = np.zeros(dofmap.n_local_dofs)
        for bname, w in weights.items():
            b = dofmap.blocks[bname]
            vals = (w[:, :, None] * self.g[None, None, :vdim]).reshape(len(b), b.n_dof)
            np.add.at(acc, b.ldofs.ravel(), vals.ravel())
        # keep only dofs with a nonzero contribution: a compact constant local vector
        ldofs = np.flatnonzero(acc)
        super().__init__(name, ldofs, acc[ldofs])
