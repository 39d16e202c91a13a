"""Small-strain Kelvin–Voigt viscous stress, Grossi & Shabana (2019) eqs. 1, 2, 7; DESIGN §3.

The viscous second Piola–Kirchhoff stress is linear in the Green–Lagrange strain rate:

    ε̇ = ½(J̇ᵀJ + JᵀJ̇),    S_v = D_s{ε̇} = ξ tr(ε̇) I + 2β ε̇                           (eq. 7)

with D_s of eq. 7 acting on tensor components {ε̇11, ε̇22, ε̇33, ε̇12, ε̇13, ε̇23} (normal block
ξ 1⊗1 + 2β I₃, shear block 2β I₃; isotropic). It is objective: a rigid motion J̇ = W J (W skew)
gives ε̇ = sym(JᵀWJ) = 0. Dissipation density S_v:ε̇ = ξ tr(ε̇)² + 2β ε̇:ε̇ ≥ 0 for β ≥ 0,
ξ + 2β/3 ≥ 0.

Coefficients from the dissipation factors γ_v1 (dilatational) and γ_v2 (deviatoric), E, ν,
G = E/(2(1+ν)), K = E/(3(1−2ν)), λ_L = 2Gν/(1−2ν):

    form="paper" (eq. 7 as printed):  ξ = (Eγ_v1 − 2Gγ_v1(1−2ν)) / (3(1−2ν)) = γ_v1 λ_L
    form="decoupled":                 ξ = (Eγ_v1 − 2Gγ_v2(1−2ν)) / (3(1−2ν)) = γ_v1 K − ⅔Gγ_v2
    both:                             β = Gγ_v2

Derivation of the printed form: E − 2G(1−2ν) = 2G(1+ν) − 2G(1−2ν) = 6Gν, so ξ = 2Gνγ_v1/(1−2ν).
The split of S_v into volumetric and deviatoric parts is S_v = (ξ + ⅔β) tr(ε̇) I + 2β dev ε̇: in
the printed form the bulk viscosity is γ_v1 λ_L + ⅔Gγ_v2 (equal to γK, i.e. D_s = γ·E_m, when
γ_v1 = γ_v2 = γ); in the decoupled form it is γ_v1 K, so γ_v1 alone governs dilatation and γ_v2
alone the deviatoric response. Both coincide for γ_v1 = γ_v2 (the paper's §5.2 rod). Default:
"paper" (reproduces the paper as printed; DESIGN §5: paper variants exact, others as options).

Kernel params: [ξ, β] (float64), in the order of Hooke's [λ, μ].
"""

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

from .hooke import lame

__all__ = [
    "kelvin_voigt_params", "damping_coefficients", "damping_matrix",
    "strain_rate", "pk2_stress", "voigt_tangent", "dissipation_density",
    "strain_rate_2d", "pk2_stress_2d",
]

FORMS = ("paper", "decoupled")


def damping_coefficients(young, poisson, gamma_v1, gamma_v2, form="paper"):
    """(ξ, β) of eq. 7 from E, ν and the dissipation factors γ_v1, γ_v2 [s] (module docstring)."""
    lam_l, G = lame(young, poisson)
    gamma_v1 = float(gamma_v1)
    gamma_v2 = float(gamma_v2)
    if not (gamma_v1 >= 0.0 and gamma_v2 >= 0.0):
        raise ValueError(f"dissipation factors must be >= 0, got {gamma_v1}, {gamma_v2}")
    beta = G * gamma_v2
    if form == "paper":
        xi = gamma_v1 * lam_l
    elif form == "decoupled":
        bulk = float(young) / (3.0 * (1.0 - 2.0 * float(poisson)))
        xi = gamma_v1 * bulk - 2.0 * beta / 3.0
    else:
        raise ValueError(f"unknown Kelvin–Voigt coefficient form {form!r}; expected one of {FORMS}")
    return xi, beta


