"""Incompressible Mooney–Rivlin law with a volumetric penalty (Grossi & Shabana 2019, eq. 16;
DESIGN §3).

Two forms, selectable per material (J = det J, C = JᵀJ, I₁ = tr C, I₂ = ½(I₁² − tr C²),
Ī₁ = J^(−2/3) I₁, Ī₂ = J^(−4/3) I₂):

    paper      Ψ = μ10 (I₁ − 3) + μ01 (I₂ − 3) + k/2 (J − 1)²,
               S = 2μ10 I + 2μ01 (I₁ I − C) + k(J − 1) J C⁻¹                          (eq. 16)
    isochoric  Ψ = μ10 (Ī₁ − 3) + μ01 (Ī₂ − 3) + k/2 (J − 1)²,
               S = 2μ10 J^(−2/3) (I − I₁/3 C⁻¹) + 2μ01 J^(−4/3) (I₁ I − C − ⅔ I₂ C⁻¹)
                   + k(J − 1) J C⁻¹

Eq. 16 writes Q_e = [μ10 + μ01 tr C] ∂tr C/∂e − μ01/2 ∂tr C²/∂e + k(J − 1) ∂J/∂e, the gradient
of the `paper` energy. That form is not stress-free at C = I (S = 2(μ10 + 2μ01) I there); the
`isochoric` form is, with small-strain shear modulus 2(μ10 + μ01) and bulk modulus k.
Conventions (Voigt tuples, S = ∂Ψ/∂E, ℂ = ∂S/∂E by its coefficients a₁ … a₆, one function
``point_<form>(params, C, detJ) -> (Ψ, S, a)`` per form, detJ² = det C) as in `neo_hookean`
and `invariants`.
"""

import math

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from .invariants import inverse, second_invariant, volumetric_penalty

__all__ = ["FORMS", "params", "point_paper", "point_isochoric"]

FORMS = ("paper", "isochoric")


def params(mu10, mu01, k):
    """Parameter array [μ10, μ01, k] for the continuum kernels (μ10 + μ01 > 0, μ10, μ01 ≥ 0,
    k > 0), e.g. Table 1: μ10 = 0.8e6, μ01 = 0.2e6, k = 1e9 Pa."""
    mu10 = float(mu10)
    mu01 = float(mu01)
    k = float(k)
    for name, v in (("mu10", mu10), ("mu01", mu01)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"Mooney–Rivlin constant {name} must be non-negative and finite, "
                             f"got {v}")
    if mu10 + mu01 <= 0.0:
        raise ValueError("Mooney–Rivlin constants mu10 + mu01 must be positive")
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"incompressibility constant k must be positive and finite, got {k}")
    return np.array([mu10, mu01, k])


# --------------------------------------------------------------------------- the two forms

@njit(cache=True, inline="always")
def point_paper(params, C, detJ):
    """Eq. 16 as printed, params = [μ10, μ01, k]:

        Ψ = μ10 (I₁ − 3) + μ01 (I₂ − 3) + k/2 (J − 1)²,
        S = 2μ10 I + 2μ01 (I₁ I − C) + k(J − 1) J C⁻¹,
        ℂ = 4μ01 (I⊗I − 𝕀) + kJ(2J − 1) C⁻¹⊗C⁻¹ − 2k(J − 1)J 𝕀_{C⁻¹}.
    """
    mu10 = params[0]
    mu01 = params[1]
    u, g, a3, a4 = volumetric_penalty(detJ, params[2])
    c11, c22, c33, c12, c13, c23 = C
    m = 2.0 * mu01
    i1 = c11 + c22 + c33
    d = 2.0 * mu10 + m * i1
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    return (mu10 * (i1 - 3.0) + mu01 * (second_invariant(C) - 3.0) + u,
            (d - m * c11 + g * i11, d - m * c22 + g * i22, d - m * c33 + g * i33,
             -m * c12 + g * i12, -m * c13 + g * i13, -m * c23 + g * i23),
            (2.0 * m, -2.0 * m, a3, a4, 0.0, 0.0))


@njit(cache=True, inline="always")
def point_isochoric(params, C, detJ):
    """Decoupled form, params = [μ10, μ01, k], with a = J^(−2/3), b = a² (Holzapfel 2000,
    ch. 6):

        Ψ = μ10 (a I₁ − 3) + μ01 (b I₂ − 3) + k/2 (J − 1)²,
        S = 2μ10 a (I − I₁/3 C⁻¹) + 2μ01 b (I₁ I − C − ⅔ I₂ C⁻¹) + k(J − 1) J C⁻¹,
        ℂ = μ10 a [−4/3 (I⊗C⁻¹ + C⁻¹⊗I) + 4I₁/9 C⁻¹⊗C⁻¹ + 4I₁/3 𝕀_{C⁻¹}]
          + 4μ01 b [I⊗I − 𝕀 − ⅔ I₁ (I⊗C⁻¹ + C⁻¹⊗I) + ⅔ (C⊗C⁻¹ + C⁻¹⊗C)
                    + 4I₂/9 C⁻¹⊗C⁻¹ + ⅔ I₂ 𝕀_{C⁻¹}] + ℂ_vol.
    """
    mu10 = params[0]
    mu01 = params[1]
    u, g, a3, a4 = volumetric_penalty(detJ, params[2])
    a = detJ ** (-2.0 / 3.0)
    p = 2.0 * mu10 * a                     # coefficient of I from Ī₁
    q = 2.0 * mu01 * a * a                 # coefficient of (I₁ I − C) from Ī₂
    c11, c22, c33, c12, c13, c23 = C
    i1 = c11 + c22 + c33
    i2 = second_invariant(C)
    d = p + q * i1
    c = g - p * i1 / 3.0 - q * (2.0 / 3.0) * i2
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    m1 = mu10 * a
    m2 = 2.0 * q
    return (mu10 * (a * i1 - 3.0) + mu01 * (a * a * i2 - 3.0) + u,
            (d - q * c11 + c * i11, d - q * c22 + c * i22, d - q * c33 + c * i33,
             -q * c12 + c * i12, -q * c13 + c * i13, -q * c23 + c * i23),
            (m2, -m2,
             a3 + (4.0 / 9.0) * (m1 * i1 + m2 * i2),
             a4 + (4.0 / 3.0) * m1 * i1 + (2.0 / 3.0) * m2 * i2,
             -(4.0 / 3.0) * m1 - (2.0 / 3.0) * m2 * i1,
             (2.0 / 3.0) * m2))
