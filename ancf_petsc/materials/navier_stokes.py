"""Navier–Stokes viscous stress for ANCF solids (Grossi & Shabana 2019, eqs. 4–9, 13, 14; DESIGN §3).

With the matrix of position vector gradients J (det J > 0), its rate J̇ and H = J⁻¹:

    ε̇ = ½(J̇ᵀJ + JᵀJ̇),   D = J⁻ᵀ ε̇ J⁻¹ = sym L,   L = J̇ J⁻¹   (velocity gradient)
    σ_v = λ tr(D) I + 2μ D          {σ_v} = D_m {D}                                  (eqs. 4, 6, 8)
    S_v = det J · J⁻¹ σ_v J⁻ᵀ = det J [λ (C⁻¹:ε̇) C⁻¹ + 2μ C⁻¹ ε̇ C⁻¹]                (eq. 9)

(the pressure p of eq. 5 is carried by the volumetric penalty of the elastic law). With λ = 0
this is the paper's model, S_v = 2μ det J C⁻¹ ε̇ C⁻¹ (eqs. 13, 14); {D} holds tensor components
D12, D13, D23, and λ + 2μ/3 is the bulk viscosity. λ enters as in the isotropic eq. 4 (see
`damping_matrix` for how this relates to eq. 8 as printed). Any rigid motion J̇ = W J
(W skew) gives L = W, D = 0 and S_v = 0 (§2.4).

Spatial form used by the kernels. The first Piola–Kirchhoff stress is P = J S_v = τ J⁻ᵀ with
the Kirchhoff stress τ = det J σ_v(L), so the force on node vector a is Q_a = ∫ τ f_a dV0 with
the spatial shape gradient f_a = J⁻ᵀ G_a, and L = Σ_b ė_b ⊗ f_b. Derivatives (δJ = δe_b ⊗ G_b,
δJ̇ = δė_b ⊗ G_b):

    δ det J = det J (f_b·δe_b),   δf_a = −f_b (f_a·δe_b),   δL = L_δė − L (δe_b ⊗ f_b),

hence, per point and block (a, b), with c = det J (times the quadrature weight):

    ∂Q_a/∂ė_b = c [λ f_a f_bᵀ + μ (f_a·f_b) I + μ f_b f_aᵀ]                         (symmetric)
    ∂Q_a/∂e_b = c [(σ f_a) f_bᵀ − (σ f_b) f_aᵀ − λ f_a (Lᵀf_b)ᵀ − μ (f_a·f_b) L − μ f_b (Lᵀf_a)ᵀ]

(the second is the material-form "(G_a·S_v G_b) I + ∂S_v/∂J" written spatially; not symmetric).
Dissipation density S_v:ε̇ = τ:D = det J (λ tr(D)² + 2μ D:D) ≥ 0 for μ ≥ 0, λ ≥ −2μ/3.

Planar variant (suffix `_2d`): the same formulas with 2×2 tensors (row-major 4-tuples, Voigt
(11, 22, 12)); see `ancf_petsc.kernels.viscous2d` for the planar assumption.

Symmetric tensors are Voigt 6-tuples (11, 22, 33, 12, 13, 23) of tensor components, 3×3
matrices row-major 9-tuples, as in `ancf_petsc.kernels.elastic3d`.
"""

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

from .hooke import lame

__all__ = [
    "navier_stokes_params", "mu_from_dissipation", "damping_matrix",
    "inverse_and_det", "velocity_gradient", "cauchy_stress", "pk2_stress", "dissipation_density",
    "inverse_and_det_2d", "velocity_gradient_2d", "cauchy_stress_2d", "pk2_stress_2d",
]


# --------------------------------------------------------------------------- parameters

def navier_stokes_params(mu, lam=0.0):
    """Kernel params [λ, μ] (float64) of the Navier–Stokes law; λ = 0 is the paper's eq. 13.

    μ: dynamic viscosity [Pa·s]; λ: second viscosity [Pa·s] of eq. 8 (bulk viscosity λ + 2μ/3).
    """
    mu = float(mu)
    lam = float(lam)
    if not mu >= 0.0:
        raise ValueError(f"dynamic viscosity mu must be >= 0, got {mu}")
    if not lam >= -2.0 * mu / 3.0:
        raise ValueError(f"bulk viscosity lam + 2 mu/3 must be >= 0, got lam={lam}, mu={mu}")
    return np.array([lam, mu], dtype=np.float64)


