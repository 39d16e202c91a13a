"""Planar shear-deformable ANCF beam (2 nodes, 12 dof), DESIGN §4; paper §§8.4, 8.5.

Node k carries the three node vectors r^k, r^k_x, r^k_y ∈ R², so the element coordinates are
e = [r¹, r¹ₓ, r¹ᵧ, r², r²ₓ, r²ᵧ] = (e_0, ..., e_5) and the position field is
r(x) = S(x) e = Σ_a s_a(x) e_a, element dof 2a + i. In the straight configuration x ∈ [0, l],
y ∈ [−h/2, h/2] (h: in-plane height) with ξ = x/l, η = y/l — the 3D beam without ζ:

    s1 = 1 − 3ξ² + 2ξ³,  s2 = l(ξ − 2ξ² + ξ³),  s3 = l(η − ξη),
    s4 = 3ξ² − 2ξ³,      s5 = l(−ξ² + ξ³),      s6 = lξη.

The out-of-plane width w is a constant thickness: dV0 = w det J0 dx dy, so that forces, mass and
energy come out per element (not per unit thickness). This module provides the shape functions,
a straight mesh generator, the per-point reference data (G_a = J0⁻ᵀ∇ₓs_a, w_q·w·det J0) consumed
by the kernels of `kernels.elastic2d`, the constant mass matrix M̄ (M = M̄ ⊗ I₂) and the gravity
weights ∫ρ0 s_a dV0 (DESIGN §3). The API mirrors `beam3d`, with the section sizes as keywords:
width (the thickness, along z) and height (in the plane, along y).
"""

import numpy as np

from .connectivity import StraightLine, gather_node_vectors, straight_lengths
from .connectivity import node_vector_connectivity as _node_vector_connectivity
from .quadrature import box_rule

__all__ = [
    "NAME", "DIM", "NODES_PER_ELEMENT", "VECTORS_PER_NODE", "SHAPE_COUNT", "MASS_RULE",
    "shape_functions", "shape_gradients", "straight_mesh", "element_vectors",
    "element_lengths", "node_vector_connectivity", "reference_data", "mass_bar",
    "volume_weights",
]

NAME = "beam2d"
DIM = 2
NODES_PER_ELEMENT = 2
VECTORS_PER_NODE = 3
SHAPE_COUNT = 6

# s_a s_b det J0 has degree ≤ 9 in ξ and ≤ 3 in η (det J0 is cubic in ξ, linear in η for a
# curved reference): 5 × 2 Gauss points integrate it exactly; (6, 3) for margin.
MASS_RULE = (6, 3)


def shape_functions(x, y, l):
    """s(x) (…, 6) at straight coordinates (x, y) of an element of length l (DESIGN §4)."""
    x, y, l = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, l)))
    xi, eta = x / l, y / l
    s = np.empty(x.shape + (6,))
    s[..., 0] = 1.0 - 3.0 * xi**2 + 2.0 * xi**3
    s[..., 1] = l * (xi - 2.0 * xi**2 + xi**3)
    s[..., 2] = l * (eta - xi * eta)
    s[..., 3] = 3.0 * xi**2 - 2.0 * xi**3
    s[..., 4] = l * (-(xi**2) + xi**3)
    s[..., 5] = l * xi * eta
    return s


def shape_gradients(x, y, l):
    """∂s_a/∂(x, y) (…, 6, 2) with respect to the physical straight coordinates."""
    x, y, l = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, l)))
    xi, eta = x / l, y / l
    g = np.zeros(x.shape + (6, 2))
    g[..., 0, 0] = (-6.0 * xi + 6.0 * xi**2) / l
    g[..., 1, 0] = 1.0 - 4.0 * xi + 3.0 * xi**2
    g[..., 2, 0] = -eta
    g[..., 2, 1] = 1.0 - xi
    g[..., 3, 0] = (6.0 * xi - 6.0 * xi**2) / l
    g[..., 4, 0] = -2.0 * xi + 3.0 * xi**2
    g[..., 5, 0] = eta
    g[..., 5, 1] = xi
    return g


def straight_mesh(length, n_elements, origin=(0.0, 0.0)):
    """Straight beam along +x -> (nodes_e0 (n_nodes, 3, 2), conn (n_elements, 2) int64).

    nodes_e0[k] = [r, r_x, r_y] with r_x = (1, 0), r_y = (0, 1).
    """
    line = StraightLine(length, n_elements, origin)
    return (line.node_vectors(np.arange(line.n_nodes)),
            line.element_nodes(np.arange(line.n_elements)))


