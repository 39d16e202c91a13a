"""Spherical joint: two nodes share a position (DESIGN §5).

    C = (r_i + A_i ū_i) − (r_j + A_j ū_j) = 0        (d equations, ū = 0 by default)

In 3D the spherical joint; in 2D the planar revolute joint between two nodes (e.g. crank pin
and slider pin of §8.5). Affine in q: C_q = [S_i, −S_j], C_t = 0, Q_c = 0 (eq. 17). The
offsets ū are body-frame coordinates of the joint point on each node's frame (exact for a
reference node, the first-order Taylor point for an ANCF node).
"""

from ..scene.fields import site_fields
from ..scene.spec import Variant
from .base import AffineConstraint
from .joint import JointType

__all__ = ["Spherical", "SPHERICAL"]


class Spherical(AffineConstraint):
    """Coincidence of the points r_i + A_i ū_i and r_j + A_j ū_j of two distinct nodes."""

    name = "spherical"

    def __init__(self, node_i, node_j, dim, u_i=None, u_j=None, dofs_per_node=None):
        if int(node_i) == int(node_j):
            raise ValueError("spherical: the two nodes must differ")
        super().__init__((node_i, node_j), dim, dofs_per_node)
        self.u_i, self.u_j = u_i, u_j
        self.n_eq = dim
        self.B = self._point(0, u_i) - self._point(1, u_j)


# ------------------------------------------------------------------ scene joint "spherical"

def _build(c, sites):
    (g1, u1, _), (g2, u2, _) = sites.site(c), sites.site(c, "2")
    return [Spherical(g1, g2, sites.dim, u_i=u1, u_j=u2, dofs_per_node=sites.dofs_per_node)]


SPHERICAL = JointType(Variant(
    "Spherical joint (2D: planar revolute joint) between two bodies: coincident "
    "points (d equations).",
    fields=site_fields("", "of the first side") + site_fields("2", "of the second side")),
    _build, sites=("", "2"))
