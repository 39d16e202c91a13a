"""Invariants of C = JᵀJ and the tensor basis of isotropic hyperelastic tangents (DESIGN §3).

Symmetric tensors are Voigt 6-tuples (11, 22, 33, 12, 13, 23) of tensor components, J a
row-major 9-tuple, as in `ancf_petsc.kernels.elastic3d`. With E = ½(C − I), S = ∂Ψ/∂E = 2∂Ψ/∂C
and the material tangent ℂ = ∂S/∂E = 2∂S/∂C. In the engineering-shear Voigt convention of
`hooke.voigt_tangent` (D acts on {δε11, δε22, δε33, 2δε12, 2δε13, 2δε23}) D[r, c] is just the
tensor component ℂ_IJKL with r ↔ (I, J), c ↔ (K, L), since ℂ has minor symmetries.

Every tangent of the isotropic laws here is a combination of six fourth-order tensors,

    ℂ = a₁ I⊗I + a₂ 𝕀 + a₃ C⁻¹⊗C⁻¹ + a₄ 𝕀_{C⁻¹} + a₅ (I⊗C⁻¹ + C⁻¹⊗I) + a₆ (C⊗C⁻¹ + C⁻¹⊗C),

with 𝕀_IJKL = ½(δ_IK δ_JL + δ_IL δ_JK) and (𝕀_A)_IJKL = ½(A_IK A_JL + A_IL A_JK), so that
∂C⁻¹/∂C = −𝕀_{C⁻¹} and ∂J/∂C = ½ J C⁻¹ (Holzapfel, Nonlinear Solid Mechanics, 2000,
ch. 6).
"""

from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

__all__ = ["det3", "right_cauchy_green", "trace", "second_invariant", "inverse",
           "fill_tangent", "volumetric_penalty"]


@njit(cache=True, inline="always")
def det3(J):
    """det J of a row-major 9-tuple."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    return (j00 * (j11 * j22 - j12 * j21) - j01 * (j10 * j22 - j12 * j20)
            + j02 * (j10 * j21 - j11 * j20))


@njit(cache=True, inline="always")
def right_cauchy_green(J):
    """C = JᵀJ as a Voigt 6-tuple from the row-major 9-tuple J."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    return (j00 * j00 + j10 * j10 + j20 * j20,
            j01 * j01 + j11 * j11 + j21 * j21,
            j02 * j02 + j12 * j12 + j22 * j22,
            j00 * j01 + j10 * j11 + j20 * j21,
            j00 * j02 + j10 * j12 + j20 * j22,
            j01 * j02 + j11 * j12 + j21 * j22)


@njit(cache=True, inline="always")
def trace(C):
    """I₁ = tr C."""
    return C[0] + C[1] + C[2]


@njit(cache=True, inline="always")
def second_invariant(C):
    """I₂ = ½((tr C)² − tr C²)."""
    c11, c22, c33, c12, c13, c23 = C
    return c11 * c22 + c11 * c33 + c22 * c33 - c12 * c12 - c13 * c13 - c23 * c23


@njit(cache=True, inline="always")
def inverse(C, detC):
    """C⁻¹ = adj(C)/det C (Voigt); det C is passed, e.g. det(J)² for C = JᵀJ."""
    c11, c22, c33, c12, c13, c23 = C
    r = 1.0 / detC
    return ((c22 * c33 - c23 * c23) * r,
            (c11 * c33 - c13 * c13) * r,
            (c11 * c22 - c12 * c12) * r,
            (c13 * c23 - c12 * c33) * r,
            (c12 * c23 - c13 * c22) * r,
            (c12 * c13 - c11 * c23) * r)


@njit(cache=True, inline="always")
def _entry(a1, a2, a3, a4, a5, a6, dr, dc, sym, xr, xc, cr, cc, odot):
    """One component ℂ_rc of the basis combination: dr, dc are the Voigt components of I,
    sym = 𝕀_rc, xr, xc those of C⁻¹, cr, cc those of C, odot = (𝕀_{C⁻¹})_rc."""
    return (a1 * dr * dc + a2 * sym + a3 * xr * xc + a4 * odot + a5 * (dr * xc + xr * dc)
            + a6 * (cr * xc + xr * cc))


