"""Distance joint: two points kept at a constant distance L, in 2D or 3D (a massless rigid
link with spherical ends; DESIGN §5).

The points are x_i = r_i + A_i ū_i of one node and either x_j of another node or a fixed
ground point p. With d = D qs − p (D = S_i − S_j, resp. S_i and p the ground point) one equation

    C = (d·d − L²) / (2L) = 0,

scaled so that on the solution C_q is the gradient of the distance |d| itself (dᵀD/|d|): the
row is as well conditioned as the distance, and C has units of length. Then

    C_q = dᵀ D / L,   C_t = 0,   Q_c = −(D q̇s)·(D q̇s) / L   (eq. 17),   ∂²C/∂qs² = DᵀD / L,

a constant Hessian (ts_alpha's Newton tangent). The joint leaves the relative rotation and
the direction free: 2 degrees of freedom of relative position in 2D, 3 in 3D (a point mass on
a massless rod is a pendulum). The offsets ū are body-frame coordinates (exact on a reference
node, the first-order point on an ANCF node, as for the other joints).
"""

import numpy as np

from ..scene.checks import POSITIVE, Rule
from ..scene.errors import SceneError
from ..scene.fields import site_fields
from ..scene.kinds import FLOAT, IDENT, NODE, SPACE
from ..scene.spec import OPTIONAL, Field, Variant
from .base import BilinearConstraint
from .joint import JointType

__all__ = ["Distance", "DISTANCE"]


class Distance(BilinearConstraint):
    """Points r + A ū of ``nodes`` (one or two) at distance ``length``: node to node, or the
    single node to the ground point ``ground``.

    A quadratic constraint: the bilinear form (P qs)·(R qs) − c of `BilinearConstraint` with
    P = R = D/√(2L), c = L/2, plus, to ground, the linear and constant terms of the shift by p,
    which change C and C_q but neither Q_c nor the Hessian (both inherited)."""

    name = "distance"

    def __init__(self, nodes, length, dim, u=(None, None), ground=None, dofs_per_node=None):
        nodes = tuple(int(n) for n in np.atleast_1d(nodes))
        if len(nodes) not in (1, 2) or (len(nodes) == 1) != (ground is not None):
            raise ValueError("distance: two nodes, or one node and a ground point")
        if len(nodes) == 2 and nodes[0] == nodes[1]:
            raise ValueError("distance: the two nodes must differ")
        super().__init__(nodes, dim, dofs_per_node)
        self.length = float(length)
        if not self.length > 0.0:
            raise ValueError(f"distance: the length must be > 0 (got {self.length})")
        self.D = self._point(0, u[0]) - (self._point(1, u[1]) if len(nodes) == 2 else 0.0)
        self.p = np.zeros(dim) if ground is None else np.asarray(ground, float).ravel()
        if self.p.size != dim:
            raise ValueError(f"distance: the ground point must have {dim} components")
        self.n_eq = 1
        self.P = self.R = (self.D / np.sqrt(2.0 * self.length))[None]
        self.c = np.array([0.5 * self.length])

    def _d(self, qs):
        return self.D @ self._sub(qs) - self.p

    def C(self, qs, t=0.0):
        d = self._d(qs)
        return np.array([(d @ d - self.length ** 2) / (2.0 * self.length)])

    def C_q(self, qs, t=0.0):
        return (self._d(qs) @ self.D)[None, :] / self.length


# ------------------------------------------------------------------ scene joint "distance"

def _ends(table: dict, path: str) -> None:
    if (table["body2"] is None) == (table["ground"] is None):
        raise SceneError(f"{path}.ground" if table["body2"] is None else f"{path}.body2",
                         "give the other end as either a body (body2) or a ground point "
                         "(ground)")
    if table["body2"] is None:
        for k in ("node2", "point2"):
            if table[k] is not None:
                raise SceneError(f"{path}.{k}", "only with body2 (the other end is the "
                                                "ground point)")


def _build(c, sites):
    g1, u1, x1 = sites.site(c)
    dpn = sites.dofs_per_node
    if c["body2"] is None:
        p = np.asarray(c["ground"], float)
        L = np.linalg.norm(x1 - p) if c["length"] is None else c["length"]
        return [Distance(g1, L, sites.dim, u=(u1, None), ground=p, dofs_per_node=dpn)]
    g2, u2, x2 = sites.site(c, "2")
    L = np.linalg.norm(x1 - x2) if c["length"] is None else c["length"]
    return [Distance((g1, g2), L, sites.dim, u=(u1, u2), dofs_per_node=dpn)]


DISTANCE = JointType(Variant(
    "Distance joint (1 equation): a body point kept at a constant distance from a point of "
    "another body or from a ground point (a massless rod with spherical ends, in 2D and 3D).",
    fields=site_fields("", "of the first end") + (
        Field("body2", IDENT, "Name of the body of the other end (omitted: the end is the "
              "`ground` point).", ref="bodies", default=OPTIONAL),
        Field("node2", NODE, "ANCF body2: the node of the other end.", default=OPTIONAL,
              node_of="body2"),
        Field("point2", IDENT, "Rigid body2: name of a point of its `points` ('origin' by "
              "default).", default=OPTIONAL),
        Field("ground", SPACE, "Ground point of the other end (without body2).", unit="m",
              default=OPTIONAL),
        Field("length", FLOAT, "The distance (default: the initial distance of the two "
              "points).", unit="m", default=OPTIONAL, check=POSITIVE)),
    rules=(Rule("the other end is either `body2` (with `node2` / `point2`) or `ground`",
                _ends),)),
    _build, sites=("", "2"))
