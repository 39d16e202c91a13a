"""Rigid attachment of a node to a reference node (DESIGN §5; §8.3 tire beads on the rim).

The reference node carries r and A = [a₁ a₂ (a₃)] (its gradient vectors, orthonormal by
its own constraints, see reference_node.py). An attached node — an ANCF node or another
reference node — moves with the body: with its body-frame position ū and body-frame
gradient components Ḡ = [ḡ₁ ḡ₂ (ḡ₃)] (constants, from the assembled configuration)

    r_node − (r_ref + A ū) = 0,          e_k − A ḡ_k = 0,  k = 1 .. (vectors per node − 1)

d(d+1) equations (6 in 2D, 12 in 3D), affine in q: C_q = [−S(1, ū); I] blocks, C_t = 0,
Q_c = 0 (eq. 17). Attaching all gradients clamps the node's frame to the body (the bead of a
tire is clamped to the rim, the node's cross-section cannot deform); ``gradients=False``
attaches the position only (a spherical joint to the body point ū).
"""

import numpy as np

from ..scene.errors import SceneError
from ..scene.kinds import BOOL, IDENT, NODE
from ..scene.spec import Field, Variant
from .base import AffineConstraint
from .joint import JointType

__all__ = ["RigidAttachment", "ATTACHMENT"]


class RigidAttachment(AffineConstraint):
    """Node ``node`` rigidly attached to the reference node ``ref_node``."""

    name = "attachment"

    def __init__(self, ref_node, node, u_bar, dim, G_bar=None, gradients=True,
                 dofs_per_node=None):
        if int(ref_node) == int(node):
            raise ValueError("attachment: a node cannot be attached to itself")
        super().__init__((ref_node, node), dim, dofs_per_node)
        m = self.vectors_per_node - 1
        if m != dim:
            raise ValueError("attachment: the reference node needs d gradient vectors")
        self.u_bar = np.asarray(u_bar, dtype=np.float64).ravel()
        if self.u_bar.size != dim:
            raise ValueError(f"attachment: u_bar must have {dim} components")
        self.G_bar = np.eye(dim) if G_bar is None else np.asarray(G_bar, dtype=np.float64)
        if self.G_bar.shape != (dim, m):
            raise ValueError(f"attachment: G_bar must be {dim}×{m}")
        rows = [self._point(1) - self._point(0, self.u_bar)]
        if gradients:
            for k in range(m):
                ek = np.zeros(dim)
                ek[k] = 1.0
                rows.append(self._direction(1, ek) - self._direction(0, self.G_bar[:, k]))
        self.gradients = bool(gradients)
        self.B = np.vstack(rows)
        self.n_eq = self.B.shape[0]
        self.g = np.zeros(self.n_eq)

    @classmethod
    def from_configuration(cls, ref_node, node, q_ref, q_node, dim, gradients=True):
        """Attachment that holds the current relative configuration: ū = A⁻¹(r_node − r_ref),
        Ḡ = A⁻¹ [e₁ … e_d] with A the reference node's gradient columns in q_ref."""
        q_ref = np.asarray(q_ref, dtype=np.float64).reshape(-1, dim)
        q_node = np.asarray(q_node, dtype=np.float64).reshape(-1, dim)
        A = q_ref[1:dim + 1].T
        u_bar = np.linalg.solve(A, q_node[0] - q_ref[0])
        G_bar = np.linalg.solve(A, q_node[1:].T)
        return cls(ref_node, node, u_bar, dim, G_bar=G_bar, gradients=gradients,
                   dofs_per_node=q_ref.size)


# ------------------------------------------------------------------ scene joint "attachment"

def _check(c, path, dim, bodies):
    if bodies[c["body"]]["element"] != "rigid":
        raise SceneError(f"{path}.body", f"{c['body']!r} is not a rigid body (nodes are "
                                         "attached to rigid bodies)")
    if c["target"] == c["body"]:
        raise SceneError(f"{path}.target", "a body cannot be attached to itself")


def _build(c, sites):
    ref = sites.reference_node(c["body"])
    return [RigidAttachment.from_configuration(ref, int(g), sites.coordinates(ref),
                                               sites.coordinates(int(g)), sites.dim,
                                               gradients=c["gradients"])
            for g in sites.nodes(c["target"], c["node"])]


ATTACHMENT = JointType(Variant(
    "Rigid attachment of nodes to a rigid body, holding their initial relative "
    "configuration: position (d equations) and, by default, gradients (d^2 more).",
    fields=(Field("body", IDENT, "Name of the rigid body.", ref="bodies"),
            Field("target", IDENT, "Name of the body whose nodes are attached.",
                  ref="bodies"),
            Field("node", NODE, "Attached node of `target`, or a node set (e.g. "
                  "\"bead0\").", node_of="target", node_set=True),
            Field("gradients", BOOL, "Attach the gradients too (false: position "
                  "only, a spherical joint to the body).", default=True))),
    _build, sites=(), check=_check)
