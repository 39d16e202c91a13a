"""Slider (point on a fixed line) and prismatic joint to ground (DESIGN §5, §8.5 slider block).

Line through p₀ with direction u; n₁ (, n₂) an orthonormal basis of its normal space. The
slider point x = r + A ū of the node (ū = 0: the node position) satisfies

    C_k = n_k·(x − p₀) = 0,        k = 1 .. d−1        (1 equation in 2D, 2 in 3D)

The prismatic variant also locks the orientation of the node frame a_i = r_x, r_y, (r_z)
onto a fixed frame F = [f₁ f₂ (f₃)] (the node frame at assembly; identity by default):

    2D: a₁·f₂ = 0                     3D: a₁·f₂ = a₁·f₃ = a₂·f₃ = 0

which with orthonormal a_i (reference node) is exactly a_i = f_i (the rotation is locked
without the redundant 4 resp. 9 equations A = F); for an ANCF node it locks the rotation and
leaves the stretches free. All equations are affine: C_t = 0, Q_c = 0 (eq. 17).
"""

import numpy as np

from ..scene.errors import SceneError
from ..scene.fields import site_fields
from ..scene.kinds import SPACE
from ..scene.spec import OPTIONAL, Field, Variant
from .base import AffineConstraint, orthonormal_complement
from .joint import JointType

__all__ = ["Slider", "Prismatic", "SLIDER", "PRISMATIC"]


class Slider(AffineConstraint):
    """Point r + A ū of ``node`` on the ground line p₀ + s u; ``prismatic`` locks rotation."""

    name = "slider"

    def __init__(self, node, point, direction, dim, u=None, prismatic=False, orientation=None,
                 dofs_per_node=None):
        super().__init__((node,), dim, dofs_per_node)
        self.point = np.asarray(point, dtype=np.float64).ravel()
        d = np.asarray(direction, dtype=np.float64).ravel()
        if self.point.size != dim or d.size != dim:
            raise ValueError(f"slider: point and direction must have {dim} components")
        self.direction = d / np.linalg.norm(d)
        self.normals = orthonormal_complement(self.direction)
        rows = [self.normals @ self._point(0, u)]
        g = [self.normals @ self.point]
        self.prismatic = bool(prismatic)
        if self.prismatic:
            F = np.eye(dim) if orientation is None else np.asarray(orientation, dtype=np.float64)
            if F.shape != (dim, dim):
                raise ValueError(f"slider: orientation must be {dim}×{dim}")
            self.orientation = F
            for i in range(dim - 1):
                for j in range(i + 1, dim):
                    rows.append(F[:, j][None, :] @ self._direction(0, np.eye(dim)[i]))
                    g.append(np.zeros(1))
        self.B = np.vstack(rows)
        self.g = np.concatenate(g)
        self.n_eq = self.B.shape[0]


class Prismatic(Slider):
    """Slider with the orientation locked (prismatic joint to ground)."""

    name = "prismatic"

    def __init__(self, node, point, direction, dim, u=None, orientation=None, dofs_per_node=None):
        super().__init__(node, point, direction, dim, u=u, prismatic=True,
                         orientation=orientation, dofs_per_node=dofs_per_node)


# ------------------------------------------------------------------ scene joints "slider", "prismatic"

def _check(c, path, dim, bodies):
    if not any(c["direction"]):
        raise SceneError(f"{path}.direction", "must be a non-zero vector")


def _build_slider(c, sites):
    g, u, pos = sites.site(c)
    p0 = pos if c["line_point"] is None else c["line_point"]
    return [Slider(g, p0, c["direction"], sites.dim, u=u, dofs_per_node=sites.dofs_per_node)]


def _build_prismatic(c, sites):
    g, u, pos = sites.site(c)
    p0 = pos if c["line_point"] is None else c["line_point"]
    return [Prismatic(g, p0, c["direction"], sites.dim, u=u, orientation=sites.frame(g),
                      dofs_per_node=sites.dofs_per_node)]


def _line_fields():
    return site_fields("", "sliding") + (
        Field("direction", SPACE, "Direction of the line."),
        Field("line_point", SPACE, "A point of the line (default: the body point's "
              "initial position).", unit="m", default=OPTIONAL))


SLIDER = JointType(Variant("Body point on a fixed ground line (d - 1 equations).",
                           fields=_line_fields()), _build_slider, check=_check)
PRISMATIC = JointType(Variant(
    "Slider whose body frame keeps its initial orientation (2D: 2 equations, 3D: 5).",
    fields=_line_fields()), _build_prismatic, check=_check)
