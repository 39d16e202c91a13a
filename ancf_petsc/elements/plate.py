"""Fully parameterized ANCF plate (4 nodes, 48 dof), DESIGN §4; Grossi & Shabana 2019, §4.

Node k carries the four node vectors r^k, r^k_x, r^k_y, r^k_z ∈ R³, so the element coordinates
are e = [r¹, r¹ₓ, r¹ᵧ, r¹_z, …, r⁴, r⁴ₓ, r⁴ᵧ, r⁴_z] = (e_0, …, e_15), element dof 3a + i, and
r(x) = S(x) e = Σ_a s_a(x) e_a. The straight element is x ∈ [0, a] × [0, b] × [−t/2, t/2] with
the nodes at (0, 0), (a, 0), (a, b), (0, b) of the mid-surface z = 0.

Each component of r is spanned by the 16 monomials (DESIGN §4)

    P = {1, x, y, z, xy, xz, yz, x², y², xyz, x³, y³, x²y, xy², x³y, xy³},

and S follows from inverting the 16 nodal interpolation conditions r, r_x, r_y, r_z at the
four nodes. The z-free terms (12) are fixed by r, r_x, r_y (a cubic mid-surface), the four
z-terms z·{1, x, y, xy} by the bilinear r_z field. Along an edge, r and r_z depend on that
edge's two nodes only, so the 3D field is C⁰ across elements (the cross-edge slope is not).
The inversion is done once on the unit square in ξ = x/a, η = y/b (z unscaled): with
ŝ = P(ξ, η, z) Ĉ⁻¹ the shape functions are s_a = c_a ŝ_a with the node scales
c = (1, a, b, 1) (since r_ξ = a r_x, r_η = b r_y).

A curved reference configuration is given by the reference nodal coordinates e0 alone:
J0 = ∂X/∂x = Σ_a e0_a ⊗ ∇ₓs_a, J = Je J0⁻¹, dV0 = det J0 dV (paper §4, DESIGN §3). The module
mirrors `beam3d`: per-point reference data (G_a = J0⁻ᵀ∇ₓs_a, w det J0) for the generic kernels
of `kernels.elastic3d`, the constant scalar mass matrix M̄ (M = M̄ ⊗ I₃) and the gravity weights.
Element sizes are given per element, sizes (ne, 2) = (a, b); thickness t is a scalar or (ne,).
"""

import functools

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from .connectivity import gather_node_vectors
from .connectivity import node_vector_connectivity as _node_vector_connectivity
from .quadrature import box_rule, gauss_legendre

__all__ = [
    "NAME", "DIM", "NODES_PER_ELEMENT", "VECTORS_PER_NODE", "SHAPE_COUNT", "MASS_RULE",
    "MONOMIAL_POWERS", "shape_functions", "shape_gradients", "element_vectors",
    "node_vector_connectivity", "reference_data", "mass_bar", "volume_weights",
]

NAME = "plate"
DIM = 3
NODES_PER_ELEMENT = 4
VECTORS_PER_NODE = 4
SHAPE_COUNT = 16

# s_a has degree ≤ 3 in ξ, ≤ 3 in η, ≤ 1 in z; the columns of J0 have degrees (2, 3, 1),
# (3, 2, 1), (1, 1, 0) in (ξ, η, z), so det J0 has degree ≤ (6, 6, 2) for a curved reference
# and s_a s_b det J0 ≤ (12, 12, 4): 7 × 7 × 3 Gauss points integrate it exactly.
MASS_RULE = (7, 7, 3)

# Powers (p_x, p_y, p_z) of the 16 monomials, in the order of DESIGN §4.
MONOMIAL_POWERS = np.array([
    (0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1), (2, 0, 0),
    (0, 2, 0), (1, 1, 1), (3, 0, 0), (0, 3, 0), (2, 1, 0), (1, 2, 0), (3, 1, 0), (1, 3, 0),
], dtype=np.int64)

# Nodes of the unit square (ξ, η) in element order.
_NODES_XI = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])

# Elements are processed in chunks of this many in the vectorized set-up routines (bounded
# temporaries for 10⁵-element meshes, no Python work per element).
_CHUNK = 4096


