"""Yeoh law with a volumetric penalty (Yeoh 1993; the third-order reduced polynomial in I₁ of
the incompressible rubbers, DESIGN §3), in the two forms of the other laws of eq. 16:

    paper      Ψ = Σ_{i=1..3} c_i0 (I₁ − 3)^i + k/2 (J − 1)²
    isochoric  Ψ = Σ_{i=1..3} c_i0 (Ī₁ − 3)^i + k/2 (J − 1)²,   Ī₁ = J^(−2/3) I₁

(J = det J, C = JᵀJ, I₁ = tr C). With c20 = c30 = 0 it is the neo-Hookean law with φ = 2 c10;
the small-strain shear modulus is 2 c10, the bulk modulus k (isochoric form). The `paper` form
is not stress-free at C = I (S = 2 c10 I there), the `isochoric` form is. With
W₁ = ∂Ψ/∂I = c10 + 2 c20 (I − 3) + 3 c30 (I − 3)² and W₂ = ∂²Ψ/∂I² = 2 c20 + 6 c30 (I − 3)
(I = I₁ resp. Ī₁), S = 2 ∂Ψ/∂C and ℂ = 4 ∂²Ψ/∂C²:

    paper      S = 2 W₁ I + S_vol,                    ℂ = 4 W₂ I⊗I + ℂ_vol
    isochoric  S = 2 W₁ a (I − I₁/3 C⁻¹) + S_vol,     a = J^(−2/3),
               ℂ = 4 W₂ a² (I − I₁/3 C⁻¹)⊗(I − I₁/3 C⁻¹)
                 + 2 W₁ a [−⅔ (I⊗C⁻¹ + C⁻¹⊗I) + (2I₁/9) C⁻¹⊗C⁻¹ + (2I₁/3) 𝕀_{C⁻¹}] + ℂ_vol

(S_vol, ℂ_vol of the penalty: `invariants.volumetric_penalty`), i.e. the coefficients
a₁ … a₆ of `invariants.fill_tangent` returned by ``point_<form>(params, C, detJ)`` (the law
table entry, `materials.laws`), params = [c10, c20, c30, k].
"""

import math

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from .invariants import inverse, trace, volumetric_penalty

__all__ = ["params", "point_paper", "point_isochoric"]


def params(c10, c20, c30, k):
    """Parameter array [c10, c20, c30, k] (c10 > 0; c20, c30 finite; k > 0)."""
    c = [float(v) for v in (c10, c20, c30, k)]
    if not all(math.isfinite(v) for v in c):
        raise ValueError(f"Yeoh constants must be finite, got {c}")
    if c[0] <= 0.0:
        raise ValueError(f"Yeoh constant c10 must be positive, got {c[0]}")
    if c[3] <= 0.0:
        raise ValueError(f"incompressibility constant k must be positive, got {c[3]}")
    return np.array(c)


@njit(cache=True, inline="always")
def _polynomial(params, x):
    """(Ψ_dev, W₁, W₂) of Σ c_i0 x^i at x = I − 3."""
    c10 = params[0]
    c20 = params[1]
    c30 = params[2]
    return (x * (c10 + x * (c20 + x * c30)), c10 + x * (2.0 * c20 + 3.0 * c30 * x),
            2.0 * c20 + 6.0 * c30 * x)


@njit(cache=True, inline="always")
def point_paper(params, C, detJ):
    """(Ψ, S, (a₁, …, a₆)) of the paper form (plain I₁)."""
    u, g, a3, a4 = volumetric_penalty(detJ, params[3])
    w, w1, w2 = _polynomial(params, trace(C) - 3.0)
    s = 2.0 * w1
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    return (w + u, (s + g * i11, s + g * i22, s + g * i33, g * i12, g * i13, g * i23),
            (4.0 * w2, 0.0, a3, a4, 0.0, 0.0))


@njit(cache=True, inline="always")
def point_isochoric(params, C, detJ):
    """(Ψ, S, (a₁, …, a₆)) of the isochoric form (Ī₁ = J^(−2/3) I₁)."""
    u, g, a3, a4 = volumetric_penalty(detJ, params[3])
    a = detJ ** (-2.0 / 3.0)
    i1 = trace(C)
    w, w1, w2 = _polynomial(params, a * i1 - 3.0)
    pa = 2.0 * w1 * a                        # S = pa (I − I₁/3 C⁻¹) + g C⁻¹
    b = 4.0 * w2 * a * a
    c = g - pa * i1 / 3.0
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    return (w + u, (pa + c * i11, pa + c * i22, pa + c * i33, c * i12, c * i13, c * i23),
            (b, 0.0,
             a3 + (2.0 / 9.0) * pa * i1 + b * i1 * i1 / 9.0,
             a4 + (2.0 / 3.0) * pa * i1,
             -(2.0 / 3.0) * pa - b * i1 / 3.0,
             0.0))
