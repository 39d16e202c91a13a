"""Elastic ANCF kernels in 3D (DESIGN §3; Grossi & Shabana 2019, §§4–5).

For an element with `na` shape functions and node vectors e_a (a = 0..na−1), at quadrature
point q with precomputed reference gradients G_a = J0⁻ᵀ∇ₓs_a and weight wdet = w·det J0:

    J = Σ_a e_a ⊗ G_a,   ε = ½(JᵀJ − I),   S = S(J) (law),   Q_a = Σ_q wdet (J S) G_a,

which is eq. 12 with δε = sym(JᵀδJ) and δJ = δe_a ⊗ G_a; Q is Q_s of eq. 11 (M ë = Q_ex − Q_s).
The tangent K = ∂Q/∂e has the material part B_aᵀ D B_b and the geometric part (G_a·S G_b) I₃.

Laws are selected by a kernel code and a float64 parameter array, both from the law table
(`materials.laws.kernel_law`; codes `materials.laws.code(name, form)`, e.g. Hooke = 0 with
params [λ, μ]); every kernel reaches the law through the one dispatch `dispatch.law_point`,
here wrapped pointwise as `pk2_stress`, `energy_density`, `tangent_coefficients` and
`material_tangent` (Voigt D). Tangents: `internal_tangents` (closed form,
`elastic3d_tangents`), `internal_tangents_voigt` (the generic reference path).

Data layout: e_nv (n_vectors, 3) node-vector coordinates; conn_nv (ne, na) int64 indices into
e_nv in element order; G (ne, nq, na, 3); wdet (ne, nq). Element dof index is 3a + i.
Symmetric tensors travel as Voigt 6-tuples (11, 22, 33, 12, 13, 23) of tensor components, the
3×3 matrix J as a row-major 9-tuple, so that pointwise math stays in registers.
All kernels are serial (one MPI rank = one core) and allocate scratch once per call.
"""

import numpy as np
from numba import njit

from ..jit import FASTMATH
from ..materials.laws import HOOKE
from ..materials.invariants import det3, fill_tangent, inverse, right_cauchy_green
from .dispatch import law_point
from .elastic3d_tangents import closed_form_tangents, hooke_tangents, symmetrize_blocks
from .points import check3, gather3, green_lagrange3, jacobian3

__all__ = ["pk2_stress", "energy_density", "material_tangent", "tangent_coefficients",
           "green_lagrange", "internal_forces", "internal_tangents", "internal_tangents_voigt",
           "strain_at_points", "elastic_energy"]

green_lagrange = green_lagrange3
"""ε = ½(JᵀJ − I) (Voigt 6-tuple) from the row-major 9-tuple J."""


# --------------------------------------------------------------------------- the law at a point

@njit(cache=True, inline="always")
def pk2_stress(law, params, J):
    """Second Piola–Kirchhoff stress S(J) (Voigt 6-tuple) of law code `law`."""
    _, S, _ = law_point(law, params, right_cauchy_green(J), det3(J))
    return S


@njit(cache=True, inline="always")
def energy_density(law, params, J):
    """Strain energy per unit reference volume Ψ(J) of law code `law`."""
    W, _, _ = law_point(law, params, right_cauchy_green(J), det3(J))
    return W


@njit(cache=True, inline="always")
def tangent_coefficients(law, params, J):
    """(a₁, …, a₆) with ℂ = ∂S/∂E = a₁ I⊗I + a₂ 𝕀 + a₃ C⁻¹⊗C⁻¹ + a₄ 𝕀_{C⁻¹}
    + a₅ (I⊗C⁻¹ + C⁻¹⊗I) + a₆ (C⊗C⁻¹ + C⁻¹⊗C) at J (`invariants.fill_tangent`)."""
    _, _, a = law_point(law, params, right_cauchy_green(J), det3(J))
    return a


@njit(cache=True, inline="always")
def material_tangent(law, params, J, D):
    """Fill D (6, 6) with ∂{S}/∂{ε}_eng at J (engineering shear strains in {ε}). C⁻¹ is formed
    only when the law's coefficients need it (Hooke stays valid at det J ≤ 0)."""
    C = right_cauchy_green(J)
    dj = det3(J)
    _, _, a = law_point(law, params, C, dj)
    a1, a2, a3, a4, a5, a6 = a
    Ci = C
    if a3 != 0.0 or a4 != 0.0 or a5 != 0.0 or a6 != 0.0:
        Ci = inverse(C, dj * dj)
    fill_tangent(D, C, Ci, a1, a2, a3, a4, a5, a6)

# --------------------------------------------------------------------------- kernels

@njit(cache=True, fastmath=FASTMATH)
def internal_forces(e_nv, conn_nv, G, wdet, law, params, out):
    """Q_int per element (ne, na, 3) into out: Q_a = Σ_q wdet (J S) G_a (eqs. 12, 15)."""
    ne, nq, na = check3(e_nv, conn_nv, G, wdet)
    ee = np.empty((na, 3))
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for a in range(na):
            out[el, a, 0] = 0.0
            out[el, a, 1] = 0.0
            out[el, a, 2] = 0.0
        for q in range(nq):
            J = jacobian3(ee, G, el, q, na)
            s11, s22, s33, s12, s13, s23 = pk2_stress(law, params, J)
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
            w = wdet[el, q]
            # weighted first Piola–Kirchhoff stress P = w J S
            p00 = w * (j00 * s11 + j01 * s12 + j02 * s13)
            p01 = w * (j00 * s12 + j01 * s22 + j02 * s23)
            p02 = w * (j00 * s13 + j01 * s23 + j02 * s33)
            p10 = w * (j10 * s11 + j11 * s12 + j12 * s13)
            p11 = w * (j10 * s12 + j11 * s22 + j12 * s23)
            p12 = w * (j10 * s13 + j11 * s23 + j12 * s33)
            p20 = w * (j20 * s11 + j21 * s12 + j22 * s13)
            p21 = w * (j20 * s12 + j21 * s22 + j22 * s23)
            p22 = w * (j20 * s13 + j21 * s23 + j22 * s33)
            for a in range(na):
                g0 = G[el, q, a, 0]
                g1 = G[el, q, a, 1]
                g2 = G[el, q, a, 2]
                out[el, a, 0] += p00 * g0 + p01 * g1 + p02 * g2
                out[el, a, 1] += p10 * g0 + p11 * g1 + p12 * g2
                out[el, a, 2] += p20 * g0 + p21 * g1 + p22 * g2


