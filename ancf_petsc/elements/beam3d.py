"""Three-dimensional fully parameterized ANCF beam (2 nodes, 24 dof), DESIGN §4.

Node k carries the four node vectors r^k, r^k_x, r^k_y, r^k_z ∈ R³ (Grossi & Shabana 2019, §4),
so the element coordinates are e = [r¹, r¹ₓ, r¹ᵧ, r¹_z, r², r²ₓ, r²ᵧ, r²_z] = (e_0, ..., e_7) and
the position field is r(x) = S(x) e = Σ_a s_a(x) e_a, element dof 3a + i. In the straight
configuration x ∈ [0, l], y ∈ [−w/2, w/2], z ∈ [−h/2, h/2] with ξ = x/l, η = y/l, ζ = z/l:

    s1 = 1 − 3ξ² + 2ξ³,  s2 = l(ξ − 2ξ² + ξ³),  s3 = l(η − ξη),  s4 = l(ζ − ξζ),
    s5 = 3ξ² − 2ξ³,      s6 = l(−ξ² + ξ³),      s7 = lξη,         s8 = lξζ.

This module provides the shape functions, a straight mesh generator and the per-point reference
data (G_a = J0⁻ᵀ ∇ₓs_a, w·det J0) consumed by the kernels of `kernels.elastic3d`, plus the
constant mass matrix M̄ (M = M̄ ⊗ I₃) and the gravity weights ∫ρ0 s_a dV0 (DESIGN §3).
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

NAME = "beam3d"
DIM = 3
NODES_PER_ELEMENT = 2
VECTORS_PER_NODE = 4
SHAPE_COUNT = 8

# s_a s_b det J0 has degree ≤ 10 in ξ and ≤ 3 in η, ζ (det J0 is quartic in ξ, linear in η, ζ
# for a curved reference): 6 × 2 × 2 Gauss points integrate it exactly; (6, 3, 3) for margin.
MASS_RULE = (6, 3, 3)


def shape_functions(x, y, z, l):
    """s(x) (…, 8) at straight coordinates (x, y, z) of an element of length l (DESIGN §4)."""
    x, y, z, l = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, z, l)))
    xi, eta, zeta = x / l, y / l, z / l
    s = np.empty(x.shape + (8,))
    s[..., 0] = 1.0 - 3.0 * xi**2 + 2.0 * xi**3
    s[..., 1] = l * (xi - 2.0 * xi**2 + xi**3)
    s[..., 2] = l * (eta - xi * eta)
    s[..., 3] = l * (zeta - xi * zeta)
    s[..., 4] = 3.0 * xi**2 - 2.0 * xi**3
    s[..., 5] = l * (-(xi**2) + xi**3)
    s[..., 6] = l * xi * eta
    s[..., 7] = l * xi * zeta
    return s


def shape_gradients(x, y, z, l):
    """∂s_a/∂(x, y, z) (…, 8, 3) with respect to the physical straight coordinates."""
    x, y, z, l = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, z, l)))
    xi, eta, zeta = x / l, y / l, z / l
    g = np.zeros(x.shape + (8, 3))
    g[..., 0, 0] = (-6.0 * xi + 6.0 * xi**2) / l
    g[..., 1, 0] = 1.0 - 4.0 * xi + 3.0 * xi**2
    g[..., 2, 0] = -eta
    g[..., 2, 1] = 1.0 - xi
    g[..., 3, 0] = -zeta
    g[..., 3, 2] = 1.0 - xi
    g[..., 4, 0] = (6.0 * xi - 6.0 * xi**2) / l
    g[..., 5, 0] = -2.0 * xi + 3.0 * xi**2
    g[..., 6, 0] = eta
    g[..., 6, 1] = xi
    g[..., 7, 0] = zeta
    g[..., 7, 2] = xi
    return g


def straight_mesh(length, n_elements, origin=(0.0, 0.0, 0.0)):
    """Straight beam along +x -> (nodes_e0 (n_nodes, 4, 3), conn (n_elements, 2) int64).

    nodes_e0[k] = [r, r_x, r_y, r_z] with r_x = (1,0,0), r_y = (0,1,0), r_z = (0,0,1).
    """
    line = StraightLine(length, n_elements, origin)
    return (line.node_vectors(np.arange(line.n_nodes)),
            line.element_nodes(np.arange(line.n_elements)))


def element_vectors(nodes_e0, conn):
    """Gather the element node vectors -> (ne, 8, 3), order [r¹, r¹ₓ, r¹ᵧ, r¹_z, r², …]."""
    return gather_node_vectors(nodes_e0, conn)


def element_lengths(nodes_e0, conn):
    """Lengths (ne,) of straight elements: distance between the two end-node positions."""
    return straight_lengths(nodes_e0, conn)


def node_vector_connectivity(conn):
    """conn_nv (ne, 8) int64: indices of the element node vectors in nodes.reshape(-1, 3)."""
    return _node_vector_connectivity(conn, VECTORS_PER_NODE)


def _points(lengths, width, height, rule):
    """Straight-configuration Gauss points x (ne, nq), y, z (nq,) and weights (ne, nq)."""
    pts, w = box_rule(rule, (0.0, -0.5 * width, -0.5 * height), (1.0, 0.5 * width, 0.5 * height))
    lengths = np.asarray(lengths, dtype=np.float64).reshape(-1, 1)
    return lengths * pts[:, 0], pts[:, 1], pts[:, 2], lengths * w


def _reference_jacobian(e0_el, grads):
    """J0 = ∂X/∂x = Σ_a e0_a ⊗ ∇ₓs_a (ne, nq, 3, 3), checked for det J0 > 0 (§4)."""
    J0 = np.einsum("eai,eqaj->eqij", e0_el, grads)
    det = np.linalg.det(J0)
    if np.any(det <= 0.0):
        raise ValueError("reference configuration is inverted or degenerate (det J0 <= 0)")
    return J0, det


def reference_data(e0_el, lengths, *, width, height, rule=(5, 3, 3)):
    """Per-point reference data of DESIGN §3 -> (G (ne, nq, 8, 3), wdet (ne, nq)).

    G[e, q, a] = J0⁻ᵀ ∇ₓs_a and wdet[e, q] = w_q (incl. the box mapping) · det J0, so that
    J = Σ_a e_a ⊗ G_a = Je J0⁻¹ (§4 of the paper) and ∫_{V0} f dV0 ≈ Σ_q wdet f.
    rule: Gauss points per direction (x, y, z); nq = nx·ny·nz.
    """
    e0_el = np.asarray(e0_el, dtype=np.float64)
    x, y, z, w = _points(lengths, width, height, rule)
    grads = shape_gradients(x, y[None, :], z[None, :], np.asarray(lengths).reshape(-1, 1))
    J0, det = _reference_jacobian(e0_el, grads)
    G = np.einsum("eqjk,eqaj->eqak", np.linalg.inv(J0), grads)
    return np.ascontiguousarray(G), np.ascontiguousarray(w * det)


def _density_weights(e0_el, lengths, width, height, rho):
    """Shape values s (ne, nq, 8) and ρ0 w det J0 (ne, nq) at the exact mass rule."""
    e0_el = np.asarray(e0_el, dtype=np.float64)
    l = np.asarray(lengths, dtype=np.float64).reshape(-1, 1)
    x, y, z, w = _points(lengths, width, height, MASS_RULE)
    s = shape_functions(x, y[None, :], z[None, :], l)
    _, det = _reference_jacobian(e0_el, shape_gradients(x, y[None, :], z[None, :], l))
    rho = np.asarray(rho, dtype=np.float64).reshape(-1, 1)
    return s, rho * w * det


def mass_bar(e0_el, lengths, *, width, height, rho):
    """Scalar element mass matrices M̄_ab = ∫ρ0 s_a s_b dV0 (ne, 8, 8), exact; M = M̄ ⊗ I₃.

    rho: scalar or per-element (ne,) reference density.
    """
    s, rw = _density_weights(e0_el, lengths, width, height, rho)
    return np.ascontiguousarray(np.einsum("eq,eqa,eqb->eab", rw, s, s))


def volume_weights(e0_el, lengths, *, width, height, rho):
    """∫ρ0 s_a dV0 (ne, 8), exact: the gravity force on node vector a is g times this (§3)."""
    s, rw = _density_weights(e0_el, lengths, width, height, rho)
    return np.ascontiguousarray(np.einsum("eq,eqa->ea", rw, s))
