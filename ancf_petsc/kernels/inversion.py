"""Element inversion: the smallest det J over the quadrature points of an element block.

J = Σ_a e_a ⊗ G_a is the deformation gradient of the ANCF element at a quadrature point
(:mod:`.points`); det J ≤ 0 means the material is turned inside out there (zero or negative
volume), a state no physical load reaches and after which the strain energy of the laws
no longer means anything. One pass over the points, no allocation besides the element
scratch; the integrators call it once per step (:meth:`ancf_petsc.model.Model.inverted_element`).
"""

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from ..materials.invariants import det3
from .points import gather2, gather3, jacobian2, jacobian3

__all__ = ["min_det"]


@njit(cache=True)
def _min_det3(e_nv, conn_nv, G):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 3))
    best, where = np.inf, -1
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            d = det3(jacobian3(ee, G, el, q, na))
            if not d >= best:              # NaN counts as inverted (the smallest)
                best, where = d, el
                if not d == d:
                    return best, where
    return best, where


@njit(cache=True)
def _min_det2(e_nv, conn_nv, G):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 2))
    best, where = np.inf, -1
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            j00, j01, j10, j11 = jacobian2(ee, G, el, q, na)
            d = j00 * j11 - j01 * j10
            if not d >= best:
                best, where = d, el
                if not d == d:
                    return best, where
    return best, where


def min_det(e_nv, conn_nv, G):
    """(smallest det J, its element's local index) over the block (inf, −1 if empty; NaN
    if a coordinate is not finite)."""
    if G.shape[0] == 0:
        return np.inf, -1
    kernel = _min_det3 if G.shape[3] == 3 else _min_det2
    d, el = kernel(e_nv, conn_nv, G)
    return float(d), int(el)