def mu_from_dissipation(young, poisson, gamma_v2):
    """μ = G γ_v2 (§3.2): dynamic viscosity from the deviatoric dissipation factor γ_v2 [s].

    From the loss factor δ_v2 = G₂/G₁ at frequency ω, γ_v2 = δ_v2/|ω| and the Kelvin–Voigt
    relation μ = G₁ δ/|ω|; μ equals β of eq. 7, so both models agree for small deviatoric rates.
    """
    gamma_v2 = float(gamma_v2)
    if not gamma_v2 >= 0.0:
        raise ValueError(f"dissipation factor gamma_v2 must be >= 0, got {gamma_v2}")
    return lame(young, poisson)[1] * gamma_v2


def damping_matrix(lam, mu):
    """{σ_v} = D_m {D} of the implemented law (6×6, tensor components D11, D22, D33, D12, D13, D23).

    D_m = λ 1⊗1 + diag(2μ·1₃, 2μ·1₃), i.e. σ_v = λ tr(D) I + 2μ D (eq. 4 without p). For λ = 0 it
    is eq. 6, 2μ I₆. Note: eq. 8 as printed, diag((λ+2μ)·1₃, 2μ·1₃), drops the off-diagonal λ of
    the normal block; on tensor components that matrix is isotropic (hence objective) only for
    λ = 0, so the kernels use the isotropic eq. 4 form; both agree for λ = 0, the paper's case.
    """
    lam = float(lam)
    mu = float(mu)
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[np.arange(6), np.arange(6)] += 2.0 * mu
    return D


# --------------------------------------------------------------------------- pointwise, 3D

@njit(cache=True, inline="always")
def inverse_and_det(J):
    """(det J, H = J⁻¹ as a row-major 9-tuple) from the row-major 9-tuple J."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    c00 = j11 * j22 - j12 * j21
    c01 = j12 * j20 - j10 * j22
    c02 = j10 * j21 - j11 * j20
    det = j00 * c00 + j01 * c01 + j02 * c02
    r = 1.0 / det
    return det, (c00 * r, (j02 * j21 - j01 * j22) * r, (j01 * j12 - j02 * j11) * r,
                 c01 * r, (j00 * j22 - j02 * j20) * r, (j02 * j10 - j00 * j12) * r,
                 c02 * r, (j01 * j20 - j00 * j21) * r, (j00 * j11 - j01 * j10) * r)


@njit(cache=True, inline="always")
def velocity_gradient(Jd, H):
    """L = J̇ J⁻¹ (row-major 9-tuple) from J̇ and H = J⁻¹."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = Jd
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = H
    return (a00 * h00 + a01 * h10 + a02 * h20, a00 * h01 + a01 * h11 + a02 * h21,
            a00 * h02 + a01 * h12 + a02 * h22,
            a10 * h00 + a11 * h10 + a12 * h20, a10 * h01 + a11 * h11 + a12 * h21,
            a10 * h02 + a11 * h12 + a12 * h22,
            a20 * h00 + a21 * h10 + a22 * h20, a20 * h01 + a21 * h11 + a22 * h21,
            a20 * h02 + a21 * h12 + a22 * h22)


@njit(cache=True, inline="always")
def cauchy_stress(L, lam, mu):
    """σ_v = λ tr(D) I + 2μ D, D = sym L (eqs. 4, 8), as a Voigt 6-tuple."""
    l00, l01, l02, l10, l11, l12, l20, l21, l22 = L
    ltr = lam * (l00 + l11 + l22)
    m2 = 2.0 * mu
    return (ltr + m2 * l00, ltr + m2 * l11, ltr + m2 * l22,
            mu * (l01 + l10), mu * (l02 + l20), mu * (l12 + l21))


