"""Point force on a node's position coordinates, scaled by a ramp in time (paper eq. 23)."""

from __future__ import annotations

import numpy as np

from ..assembly.term import NodalForce
from .ramps import load_factor


class PointForce(NodalForce):
    """External force F·f(t) on one node vector of a node: its position r (a point force) or,
    with ``vector`` = 1, 2, 3, a gradient r_x, r_y, r_z (a generalized force on those
    coordinates).

    Only the rank that owns the node adds it, so that ghost summation does not double it.
    """

    needs_time = True

    def __init__(self, name, dofmap, node, force, ramp="constant", t0=None, vector=0):
        self.force = np.asarray(force, dtype=float)
        self.ramp, self.t0 = ramp, t0
        self.active = bool(dofmap.owns([node])[0])
        ldofs = np.zeros(0, dtype=np.int64)
        if self.active:
            ln = dofmap.local_node_index([node])[0]
            d = len(self.force)
            ldofs = ln * dofmap.dofs_per_node + vector * d + np.arange(d)
        super().__init__(name, ldofs, self.force if self.active else np.zeros(0))

    def factor(self, t):
        """The ramp f(t) (eq. 23 for "cosine")."""
        return load_factor(self.ramp, t, self.t0)