def kelvin_voigt_params(young, poisson, gamma_v1, gamma_v2, form="paper"):
    """Kernel params [ξ, β] (float64) of the small-strain Kelvin–Voigt law (eq. 7)."""
    return np.array(damping_coefficients(young, poisson, gamma_v1, gamma_v2, form),
                    dtype=np.float64)


def damping_matrix(xi, beta):
    """D_s of eq. 7 (6×6, acting on tensor components {ε̇11, ε̇22, ε̇33, ε̇12, ε̇13, ε̇23})."""
    D = np.zeros((6, 6))
    D[:3, :3] = float(xi)
    D[np.arange(6), np.arange(6)] += 2.0 * float(beta)
    return D


# --------------------------------------------------------------------------- pointwise, 3D

@njit(cache=True, inline="always")
def strain_rate(J, Jd):
    """ε̇ = ½(J̇ᵀJ + JᵀJ̇) as a Voigt 6-tuple of tensor components (row-major 9-tuples in)."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = Jd
    return (j00 * a00 + j10 * a10 + j20 * a20,
            j01 * a01 + j11 * a11 + j21 * a21,
            j02 * a02 + j12 * a12 + j22 * a22,
            0.5 * (j00 * a01 + j10 * a11 + j20 * a21 + a00 * j01 + a10 * j11 + a20 * j21),
            0.5 * (j00 * a02 + j10 * a12 + j20 * a22 + a00 * j02 + a10 * j12 + a20 * j22),
            0.5 * (j01 * a02 + j11 * a12 + j21 * a22 + a01 * j02 + a11 * j12 + a21 * j22))


@njit(cache=True, inline="always")
def pk2_stress(epsd, xi, beta):
    """S_v = ξ tr(ε̇) I + 2β ε̇ (eq. 7); epsd and the result are Voigt 6-tuples."""
    e11, e22, e33, e12, e13, e23 = epsd
    xtr = xi * (e11 + e22 + e33)
    b2 = 2.0 * beta
    return (xtr + b2 * e11, xtr + b2 * e22, xtr + b2 * e33, b2 * e12, b2 * e13, b2 * e23)


@njit(cache=True, inline="always")
def dissipation_density(epsd, xi, beta):
    """S_v:ε̇ = ξ tr(ε̇)² + 2β ε̇:ε̇ per unit reference volume."""
    e11, e22, e33, e12, e13, e23 = epsd
    tr = e11 + e22 + e33
    ee = e11 * e11 + e22 * e22 + e33 * e33 + 2.0 * (e12 * e12 + e13 * e13 + e23 * e23)
    return xi * tr * tr + 2.0 * beta * ee


@njit(cache=True)
def voigt_tangent(xi, beta, D):
    """Fill D (6, 6) with ∂{S_v}/∂{ε̇}_eng (engineering shear rates, as `hooke.voigt_tangent`)."""
    for i in range(6):
        for j in range(6):
            D[i, j] = 0.0
    for i in range(3):
        for j in range(3):
            D[i, j] = xi
        D[i, i] = xi + 2.0 * beta
        D[3 + i, 3 + i] = beta


# --------------------------------------------------------------------------- pointwise, 2D

@njit(cache=True, inline="always")
def strain_rate_2d(J, Jd):
    """In-plane ε̇ = ½(J̇ᵀJ + JᵀJ̇), Voigt (11, 22, 12), from row-major 4-tuples."""
    j00, j01, j10, j11 = J
    a00, a01, a10, a11 = Jd
    return (j00 * a00 + j10 * a10, j01 * a01 + j11 * a11,
            0.5 * (j00 * a01 + j10 * a11 + a00 * j01 + a10 * j11))


@njit(cache=True, inline="always")
def pk2_stress_2d(epsd, xi, beta):
    """In-plane S_v = ξ tr(ε̇) I₂ + 2β ε̇, Voigt (11, 22, 12)."""
    e11, e22, e12 = epsd
    xtr = xi * (e11 + e22)
    return (xtr + 2.0 * beta * e11, xtr + 2.0 * beta * e22, 2.0 * beta * e12)
