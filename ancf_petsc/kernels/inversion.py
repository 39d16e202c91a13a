"""Physical states: the smallest det J and the extreme principal stretches over the quadrature
points of an element block.

J = Σ_a e_a ⊗ G_a is the deformation gradient of the ANCF element at a quadrature point
(:mod:`.points`); det J ≤ 0 means the material is turned inside out there (zero or negative
volume), a state no physical load reaches and after which the strain energy of the laws
no longer means anything. The principal stretches λ are the square roots of the eigenvalues
of C = JᵀJ (in-plane C for planar elements); a law is only meaningful inside its stretch
range (``stretch_range`` of the material, `materials.laws`): St. Venant–Kirchhoff softens
to zero stress under compression beyond λ = 1/√3, its limit point in uniaxial compression.

One pass over the points, no allocation besides the element scratch; the eigenvalues are
computed only when the range is bounded. The integrators call it once per accepted step
(:meth:`ancf_petsc.model.Model.inadmissible_element`).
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


@njit(cache=True)
def _extremes3(e_nv, conn_nv, G, ranged):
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
            if ranged:
                lo, hi = principal_squares3(right_cauchy_green(J))
                if lo < smin:
                    smin, at_lo = lo, el
                if hi > smax:
                    smax, at_hi = hi, el
    return dmin, at_d, smin, at_lo, smax, at_hi


@njit(cache=True)
def _extremes2(e_nv, conn_nv, G, ranged):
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
            if ranged:
                lo, hi = principal_squares2(j00, j01, j10, j11)
                if lo < smin:
                    smin, at_lo = lo, el
                if hi > smax:
                    smax, at_hi = hi, el
    return dmin, at_d, smin, at_lo, smax, at_hi


def extremes(e_nv, conn_nv, G, ranged: bool = False):
    """Over the block's quadrature points: ((smallest det J, its element), (smallest
    principal stretch, its element), (largest principal stretch, its element)), local element
    indices; −1 and ±inf for an empty block, and for the stretches unless ``ranged``; a NaN
    det J (non-finite coordinates) returns at once."""
    if G.shape[0] == 0:
        return (np.inf, -1), (np.inf, -1), (-np.inf, -1)
    kernel = _extremes3 if G.shape[3] == 3 else _extremes2
    d, el_d, lo, el_lo, hi, el_hi = kernel(e_nv, conn_nv, G, ranged)
    root = (lambda s: math.sqrt(max(s, 0.0))) if ranged else (lambda s: s)
    return (float(d), int(el_d)), (root(lo), int(el_lo)), (root(hi), int(el_hi))
