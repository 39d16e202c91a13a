"""Pointwise kinematics shared by the elastic kernels: shape checks, element gathers and the
matrix of position-vector gradients J = Σ_a e_a ⊗ G_a at a quadrature point (DESIGN §3).

3D: J is a row-major 9-tuple, symmetric tensors Voigt 6-tuples (11, 22, 33, 12, 13, 23) of
tensor components. 2D: J is the row-major 4-tuple (j00, j01, j10, j11), symmetric tensors
Voigt 3-tuples (11, 22, 12); :func:`plane_strain_cauchy_green` embeds a planar J as diag(J, 1)
for the 3D laws. Everything is inlined into the kernels (values stay in registers).
"""

from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

__all__ = ["check3", "gather3", "jacobian3", "green_lagrange3", "check2", "gather2",
           "jacobian2", "green_lagrange2", "plane_strain_cauchy_green"]


# --------------------------------------------------------------------------- 3D

@njit(cache=True, inline="always")
def check3(e_nv, conn_nv, G, wdet):
    """(ne, nq, na) of a 3D problem, or ValueError on inconsistent shapes."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if G.shape[3] != 3 or e_nv.shape[1] != 3:
        raise ValueError("elastic kernels are 3D: G[..., 3] and e_nv[:, 3] expected")
    if conn_nv.shape[0] != ne or conn_nv.shape[1] != na:
        raise ValueError("conn_nv must be (ne, na) matching G (ne, nq, na, 3)")
    if wdet.shape[0] != ne or wdet.shape[1] != nq:
        raise ValueError("wdet must be (ne, nq) matching G")
    return ne, nq, na


@njit(cache=True, inline="always")
def gather3(e_nv, conn_nv, el, na, ee):
    """Copy the element node vectors into the contiguous scratch ee (na, 3)."""
    for a in range(na):
        k = conn_nv[el, a]
        ee[a, 0] = e_nv[k, 0]
        ee[a, 1] = e_nv[k, 1]
        ee[a, 2] = e_nv[k, 2]


@njit(cache=True, inline="always")
def jacobian3(ee, G, el, q, na):
    """J = Σ_a e_a ⊗ G_a at point q of element el, as a row-major 9-tuple."""
    j00 = j01 = j02 = j10 = j11 = j12 = j20 = j21 = j22 = 0.0
    for a in range(na):
        g0 = G[el, q, a, 0]
        g1 = G[el, q, a, 1]
        g2 = G[el, q, a, 2]
        x0 = ee[a, 0]
        x1 = ee[a, 1]
        x2 = ee[a, 2]
        j00 += x0 * g0
        j01 += x0 * g1
        j02 += x0 * g2
        j10 += x1 * g0
        j11 += x1 * g1
        j12 += x1 * g2
        j20 += x2 * g0
        j21 += x2 * g1
        j22 += x2 * g2
    return (j00, j01, j02, j10, j11, j12, j20, j21, j22)


@njit(cache=True, inline="always")
def green_lagrange3(J):
    """ε = ½(JᵀJ − I) as a Voigt 6-tuple (tensor components) from the row-major 9-tuple J."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    c00 = j00 * j00 + j10 * j10 + j20 * j20
    c11 = j01 * j01 + j11 * j11 + j21 * j21
    c22 = j02 * j02 + j12 * j12 + j22 * j22
    c01 = j00 * j01 + j10 * j11 + j20 * j21
    c02 = j00 * j02 + j10 * j12 + j20 * j22
    c12 = j01 * j02 + j11 * j12 + j21 * j22
    return (0.5 * (c00 - 1.0), 0.5 * (c11 - 1.0), 0.5 * (c22 - 1.0), 0.5 * c01, 0.5 * c02, 0.5 * c12)


# --------------------------------------------------------------------------- 2D

@njit(cache=True, inline="always")
def check2(e_nv, conn_nv, G, wdet):
    """(ne, nq, na) of a planar problem, or ValueError on inconsistent shapes."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if G.shape[3] != 2 or e_nv.shape[1] != 2:
        raise ValueError("elastic2d kernels are planar: G[..., 2] and e_nv[:, 2] expected")
    if conn_nv.shape[0] != ne or conn_nv.shape[1] != na:
        raise ValueError("conn_nv must be (ne, na) matching G (ne, nq, na, 2)")
    if wdet.shape[0] != ne or wdet.shape[1] != nq:
        raise ValueError("wdet must be (ne, nq) matching G")
    return ne, nq, na


@njit(cache=True, inline="always")
def gather2(e_nv, conn_nv, el, na, ee):
    """Copy the element node vectors into the contiguous scratch ee (na, 2)."""
    for a in range(na):
        k = conn_nv[el, a]
        ee[a, 0] = e_nv[k, 0]
        ee[a, 1] = e_nv[k, 1]


@njit(cache=True, inline="always")
def jacobian2(ee, G, el, q, na):
    """J = Σ_a e_a ⊗ G_a at point q of element el, as a row-major 4-tuple."""
    j00 = j01 = j10 = j11 = 0.0
    for a in range(na):
        g0 = G[el, q, a, 0]
        g1 = G[el, q, a, 1]
        x0 = ee[a, 0]
        x1 = ee[a, 1]
        j00 += x0 * g0
        j01 += x0 * g1
        j10 += x1 * g0
        j11 += x1 * g1
    return (j00, j01, j10, j11)


@njit(cache=True, inline="always")
def green_lagrange2(J):
    """ε = ½(JᵀJ − I) as a Voigt 3-tuple (11, 22, 12) from the row-major 4-tuple J."""
    j00, j01, j10, j11 = J
    return (0.5 * (j00 * j00 + j10 * j10 - 1.0), 0.5 * (j01 * j01 + j11 * j11 - 1.0),
            0.5 * (j00 * j01 + j10 * j11))


@njit(cache=True, inline="always")
def plane_strain_cauchy_green(J):
    """(C, det J) of the plane-strain embedding diag(J, 1): C = (c11, c22, 1, c12, 0, 0) as the
    3D Voigt 6-tuple of `materials.invariants`, det J = j00 j11 − j01 j10."""
    j00, j01, j10, j11 = J
    C = (j00 * j00 + j10 * j10, j01 * j01 + j11 * j11, 1.0, j00 * j01 + j10 * j11, 0.0, 0.0)
    return C, j00 * j11 - j01 * j10