@njit(cache=True, inline="always")
def pk2_stress(J, Jd, lam, mu):
    """S_v = det J · J⁻¹ σ_v J⁻ᵀ (eq. 9; eq. 13 for λ = 0) as a Voigt 6-tuple."""
    det, H = inverse_and_det(J)
    s11, s22, s33, s12, s13, s23 = cauchy_stress(velocity_gradient(Jd, H), lam, mu)
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = H
    # T = σ Hᵀ (rows of H are the columns of Hᵀ), then S = det J · H T
    t00 = s11 * h00 + s12 * h01 + s13 * h02
    t01 = s11 * h10 + s12 * h11 + s13 * h12
    t02 = s11 * h20 + s12 * h21 + s13 * h22
    t10 = s12 * h00 + s22 * h01 + s23 * h02
    t11 = s12 * h10 + s22 * h11 + s23 * h12
    t12 = s12 * h20 + s22 * h21 + s23 * h22
    t20 = s13 * h00 + s23 * h01 + s33 * h02
    t21 = s13 * h10 + s23 * h11 + s33 * h12
    t22 = s13 * h20 + s23 * h21 + s33 * h22
    return (det * (h00 * t00 + h01 * t10 + h02 * t20), det * (h10 * t01 + h11 * t11 + h12 * t21),
            det * (h20 * t02 + h21 * t12 + h22 * t22), det * (h00 * t01 + h01 * t11 + h02 * t21),
            det * (h00 * t02 + h01 * t12 + h02 * t22), det * (h10 * t02 + h11 * t12 + h12 * t22))


@njit(cache=True, inline="always")
def dissipation_density(det, L, lam, mu):
    """τ:D = det J (λ tr(D)² + 2μ D:D), the dissipated power per unit reference volume."""
    l00, l01, l02, l10, l11, l12, l20, l21, l22 = L
    tr = l00 + l11 + l22
    d01 = 0.5 * (l01 + l10)
    d02 = 0.5 * (l02 + l20)
    d12 = 0.5 * (l12 + l21)
    dd = l00 * l00 + l11 * l11 + l22 * l22 + 2.0 * (d01 * d01 + d02 * d02 + d12 * d12)
    return det * (lam * tr * tr + 2.0 * mu * dd)


# --------------------------------------------------------------------------- pointwise, 2D

@njit(cache=True, inline="always")
def inverse_and_det_2d(J):
    """(det J, J⁻¹ as a row-major 4-tuple) from the row-major 4-tuple J."""
    j00, j01, j10, j11 = J
    det = j00 * j11 - j01 * j10
    r = 1.0 / det
    return det, (j11 * r, -j01 * r, -j10 * r, j00 * r)


@njit(cache=True, inline="always")
def velocity_gradient_2d(Jd, H):
    """L = J̇ J⁻¹ (row-major 4-tuple)."""
    a00, a01, a10, a11 = Jd
    h00, h01, h10, h11 = H
    return (a00 * h00 + a01 * h10, a00 * h01 + a01 * h11,
            a10 * h00 + a11 * h10, a10 * h01 + a11 * h11)


@njit(cache=True, inline="always")
def cauchy_stress_2d(L, lam, mu):
    """In-plane σ_v = λ tr(D) I₂ + 2μ D (Voigt 11, 22, 12)."""
    l00, l01, l10, l11 = L
    ltr = lam * (l00 + l11)
    return (ltr + 2.0 * mu * l00, ltr + 2.0 * mu * l11, mu * (l01 + l10))


@njit(cache=True, inline="always")
def pk2_stress_2d(J, Jd, lam, mu):
    """In-plane S_v = det J · J⁻¹ σ_v J⁻ᵀ (2×2 eq. 9), Voigt (11, 22, 12)."""
    det, H = inverse_and_det_2d(J)
    s11, s22, s12 = cauchy_stress_2d(velocity_gradient_2d(Jd, H), lam, mu)
    h00, h01, h10, h11 = H
    t00 = s11 * h00 + s12 * h01
    t01 = s11 * h10 + s12 * h11
    t10 = s12 * h00 + s22 * h01
    t11 = s12 * h10 + s22 * h11
    return (det * (h00 * t00 + h01 * t10), det * (h10 * t01 + h11 * t11),
            det * (h00 * t01 + h01 * t11))