@njit(cache=True)
def fill_tangent(D, C, Ci, a1, a2, a3, a4, a5, a6):
    """D (6, 6) = a₁ I⊗I + a₂ 𝕀 + a₃ C⁻¹⊗C⁻¹ + a₄ 𝕀_{C⁻¹} + a₅ (I⊗C⁻¹ + C⁻¹⊗I)
    + a₆ (C⊗C⁻¹ + C⁻¹⊗C), engineering-shear Voigt convention (module docstring).

    Written out per component, (𝕀_A)_(ij)(kl) = ½(A_ik A_jl + A_il A_jk). Deliberately not
    inlined: one call per point costs nothing next to the Bᵀ D B product, while inlining it
    into every law branch of the generic tangent kernel more than doubles its compile time.
    """
    c11, c22, c33, c12, c13, c23 = C
    i11, i22, i33, i12, i13, i23 = Ci
    D[0, 0] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 1.0, i11, i11, c11, c11, i11 * i11)
    D[0, 1] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 0.0, i11, i22, c11, c22, i12 * i12)
    D[0, 2] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 0.0, i11, i33, c11, c33, i13 * i13)
    D[0, 3] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i11, i12, c11, c12, i11 * i12)
    D[0, 4] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i11, i13, c11, c13, i11 * i13)
    D[0, 5] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i11, i23, c11, c23, i12 * i13)
    D[1, 1] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 1.0, i22, i22, c22, c22, i22 * i22)
    D[1, 2] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 0.0, i22, i33, c22, c33, i23 * i23)
    D[1, 3] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i22, i12, c22, c12, i12 * i22)
    D[1, 4] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i22, i13, c22, c13, i12 * i23)
    D[1, 5] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i22, i23, c22, c23, i22 * i23)
    D[2, 2] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 1.0, 1.0, i33, i33, c33, c33, i33 * i33)
    D[2, 3] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i33, i12, c33, c12, i13 * i23)
    D[2, 4] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i33, i13, c33, c13, i13 * i33)
    D[2, 5] = _entry(a1, a2, a3, a4, a5, a6, 1.0, 0.0, 0.0, i33, i23, c33, c23, i23 * i33)
    D[3, 3] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.5, i12, i12, c12, c12,
                     0.5 * (i11 * i22 + i12 * i12))
    D[3, 4] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.0, i12, i13, c12, c13,
                     0.5 * (i11 * i23 + i13 * i12))
    D[3, 5] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.0, i12, i23, c12, c23,
                     0.5 * (i12 * i23 + i13 * i22))
    D[4, 4] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.5, i13, i13, c13, c13,
                     0.5 * (i11 * i33 + i13 * i13))
    D[4, 5] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.0, i13, i23, c13, c23,
                     0.5 * (i12 * i33 + i13 * i23))
    D[5, 5] = _entry(a1, a2, a3, a4, a5, a6, 0.0, 0.0, 0.5, i23, i23, c23, c23,
                     0.5 * (i22 * i33 + i23 * i23))
    for r in range(1, 6):
        for c in range(r):
            D[r, c] = D[c, r]


@njit(cache=True, inline="always")
def volumetric_penalty(detJ, k):
    """Penalty U = k/2 (J − 1)² of eq. 16 -> (U, γ, a₃, a₄) with S_vol = 2∂U/∂C = γ C⁻¹,
    γ = k(J − 1)J, and ℂ_vol = a₃ C⁻¹⊗C⁻¹ + a₄ 𝕀_{C⁻¹}, a₃ = kJ(2J − 1), a₄ = −2γ."""
    jm1 = detJ - 1.0
    gamma = k * jm1 * detJ
    return 0.5 * k * jm1 * jm1, gamma, k * detJ * (2.0 * detJ - 1.0), -2.0 * gamma
