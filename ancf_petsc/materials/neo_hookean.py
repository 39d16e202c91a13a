"""Incompressible neo-Hookean law with a volumetric penalty (Grossi & Shabana 2019, eq. 16;
DESIGN §3).

Two forms, selectable per material (J = det J, C = JᵀJ, I₁ = tr C, Ī₁ = J^(−2/3) I₁):

    paper      Ψ = φ/2 (I₁ − 3) + k/2 (J − 1)²,   S = φ I + k(J − 1) J C⁻¹          (eq. 16)
    isochoric  Ψ = φ/2 (Ī₁ − 3) + k/2 (J − 1)²,   S = φ J^(−2/3) (I − I₁/3 C⁻¹) + k(J − 1) J C⁻¹

The `paper` form is eq. 16 as printed, with the plain invariant: it is not stress-free at C = I
(S = φ I there) and an unloaded body contracts to J ≈ 1 − φ/k. The `isochoric` form is the
standard decoupled one, stress-free at C = I, with small-strain shear modulus φ and bulk modulus k.
S is the second Piola–Kirchhoff stress, S = ∂Ψ/∂E = 2∂Ψ/∂C; the material tangent
ℂ = ∂S/∂E is given by its coefficients a₁ … a₆ in the basis of `invariants.fill_tangent`.
Each form is one pointwise function ``point_<form>(params, C, detJ) -> (Ψ, S, a)``, the entry
of the law table (`materials.laws`). C and S are Voigt 6-tuples (11, 22, 33, 12, 13, 23) of
tensor components; detJ must satisfy detJ² = det C.
"""

import math

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from .invariants import inverse, trace, volumetric_penalty

__all__ = ["FORMS", "params", "phi_from_mooney_rivlin", "point_paper", "point_isochoric"]

FORMS = ("paper", "isochoric")


def params(phi, k):
    """Parameter array [φ, k] for the continuum kernels (φ > 0 shear constant, k > 0 penalty)."""
    phi = float(phi)
    k = float(k)
    if not (math.isfinite(phi) and phi > 0.0):
        raise ValueError(f"neo-Hookean constant phi must be positive and finite, got {phi}")
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"incompressibility constant k must be positive and finite, got {k}")
    return np.array([phi, k])


def phi_from_mooney_rivlin(mu10, mu01):
    """φ = 2(μ10 + μ01): the neo-Hookean law with the Mooney–Rivlin small-strain shear modulus
    (DESIGN §8, §8.2 pendulum)."""
    return 2.0 * (float(mu10) + float(mu01))


# --------------------------------------------------------------------------- the two forms

@njit(cache=True, inline="always")
def point_paper(params, C, detJ):
    """Eq. 16 as printed, params = [φ, k]:

        Ψ = φ/2 (I₁ − 3) + k/2 (J − 1)²,   S = φ I + k(J − 1) J C⁻¹,
        ℂ = kJ(2J − 1) C⁻¹⊗C⁻¹ − 2k(J − 1)J 𝕀_{C⁻¹}   (φ I is constant).
    """
    phi = params[0]
    u, g, a3, a4 = volumetric_penalty(detJ, params[1])
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    return (0.5 * phi * (trace(C) - 3.0) + u,
            (phi + g * i11, phi + g * i22, phi + g * i33, g * i12, g * i13, g * i23),
            (0.0, 0.0, a3, a4, 0.0, 0.0))


@njit(cache=True, inline="always")
def point_isochoric(params, C, detJ):
    """Decoupled form, params = [φ, k], with Ī₁ = J^(−2/3) I₁:

        Ψ = φ/2 (Ī₁ − 3) + k/2 (J − 1)²,   S = φ J^(−2/3) (I − I₁/3 C⁻¹) + k(J − 1) J C⁻¹,
        ℂ = φ J^(−2/3) [−⅔ (I⊗C⁻¹ + C⁻¹⊗I) + (2I₁/9) C⁻¹⊗C⁻¹ + (2I₁/3) 𝕀_{C⁻¹}] + ℂ_vol.
    """
    u, g, a3, a4 = volumetric_penalty(detJ, params[1])
    pa = params[0] * detJ ** (-2.0 / 3.0)
    i1 = trace(C)
    c = g - pa * i1 / 3.0
    i11, i22, i33, i12, i13, i23 = inverse(C, detJ * detJ)
    return (0.5 * (pa * i1 - 3.0 * params[0]) + u,
            (pa + c * i11, pa + c * i22, pa + c * i33, c * i12, c * i13, c * i23),
            (0.0, 0.0, a3 + (2.0 / 9.0) * pa * i1, a4 + (2.0 / 3.0) * pa * i1,
             -(2.0 / 3.0) * pa, 0.0))