def element_vectors(nodes_e0, conn):
    """Gather the element node vectors -> (ne, 6, 2), order [r¹, r¹ₓ, r¹ᵧ, r², r²ₓ, r²ᵧ]."""
    return gather_node_vectors(nodes_e0, conn)


def element_lengths(nodes_e0, conn):
    """Lengths (ne,) of straight elements: distance between the two end-node positions."""
    return straight_lengths(nodes_e0, conn)


def node_vector_connectivity(conn):
    """conn_nv (ne, 6) int64: indices of the element node vectors in nodes.reshape(-1, 2)."""
    return _node_vector_connectivity(conn, VECTORS_PER_NODE)


def _points(lengths, width, height, rule):
    """Straight-configuration Gauss points x (ne, nq), y (nq,) and weights·width (ne, nq)."""
    pts, w = box_rule(rule, (0.0, -0.5 * height), (1.0, 0.5 * height))
    lengths = np.asarray(lengths, dtype=np.float64).reshape(-1, 1)
    return lengths * pts[:, 0], pts[:, 1], (float(width) * lengths) * w


def _reference_jacobian(e0_el, grads):
    """J0 = ∂X/∂x = Σ_a e0_a ⊗ ∇ₓs_a (ne, nq, 2, 2), checked for det J0 > 0 (§4)."""
    J0 = np.einsum("eai,eqaj->eqij", e0_el, grads)
    det = J0[..., 0, 0] * J0[..., 1, 1] - J0[..., 0, 1] * J0[..., 1, 0]
    if np.any(det <= 0.0):
        raise ValueError("reference configuration is inverted or degenerate (det J0 <= 0)")
    return J0, det


def reference_data(e0_el, lengths, *, width, height, rule=(5, 3)):
    """Per-point reference data of DESIGN §3 -> (G (ne, nq, 6, 2), wdet (ne, nq)).

    G[e, q, a] = J0⁻ᵀ ∇ₓs_a and wdet[e, q] = w_q (incl. the box mapping) · width · det J0, so that
    J = Σ_a e_a ⊗ G_a = Je J0⁻¹ (§4 of the paper) and ∫_{V0} f dV0 ≈ Σ_q wdet f.
    rule: Gauss points per direction (x, y); nq = nx·ny.
    """
    e0_el = np.asarray(e0_el, dtype=np.float64)
    x, y, w = _points(lengths, width, height, rule)
    grads = shape_gradients(x, y[None, :], np.asarray(lengths).reshape(-1, 1))
    J0, det = _reference_jacobian(e0_el, grads)
    G = np.einsum("eqjk,eqaj->eqak", np.linalg.inv(J0), grads)
    return np.ascontiguousarray(G), np.ascontiguousarray(w * det)


def _density_weights(e0_el, lengths, width, height, rho):
    """Shape values s (ne, nq, 6) and ρ0 w det J0 (ne, nq) at the exact mass rule."""
    e0_el = np.asarray(e0_el, dtype=np.float64)
    l = np.asarray(lengths, dtype=np.float64).reshape(-1, 1)
    x, y, w = _points(lengths, width, height, MASS_RULE)
    s = shape_functions(x, y[None, :], l)
    _, det = _reference_jacobian(e0_el, shape_gradients(x, y[None, :], l))
    rho = np.asarray(rho, dtype=np.float64).reshape(-1, 1)
    return s, rho * w * det


def mass_bar(e0_el, lengths, *, width, height, rho):
    """Scalar element mass matrices M̄_ab = ∫ρ0 s_a s_b dV0 (ne, 6, 6), exact; M = M̄ ⊗ I₂.

    dV0 = width · det J0 dx dy; rho: scalar or per-element (ne,) reference density.
    """
    s, rw = _density_weights(e0_el, lengths, width, height, rho)
    return np.ascontiguousarray(np.einsum("eq,eqa,eqb->eab", rw, s, s))


def volume_weights(e0_el, lengths, *, width, height, rho):
    """∫ρ0 s_a dV0 (ne, 6), exact: the gravity force on node vector a is g times this (§3)."""
    s, rw = _density_weights(e0_el, lengths, width, height, rho)
    return np.ascontiguousarray(np.einsum("eq,eqa->ea", rw, s))
