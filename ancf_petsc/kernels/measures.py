"""Element measures for output (ParaView fields, :mod:`ancf_petsc.io.fields`): per element the
volume-weighted means over its quadrature points of

    det J           J = Σ_a e_a ⊗ G_a = ∂r/∂X (paper §4, Fig. 14): the mean is V/V₀, the
                    element's current over its reference volume (1 under any rigid motion);
    ‖ε‖             the Frobenius norm √(ε:ε) of the Green–Lagrange strain ε = ½(JᵀJ − I)
                    (0 under any rigid motion; √3 |λ² − 1|/2 under a uniform stretch λ in 3D).

Both are mean values Σ_q wdet f / Σ_q wdet with the element's quadrature weights wdet =
w·det J0 (the same G and wdet as the elastic kernels, DESIGN §3), so they are independent of
the rule's point order and exact for the fields of a homogeneous deformation.
out (ne, 2) receives (mean det J, mean ‖ε‖).
"""

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from .points import gather2, gather3, green_lagrange2, green_lagrange3, jacobian2, jacobian3

__all__ = ["element_measures3", "element_measures2", "MEASURES"]


@njit(cache=True)
def element_measures3(e_nv, conn_nv, G, wdet, out):
    """(mean det J, mean ‖ε‖) per element of a 3D block (module docstring)."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 3))
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        vol = dets = norms = 0.0
        for q in range(nq):
            J = jacobian3(ee, G, el, q, na)
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
            det = (j00 * (j11 * j22 - j12 * j21) - j01 * (j10 * j22 - j12 * j20)
                   + j02 * (j10 * j21 - j11 * j20))
            e11, e22, e33, e12, e13, e23 = green_lagrange3(J)
            w = wdet[el, q]
            vol += w
            dets += w * det
            norms += w * np.sqrt(e11 * e11 + e22 * e22 + e33 * e33
                                 + 2.0 * (e12 * e12 + e13 * e13 + e23 * e23))
        out[el, 0] = dets / vol
        out[el, 1] = norms / vol


@njit(cache=True)
def element_measures2(e_nv, conn_nv, G, wdet, out):
    """(mean det J, mean ‖ε‖) per element of a planar block (module docstring)."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    ee = np.empty((na, 2))
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        vol = dets = norms = 0.0
        for q in range(nq):
            J = jacobian2(ee, G, el, q, na)
            e11, e22, e12 = green_lagrange2(J)
            w = wdet[el, q]
            vol += w
            dets += w * (J[0] * J[3] - J[1] * J[2])
            norms += w * np.sqrt(e11 * e11 + e22 * e22 + 2.0 * e12 * e12)
        out[el, 0] = dets / vol
        out[el, 1] = norms / vol


MEASURES = {2: element_measures2, 3: element_measures3}
"""The element-measure kernel per spatial dimension."""
