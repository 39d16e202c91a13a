"""Pin to ground: a node's position (or a point of its frame) on a fixed ground point.

    C = r + A ū − p = 0        (d equations; A = [r_x r_y (r_z)], ū = 0 by default)

In 2D this is the planar revolute joint to ground (the rotation, i.e. the gradients, stays
free: §8.4 pendulum); in 3D the spherical joint to ground. C is affine in q: C_q = [I, ū₁I, …],
C_t = 0, Q_c = 0 (eq. 17). A non-zero ū pins the material point at body coordinates ū of a
reference node (exact), or the first-order point r + r_x ū₁ + … of an ANCF node.
"""

import numpy as np

from ..scene.fields import site_fields
from ..scene.kinds import SPACE
from ..scene.spec import OPTIONAL, Field, Variant
from .base import AffineConstraint
from .joint import JointType

__all__ = ["Pin", "PIN"]


class Pin(AffineConstraint):
    """Point r + A ū of ``node`` fixed at the ground ``point``."""

    name = "pin"

    def __init__(self, node, point, dim, u=None, dofs_per_node=None):
        super().__init__((node,), dim, dofs_per_node)
        self.point = np.asarray(point, dtype=np.float64).ravel()
        if self.point.size != dim:
            raise ValueError(f"pin: point must have {dim} components")
        self.u = None if u is None else np.asarray(u, dtype=np.float64).ravel()
        self.n_eq = dim
        self.B = self._point(0, self.u)
        self.g = self.point.copy()


# ------------------------------------------------------------------ scene joint "pin"

def _build(c, sites):
    g, u, pos = sites.site(c)
    ground = pos if c["ground"] is None else c["ground"]
    return [Pin(g, ground, sites.dim, u=u, dofs_per_node=sites.dofs_per_node)]


PIN = JointType(Variant(
    "A body point held at a ground point (d equations): the planar revolute joint to "
    "ground in 2D, the spherical joint to ground in 3D.",
    fields=site_fields("", "pinned") + (
        Field("ground", SPACE, "Ground point (default: the point's initial "
              "position).", unit="m", default=OPTIONAL),)), _build)
