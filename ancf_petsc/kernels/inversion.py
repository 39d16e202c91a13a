"""Physical states: the smallest det J and the extreme principal stretches over the quadrature
points of an element block.

J = Σ_a e_a ⊗ G_a is the deformation gradient of the ANCF element at a quadrature point
(:mod:`.points`); det J ≤ 0 means the material is turned inside out there (zero or negative
volume), a state no physical load reaches and after which the strain energy of the laws
no longer means anything. The principal stretches λ are the square roots of the eigenvalues
of C = JᵀJ (in-plane C for planar elements); a law is only meaningful inside its stretch
range (``stretch_range`` of the material, `materials.laws`): St. Venant–Kirchhoff softens
to zero stress under compression beyond λ = 1/√3, its limit point in uniaxial compression.

One pass over the points, no allocation besides the element scratch. The eigenvalues are
computed only where Gershgorin's discs of C do not already place them inside the range (a
few additions per point: in the small strains of most runs no eigenvalue is computed), so
the stretches reported are exact for every point that can be out of range. The integrators
call it once per accepted step (:meth:`ancf_petsc.model.Model.inadmissible_element`).
"""

import math

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from ..materials.invariants import det3, right_cauchy_green
from .points import gather2, gather3, jacobian2, jacobian3

__all__ = ["extremes", "principal_squares3", "principal_squares2"]


@njit(cache=True, inline="always")
def principal_squares3(C):
    """(smallest, largest) eigenvalue of the symmetric C (Voigt 6-tuple), the squared
    principal stretches (closed form of the cubic: trigonometric solution)."""
    c11, c22, c33, c12, c13, c23 = C
    q = (c11 + c22 + c33) / 3.0
    p1 = c12 * c12 + c13 * c13 + c23 * c23
    d1, d2, d3 = c11 - q, c22 - q, c33 - q
    p2 = d1 * d1 + d2 * d2 + d3 * d3 + 2.0 * p1
    if p2 <= 1e-30 * q * q:                      # C = q I (to round-off)
        return q, q
    p = math.sqrt(p2 / 6.0)
    b11, b22, b33, b12, b13, b23 = d1 / p, d2 / p, d3 / p, c12 / p, c13 / p, c23 / p
    r = 0.5 * (b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13)
               + b13 * (b12 * b23 - b22 * b13))
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0), q + 2.0 * p * math.cos(phi)


@njit(cache=True, inline="always")
def principal_squares2(j00, j01, j10, j11):
    """(smallest, largest) eigenvalue of the in-plane C = JᵀJ of the 2 × 2 J."""
    a = j00 * j00 + j10 * j10
    b = j01 * j01 + j11 * j11
    c = j00 * j01 + j10 * j11
    m, h = 0.5 * (a + b), 0.5 * (a - b)
    s = math.sqrt(h * h + c * c)
    return m - s, m + s


@njit(cache=True, inline="always")
def _discs3(C):
    """Gershgorin's bounds (lower, upper) on the eigenvalues of the symmetric C (Voigt)."""
    c11, c22, c33, c12, c13, c23 = C
    a12, a13, a23 = abs(c12), abs(c13), abs(c23)
    r1, r2, r3 = a12 + a13, a12 + a23, a13 + a23
    return (min(c11 - r1, min(c22 - r2, c33 - r3)), max(c11 + r1, max(c22 + r2, c33 + r3)))


@njit(cache=True)
def _extremes3(e_nv, conn_nv, G, lo2, hi2):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 3))
    dmin, at_d = np.inf, -1
    smin, at_lo, smax, at_hi = np.inf, -1, -np.inf, -1
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            J = jacobian3(ee, G, el, q, na)
            d = det3(J)
            if not d >= dmin:              # NaN counts as inverted (the smallest)
                dmin, at_d = d, el
                if not d == d:
                    return dmin, at_d, smin, at_lo, smax, at_hi
            C = right_cauchy_green(J)
            glo, ghi = _discs3(C)
            if glo < lo2 or ghi > hi2:       # possibly out of range: the exact eigenvalues
                lo, hi = principal_squares3(C)
                if lo < smin:
                    smin, at_lo = lo, el
                if hi > smax:
                    smax, at_hi = hi, el
    return dmin, at_d, smin, at_lo, smax, at_hi


@njit(cache=True)
def _extremes2(e_nv, conn_nv, G, lo2, hi2):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 2))
    dmin, at_d = np.inf, -1
    smin, at_lo, smax, at_hi = np.inf, -1, -np.inf, -1
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            j00, j01, j10, j11 = jacobian2(ee, G, el, q, na)
            d = j00 * j11 - j01 * j10
            if not d >= dmin:
                dmin, at_d = d, el
                if not d == d:
                    return dmin, at_d, smin, at_lo, smax, at_hi
            a = j00 * j00 + j10 * j10
            b = j01 * j01 + j11 * j11
            c = abs(j00 * j01 + j10 * j11)
            if min(a, b) - c < lo2 or max(a, b) + c > hi2:   # Gershgorin's discs
                lo, hi = principal_squares2(j00, j01, j10, j11)
                if lo < smin:
                    smin, at_lo = lo, el
                if hi > smax:
                    smax, at_hi = hi, el
    return dmin, at_d, smin, at_lo, smax, at_hi


def extremes(e_nv, conn_nv, G, stretch_range=(0.0, np.inf)):
    """Over the block's quadrature points: ((smallest det J, its element), (smallest
    principal stretch, its element), (largest, its element)), local element indices. The
    stretches are taken over the points that can lie outside ``stretch_range`` (Gershgorin's
    screen, module docstring; ±inf and −1 where none can): exact wherever one does. −1 and
    ±inf for an empty block; a NaN det J (non-finite coordinates) returns at once."""
    if G.shape[0] == 0:
        return (np.inf, -1), (np.inf, -1), (-np.inf, -1)
    lo, hi = float(stretch_range[0]), float(stretch_range[1])
    kernel = _extremes3 if G.shape[3] == 3 else _extremes2
    d, el_d, s_lo, el_lo, s_hi, el_hi = kernel(e_nv, conn_nv, G, lo * lo, hi * hi)
    root = (lambda s: s if math.isinf(s) else math.sqrt(max(s, 0.0)))
    return (float(d), int(el_d)), (root(s_lo), int(el_lo)), (root(s_hi), int(el_hi))
