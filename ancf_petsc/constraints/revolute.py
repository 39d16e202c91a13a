"""Revolute joint: coincident points and, in 3D, a common axis (DESIGN §5).

In 2D the revolute joint is the coincidence of two points (`spherical.Spherical`, the planar
revolute joint); in 3D (`Revolute3D`):

Position (3 equations), as the spherical joint (node to node) or the pin (node to ground):
    r_i + A_i ū_i − (r_j + A_j ū_j) = 0     or     r_i + A_i ū_i − p = 0.

Axis (2 equations). The axis of node i is the body-fixed direction a_i = A_i ā_i
(ā_i = (0, 0, 1) by default: a_i = r_z). Parallelism a_i ∥ k is imposed by orthogonality to
two vectors spanning the plane normal to k, never by a_i × k = 0 (three equations of rank two,
which makes C_q singular):

* to ground, k fixed:  e_m·a_i = 0, m = 1, 2, with {e₁, e₂} an orthonormal basis of k⊥ —
  affine: C_t = 0, Q_c = 0;
* node to node, k = A_j ā_j: the two body-fixed vectors b_m = A_j b̄_m of node j with
  {b̄₁, b̄₂} an orthonormal basis of ā_j⊥ in node j's frame:
      C_m = a_i·b_m = (A_i ā_i)·(A_j b̄_m) = 0,  m = 1, 2,
  bilinear: C_q,m = b_mᵀ ∂a_i/∂q + a_iᵀ ∂b_m/∂q, Q_c,m = −2 ȧ_i·ḃ_m (eq. 17).
  (The standard ANCF form r_z^i·r_x^j = r_z^i·r_y^j = 0 for ā = e_z.)

For orthonormal frames (reference nodes) the rows are unit vectors orthogonal to each other
and to the position rows at the solution, so the joint adds 5 independent rows. For an ANCF
node j the axis is the normal of the plane of its deformed vectors b₁, b₂ (its cross section),
which is the natural definition once the gradients stretch and shear.
"""

import numpy as np

from ..scene.errors import SceneError
from ..scene.fields import site_fields
from ..scene.kinds import VEC3
from ..scene.spec import OPTIONAL, Field, Variant
from .base import AffineConstraint, BilinearConstraint, ConstraintStack, orthonormal_complement
from .joint import JointType
from .pin import Pin
from .spherical import Spherical

__all__ = ["Revolute3D", "REVOLUTE"]


class _GroundAxis(AffineConstraint):
    name = "revolute3d:axis"

    def __init__(self, node, axis_bar, ground_axis, dofs_per_node):
        super().__init__((node,), 3, dofs_per_node)
        E = orthonormal_complement(ground_axis)
        self.n_eq = 2
        self.B = E @ self._direction(0, axis_bar)
        self.g = np.zeros(2)


class _NodeAxis(BilinearConstraint):
    name = "revolute3d:axis"

    def __init__(self, node_i, node_j, axis_i, axis_j, dofs_per_node):
        super().__init__((node_i, node_j), 3, dofs_per_node)
        Bbar = orthonormal_complement(axis_j)
        self.n_eq = 2
        Pi = self._direction(0, axis_i)
        self.P = np.stack([Pi, Pi])
        self.R = np.stack([self._direction(1, b) for b in Bbar])
        self.c = np.zeros(2)


class Revolute3D(ConstraintStack):
    """Revolute joint of ``node_i`` to ``node_j`` or, with node_j None, to ground.

    Parameters
    ----------
    axis : ā_i, the joint axis in node i's frame (default (0, 0, 1)).
    axis_j : ā_j in node j's frame (default ``axis``); node-to-node only.
    ground_axis : fixed global axis k; ground only (A_i ā_i must be ∥ k at assembly).
    point : ground point p; ground only.
    u_i, u_j : body-frame offsets of the joint point (default 0: the node positions).
    """

    name = "revolute3d"

    def __init__(self, node_i, node_j=None, *, point=None, axis=(0.0, 0.0, 1.0), axis_j=None,
                 ground_axis=None, u_i=None, u_j=None, dofs_per_node=None):
        axis = np.asarray(axis, dtype=np.float64).ravel()
        if node_j is None:
            if point is None or ground_axis is None:
                raise ValueError("revolute3d to ground needs point and ground_axis")
            parts = [Pin(node_i, point, 3, u=u_i, dofs_per_node=dofs_per_node),
                     _GroundAxis(node_i, axis, np.asarray(ground_axis, float), dofs_per_node)]
            nodes = (node_i,)
            self.ground_axis = np.asarray(ground_axis, float) / np.linalg.norm(ground_axis)
        else:
            aj = axis if axis_j is None else np.asarray(axis_j, dtype=np.float64).ravel()
            parts = [Spherical(node_i, node_j, 3, u_i=u_i, u_j=u_j, dofs_per_node=dofs_per_node),
                     _NodeAxis(node_i, node_j, axis, aj, dofs_per_node)]
            nodes = (node_i, node_j)
        super().__init__(parts, nodes, 3, dofs_per_node)
        self.axis = axis


# ------------------------------------------------------------------ scene joint "revolute"

def _check(c, path, dim, bodies):
    if dim == 2:
        for k in ("axis", "axis2"):
            if c[k] is not None:
                raise SceneError(f"{path}.{k}", "planar joints turn about z: no axis")


def _build(c, sites):
    (g1, u1, _), (g2, u2, _) = sites.site(c), sites.site(c, "2")
    dpn = sites.dofs_per_node
    if sites.dim == 3:
        return [Revolute3D(g1, g2, axis=c["axis"] or [0.0, 0.0, 1.0], axis_j=c["axis2"],
                           u_i=u1, u_j=u2, dofs_per_node=dpn)]
    return [Spherical(g1, g2, 2, u_i=u1, u_j=u2, dofs_per_node=dpn)]


REVOLUTE = JointType(Variant(
    "Revolute joint between two bodies: coincident points (d equations); in 3D also a "
    "common axis (2 more: axis of body 1 parallel to axis2 of body 2).",
    fields=site_fields("", "of the first side") + site_fields("2", "of the second side") + (
        Field("axis", VEC3, "3D only: the joint axis in body 1's frame (default "
              "[0, 0, 1]).", default=OPTIONAL),
        Field("axis2", VEC3, "3D only: the joint axis in body 2's frame (default "
              "`axis`).", default=OPTIONAL))),
    _build, sites=("", "2"), check=_check)