def _monomials(xi, eta, z, deriv=None):
    """P_j(ξ, η, z) (…, 16), or its derivative ∂P_j/∂(ξ, η, z)[deriv] for deriv ∈ {0, 1, 2}."""
    coords = (xi, eta, z)
    out = np.ones(np.shape(xi) + (16,))
    for d in range(3):
        p = MONOMIAL_POWERS[:, d]
        c = np.asarray(coords[d])[..., None]
        if d == deriv:
            out *= p * c ** np.maximum(p - 1, 0)
        else:
            out *= c ** p
    return out


def _inverse_interpolation_matrix():
    """Ĉ⁻¹ (16, 16) with Ĉ[4k + m] = (P, ∂_ξP, ∂_ηP, ∂_zP) at node k of the unit square, z = 0."""
    C = np.empty((16, 16))
    for k, (xi, eta) in enumerate(_NODES_XI):
        C[4 * k] = _monomials(xi, eta, 0.0)
        for d in range(3):
            C[4 * k + 1 + d] = _monomials(xi, eta, 0.0, deriv=d)
    Cinv = np.linalg.inv(C)
    # the exact inverse is an integer matrix (entries in −3..3): remove the inversion round-off
    exact = np.rint(Cinv)
    assert np.abs(Cinv - exact).max() < 1e-9
    return exact


_CINV = _inverse_interpolation_matrix()