@njit(cache=True, fastmath=FASTMATH)
def internal_tangents_voigt(e_nv, conn_nv, G, wdet, law, params, out):
    """Generic tangent (ne, 3na, 3na) into out: K_ab = Σ_q wdet [B_aᵀ D B_b + (G_aᵀ S G_b) I₃].

    B_a (6 × 3) maps δe_a to the engineering strain increment {δε} (rows 11, 22, 33, 2·12,
    2·13, 2·23): with the columns j_k of J, B_a = [G_a1 j_1ᵀ; G_a2 j_2ᵀ; G_a3 j_3ᵀ;
    G_a1 j_2ᵀ + G_a2 j_1ᵀ; G_a1 j_3ᵀ + G_a3 j_1ᵀ; G_a2 j_3ᵀ + G_a3 j_2ᵀ]; D = ∂{S}/∂{ε} from
    `material_tangent`. Works for any law that provides D.
    """
    ne, nq, na = check3(e_nv, conn_nv, G, wdet)
    ee = np.empty((na, 3))
    B = np.empty((na, 6, 3))
    DB = np.empty((na, 6, 3))
    SG = np.empty((na, 3))
    D = np.empty((6, 6))
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        K = out[el]
        for r in range(3 * na):
            for c in range(3 * na):
                K[r, c] = 0.0
        for q in range(nq):
            J = jacobian3(ee, G, el, q, na)
            s11, s22, s33, s12, s13, s23 = pk2_stress(law, params, J)
            material_tangent(law, params, J, D)
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
            w = wdet[el, q]
            for a in range(na):
                g0 = G[el, q, a, 0]
                g1 = G[el, q, a, 1]
                g2 = G[el, q, a, 2]
                # columns of J: j_1 = (j00, j10, j20), j_2 = (j01, j11, j21), j_3 = (j02, j12, j22)
                for i in range(3):
                    c0 = J[3 * i]
                    c1 = J[3 * i + 1]
                    c2 = J[3 * i + 2]
                    B[a, 0, i] = g0 * c0
                    B[a, 1, i] = g1 * c1
                    B[a, 2, i] = g2 * c2
                    B[a, 3, i] = g0 * c1 + g1 * c0
                    B[a, 4, i] = g0 * c2 + g2 * c0
                    B[a, 5, i] = g1 * c2 + g2 * c1
                SG[a, 0] = w * (s11 * g0 + s12 * g1 + s13 * g2)
                SG[a, 1] = w * (s12 * g0 + s22 * g1 + s23 * g2)
                SG[a, 2] = w * (s13 * g0 + s23 * g1 + s33 * g2)
                for r in range(6):
                    for i in range(3):
                        acc = 0.0
                        for k in range(6):
                            acc += D[r, k] * B[a, k, i]
                        DB[a, r, i] = w * acc
            for a in range(na):
                for b in range(a, na):
                    gsg = (G[el, q, a, 0] * SG[b, 0] + G[el, q, a, 1] * SG[b, 1]
                           + G[el, q, a, 2] * SG[b, 2])
                    for i in range(3):
                        for j in range(3):
                            acc = 0.0
                            for k in range(6):
                                acc += B[a, k, i] * DB[b, k, j]
                            K[3 * a + i, 3 * b + j] += acc
                        K[3 * a + i, 3 * b + i] += gsg
        symmetrize_blocks(K, na)


@njit(cache=True)
def internal_tangents(e_nv, conn_nv, G, wdet, law, params, out):
    """K = ∂Q_int/∂e per element (ne, 3na, 3na) into out, dof order 3a + i.

    Hooke uses its own closed-form block kernel, the hyperelastic laws the closed form in the
    tensor basis of `tangent_coefficients` (`closed_form_tangents`); both equal the generic
    reference path `internal_tangents_voigt` to round-off.
    """
    if law == HOOKE:
        hooke_tangents(e_nv, conn_nv, G, wdet, params[0], params[1], out)
    else:
        closed_form_tangents(e_nv, conn_nv, G, wdet, law, params, out)


@njit(cache=True)
def strain_at_points(e_nv, conn_nv, G):
    """Green–Lagrange strain (ne, nq, 6), Voigt (11, 22, 33, 12, 13, 23), tensor components."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    out = np.empty((ne, nq, 6))
    ee = np.empty((na, 3))
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            eps = green_lagrange3(jacobian3(ee, G, el, q, na))
            for k in range(6):
                out[el, q, k] = eps[k]
    return out


@njit(cache=True)
def elastic_energy(e_nv, conn_nv, G, wdet, law, params):
    """Total strain energy U = Σ_el Σ_q wdet Ψ(J) (Q_int = ∂U/∂e for hyperelastic laws)."""
    ne, nq, na = check3(e_nv, conn_nv, G, wdet)
    ee = np.empty((na, 3))
    total = 0.0
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            total += wdet[el, q] * energy_density(law, params, jacobian3(ee, G, el, q, na))
    return total