def _node_scales(a, b):
    """c (…, 16) = (1, a, b, 1) per node: s_a = c_a ŝ_a."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    c = np.ones(a.shape + (16,))
    c[..., 1::4] = a[..., None]
    c[..., 2::4] = b[..., None]
    return c


def shape_functions(x, y, z, a, b):
    """s(x) (…, 16) at straight coordinates (x, y, z) of an a × b element (DESIGN §4)."""
    x, y, z, a, b = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, z, a, b)))
    return (_monomials(x / a, y / b, z) @ _CINV) * _node_scales(a, b)


def shape_gradients(x, y, z, a, b):
    """∂s_a/∂(x, y, z) (…, 16, 3) with respect to the physical straight coordinates."""
    x, y, z, a, b = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, y, z, a, b)))
    xi, eta = x / a, y / b
    c = _node_scales(a, b)
    g = np.empty(x.shape + (16, 3))
    g[..., 0] = (_monomials(xi, eta, z, 0) @ _CINV) * c / a[..., None]
    g[..., 1] = (_monomials(xi, eta, z, 1) @ _CINV) * c / b[..., None]
    g[..., 2] = (_monomials(xi, eta, z, 2) @ _CINV) * c
    return g


def element_vectors(nodes_e0, conn):
    """Gather the element node vectors -> (ne, 16, 3), order [r¹, r¹ₓ, r¹ᵧ, r¹_z, r², …]."""
    return gather_node_vectors(nodes_e0, conn)


def node_vector_connectivity(conn):
    """conn_nv (ne, 16) int64: indices of the element node vectors in nodes.reshape(-1, 3)."""
    return _node_vector_connectivity(conn, VECTORS_PER_NODE)


def _element_geometry(sizes, thickness, ne):
    """a, b, t as (ne,) float64 arrays; sizes (ne, 2) or (2,), thickness scalar or (ne,)."""
    sizes = np.broadcast_to(np.asarray(sizes, dtype=np.float64), (ne, 2))
    t = np.broadcast_to(np.asarray(thickness, dtype=np.float64).reshape(-1), (ne,))
    if np.any(sizes <= 0.0) or np.any(t <= 0.0):
        raise ValueError("element sizes and thickness must be positive")
    return sizes[:, 0], sizes[:, 1], t


@functools.lru_cache(maxsize=16)
def _tables(rule):
    """Unit-element tables at the Gauss points of `rule` on [0,1]² × [−½,½] in (ξ, η, ζ).

    ŝ is linear in z, so at z = tζ every quantity splits into a t⁰ and a t¹ part:
    ŝ = s0 + t s1, ∂_ξŝ = x0 + t x1, ∂_ηŝ = y0 + t y1, ∂_zŝ = zz (independent of t).
    Returns (w (nq,), s0, s1, x0, x1, y0, y1, zz (nq, 16)), read-only.
    """
    pts, w = box_rule(rule, (0.0, 0.0, -0.5), (1.0, 1.0, 0.5))
    xi, eta, zeta = pts[:, 0], pts[:, 1], pts[:, 2][:, None]
    zero, one = np.zeros_like(xi), np.ones_like(xi)

    def at(z, d=None):
        return _monomials(xi, eta, z, d) @ _CINV

    s0, zz = at(zero), at(zero, 2)
    x0, y0 = at(zero, 0), at(zero, 1)
    out = (w, s0, zeta * zz, x0, zeta * (at(one, 0) - x0), y0, zeta * (at(one, 1) - y0), zz)
    for arr in out:
        arr.setflags(write=False)
    return out


def _chunks(ne):
    for lo in range(0, ne, _CHUNK):
        yield slice(lo, min(ne, lo + _CHUNK))


@njit(cache=True)
def _setup_kernel(e0, a, b, t, w, x0, x1, y0, y1, zz, want_G, G, wdet):
    """wdet[e, q] = a b t w_q det J0 and, if want_G, G[e, q, α] = J0⁻ᵀ∇ₓs_α from the unit
    tables (s_α = c_α ŝ_α, c = (1, a, b, 1) per node). Returns the number of points with
    det J0 <= 0 (an inverted or degenerate reference, paper §4)."""
    ne, nq, na = e0.shape[0], w.shape[0], e0.shape[1]
    es = np.empty((na, 3))
    J = np.empty((3, 3))
    c = np.ones(na)
    bad = 0
    for el in range(ne):
        ae, be, te = a[el], b[el], t[el]
        for k in range(na // 4):
            c[4 * k + 1] = ae
            c[4 * k + 2] = be
        for al in range(na):
            for i in range(3):
                es[al, i] = c[al] * e0[el, al, i]
        for q in range(nq):
            J[:] = 0.0
            for al in range(na):
                gx = (x0[q, al] + te * x1[q, al]) / ae
                gy = (y0[q, al] + te * y1[q, al]) / be
                gz = zz[q, al]
                for i in range(3):
                    J[i, 0] += es[al, i] * gx
                    J[i, 1] += es[al, i] * gy
                    J[i, 2] += es[al, i] * gz
            c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
            c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
            c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
            det = J[0, 0] * c00 + J[0, 1] * c01 + J[0, 2] * c02
            if not det > 0.0:
                bad += 1
                det = 1.0
            wdet[el, q] = ae * be * te * w[q] * det
            if want_G:
                d = 1.0 / det
                # i{k}{j} = (J0⁻¹)[j, k] = cofactor(k, j) / det, so that G_k = Σ_j i{k}{j} g_j
                i00, i01, i02 = c00 * d, c01 * d, c02 * d
                i10 = (J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]) * d
                i11 = (J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]) * d
                i12 = (J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]) * d
                i20 = (J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]) * d
                i21 = (J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]) * d
                i22 = (J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]) * d
                for al in range(na):
                    gx = c[al] * (x0[q, al] + te * x1[q, al]) / ae
                    gy = c[al] * (y0[q, al] + te * y1[q, al]) / be
                    gz = c[al] * zz[q, al]
                    G[el, q, al, 0] = i00 * gx + i01 * gy + i02 * gz
                    G[el, q, al, 1] = i10 * gx + i11 * gy + i12 * gz
                    G[el, q, al, 2] = i20 * gx + i21 * gy + i22 * gz
    return bad


def _setup(e0_el, sizes, thickness, rule, want_G):
    """Run `_setup_kernel` -> (G or None, wdet, tables); raises on det J0 <= 0."""
    e0_el = np.ascontiguousarray(e0_el, dtype=np.float64)
    ne = e0_el.shape[0]
    a, b, t = (np.ascontiguousarray(v) for v in _element_geometry(sizes, thickness, ne))
    tab = _tables(tuple(int(n) for n in rule))
    nq = tab[0].size
    G = np.empty((ne, nq, SHAPE_COUNT, 3)) if want_G else np.empty((0, 0, 0, 3))
    wdet = np.empty((ne, nq))
    bad = _setup_kernel(e0_el, a, b, t, *(tab[:1] + tab[3:]), want_G, G, wdet)
    if bad:
        raise ValueError(f"reference configuration is inverted or degenerate (det J0 <= 0 at "
                         f"{bad} points)")
    return (G if want_G else None), wdet, tab


def reference_data(e0_el, sizes, thickness, rule=(3, 3, 2)):
    """Per-point reference data of DESIGN §3 -> (G (ne, nq, 16, 3), wdet (ne, nq)).

    G[e, q, a] = J0⁻ᵀ ∇ₓs_a and wdet[e, q] = w_q (incl. the box mapping a b t) · det J0, so that
    J = Σ_a e_a ⊗ G_a = Je J0⁻¹ (§4 of the paper) and ∫_{V0} f dV0 ≈ Σ_q wdet f.
    rule: Gauss points per direction (x, y, z); nq = nx·ny·nz, points with z running fastest.
    """
    G, wdet, _ = _setup(e0_el, sizes, thickness, rule, True)
    return G, wdet


def _density_integrals(e0_el, sizes, thickness, rho, with_mass):
    """∫ρ0 s_a dV0 (ne, 16) and, if with_mass, ∫ρ0 s_a s_b dV0 (ne, 16, 16) at MASS_RULE.

    s = c (s0 + tζ s_z) with s0, s_z = ∂_zŝ functions of (ξ, η) only. With d = ρ w det J0 and
    its thickness moments D_k(ξ, η) = Σ_ζ d ζ^k over the z points of each in-plane point:
    M̄ = c_a c_b Σ_(ξ,η) [D0 s0 s0ᵀ + t D1 (s0 s_zᵀ + s_z s0ᵀ) + t² D2 s_z s_zᵀ],
    three BLAS products over the in-plane points, upper triangle only.
    """
    ne = np.shape(e0_el)[0]
    _, d, tab = _setup(e0_el, sizes, thickness, MASS_RULE, False)
    a, b, t = _element_geometry(sizes, thickness, ne)
    rho = np.broadcast_to(np.asarray(rho, dtype=np.float64).reshape(-1), (ne,))
    nz = MASS_RULE[2]
    zeta = 0.5 * gauss_legendre(nz)[0]
    moments = np.stack([zeta**k for k in range(3)], axis=1)       # (nz, 3)
    s0, sz = tab[1][::nz], tab[7][::nz]             # (n_inplane, 16)
    n_in = s0.shape[0]
    iu, ju = np.triu_indices(SHAPE_COUNT)
    phi0 = s0[:, iu] * s0[:, ju]
    phi1 = s0[:, iu] * sz[:, ju] + sz[:, iu] * s0[:, ju]
    phi2 = sz[:, iu] * sz[:, ju]
    vw = np.empty((ne, SHAPE_COUNT))
    M = np.empty((ne, SHAPE_COUNT, SHAPE_COUNT)) if with_mass else None
    for c in _chunks(ne):                           # element chunks: temporaries stay in cache
        nc = c.stop - c.start
        Dk = ((d[c] * rho[c, None]).reshape(nc * n_in, nz) @ moments).reshape(nc, n_in, 3)
        D0, D1, D2 = Dk[..., 0], Dk[..., 1], Dk[..., 2]          # z runs fastest in the rule
        sc = _node_scales(a[c], b[c])
        tt = t[c, None]
        vw[c] = sc * (D0 @ s0 + tt * (D1 @ sz))
        if with_mass:
            m = D0 @ phi0 + tt * (D1 @ phi1) + tt**2 * (D2 @ phi2)
            m *= sc[:, iu] * sc[:, ju]
            M[c, iu, ju] = m
            M[c, ju, iu] = m
    return vw, M


def mass_bar(e0_el, sizes, thickness, rho):
    """Scalar element mass matrices M̄_ab = ∫ρ0 s_a s_b dV0 (ne, 16, 16), exact; M = M̄ ⊗ I₃.

    rho: scalar or per-element (ne,) reference density.
    """
    return _density_integrals(e0_el, sizes, thickness, rho, True)[1]


def volume_weights(e0_el, sizes, thickness, rho):
    """∫ρ0 s_a dV0 (ne, 16), exact: the gravity force on node vector a is g times this (§3)."""
    return _density_integrals(e0_el, sizes, thickness, rho, False)[0]
