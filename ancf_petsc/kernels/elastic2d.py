"""Elastic ANCF kernels in 2D (DESIGN §3; Grossi & Shabana 2019, §§4–5, 8.4).

The planar counterpart of `elastic3d`: node vectors e_a ∈ R², J = Σ_a e_a ⊗ G_a is 2×2,
element dof 2a + i. At quadrature point q (G_a = J0⁻ᵀ∇ₓs_a, wdet = w·width·det J0):

    ε = ½(JᵀJ − I),   S = S(J) (law),   Q_a = Σ_q wdet (J S) G_a                    (eq. 12)

and the tangent, written with the first elasticity tensor 𝔸 = ∂P/∂J of P = J S,

    K_ab,ij = Σ_q wdet G_aK 𝔸_iKjL G_bL,   𝔸_iKjL = δ_ij S_KL + J_iM J_jN ℂ_MKNL,

material + geometric part in one 4×4 matrix per point (row index 2i + K, column 2j + L).

Laws. The laws of the table (`materials.laws`, same kernel codes and parameters as in 3D)
are evaluated on the plane-strain embedding diag(J, 1) — J33 = 1, no out-of-plane shear — so
that C = diag(C₂, 1), det J = det J₂; S11, S22, S12 and the in-plane 3×3 block (11, 22, 12) of
the 6×6 D are kept. This is exact for plane strain: E33 = E13 = E23 = 0 are fixed, so the
dropped components S33 (≠ 0 in general: the reaction of the constraint) do no work and the
in-plane block of ℂ is the exact derivative of the kept S. `paper` forms are not stress-free at
C = I (S = φ I, resp. 2(μ10 + 2μ01) I, in plane as in 3D); `isochoric` ones are.

Plane stress (S33 = 0) is offered for Hooke only, as a parameter condensation (exact at finite
strain for St. Venant–Kirchhoff): params [λ̄, μ] with λ̄ = 2λμ/(λ + 2μ) (`materials.plane`,
`materials.laws.kernel_law(mat, plane)`). The paper's planar examples (§§8.4, 8.5) are beams
whose lateral faces are traction-free, so S33 = 0 is the physical assumption and the default of
beam2d; it reproduces the uniaxial modulus E in extension exactly (plane strain gives
E/(1 − ν²)), and with the linear cross-section field of the beam2d element (ε22 constant
through the height) its Poisson locking in bending is the milder one: bending stiffness
≈ E/(1 − ν²) (+10 % at ν = 0.3) against (λ + 2μ) = E(1 − ν)/((1 + ν)(1 − 2ν)) (+35 %) for
plane strain. With ν = 0 both coincide. Plane stress for the hyperelastic laws would need a
local Newton solve for C33 at every point and the condensed tangent D₂ − D₂₃ D₃₃⁻¹ D₃₂; it is
not provided.

Tangents: Hooke has a closed-form 𝔸 in `internal_tangents`; every other law takes the Voigt
path (`internal_tangents_voigt`, 𝔸 from D = ∂{S}/∂{ε}).

Data layout: e_nv (n_vectors, 2); conn_nv (ne, na) int64; G (ne, nq, na, 2); wdet (ne, nq).
Symmetric tensors travel as Voigt 3-tuples (11, 22, 12) of tensor components, J as the row-major
4-tuple (j00, j01, j10, j11). Serial kernels; scratch is allocated once per call.
"""

import numpy as np
from numba import njit

from ..jit import FASTMATH, LANES
from ..materials.invariants import fill_tangent, inverse
from ..materials.laws import HOOKE
from .dispatch import law_point
from .points import check2, gather2, green_lagrange2, jacobian2, plane_strain_cauchy_green

__all__ = ["pk2_stress", "energy_density", "material_tangent", "green_lagrange",
           "plane_strain_cauchy_green", "internal_forces", "internal_tangents",
           "internal_tangents_voigt", "strain_at_points", "elastic_energy"]

green_lagrange = green_lagrange2
"""ε = ½(JᵀJ − I) (Voigt 3-tuple 11, 22, 12) from the row-major 4-tuple J."""


# --------------------------------------------------------------------------- the law at a point

@njit(cache=True, inline="always")
def pk2_stress(law, params, J):
    """Second Piola–Kirchhoff stress S(J) (Voigt 3-tuple 11, 22, 12) of law code `law`."""
    C, dj = plane_strain_cauchy_green(J)
    _, S, _ = law_point(law, params, C, dj)
    return (S[0], S[1], S[3])           # in-plane S11, S22, S12 (S33: constraint reaction)


@njit(cache=True, inline="always")
def energy_density(law, params, J):
    """Strain energy per unit reference volume Ψ(J) of law code `law`."""
    C, dj = plane_strain_cauchy_green(J)
    W, _, _ = law_point(law, params, C, dj)
    return W


@njit(cache=True)
def _tangent6(law, params, J, D6):
    """Fill D6 (6, 6) with the 3D tangent of the law at the embedding diag(J, 1).

    Not inlined (as `invariants.fill_tangent`, which dominates it): inlined into both tangent
    entry points the law branches cost ≈ 25 % more compile time for no measurable gain.
    """
    C, dj = plane_strain_cauchy_green(J)
    _, _, a = law_point(law, params, C, dj)
    a1, a2, a3, a4, a5, a6 = a
    Ci = C
    if a3 != 0.0 or a4 != 0.0 or a5 != 0.0 or a6 != 0.0:
        Ci = inverse(C, dj * dj)
    fill_tangent(D6, C, Ci, a1, a2, a3, a4, a5, a6)


@njit(cache=True, inline="always")
def material_tangent(law, params, J, D):
    """Fill D[:3, :3] with ∂{S}/∂{ε}_eng at J (order 11, 22, 12; engineering shear 2ε12).

    D is (3, 3), or (6, 6) as scratch: the 3D 6×6 tangent is evaluated and its in-plane block
    (11, 22, 12) = rows/columns (0, 1, 3) compacted into D[:3, :3]; a (3, 3) D costs a
    temporary 6×6 per call. Entries outside D[:3, :3] are unspecified.
    """
    D6 = D if D.shape[0] >= 6 and D.shape[1] >= 6 else np.empty((6, 6))
    _tangent6(law, params, J, D6)                    # raises on an unknown law code
    d00, d01, d03 = D6[0, 0], D6[0, 1], D6[0, 3]    # read first: D may alias D6
    d11, d13, d33 = D6[1, 1], D6[1, 3], D6[3, 3]
    D[0, 0] = d00
    D[0, 1] = d01
    D[0, 2] = d03
    D[1, 0] = d01
    D[1, 1] = d11
    D[1, 2] = d13
    D[2, 0] = d03
    D[2, 1] = d13
    D[2, 2] = d33


# --------------------------------------------------------------------------- tangent helpers

@njit(cache=True, inline="always")
def _hooke_A(J, S, lam, mu, A):
    """𝔸_iKjL = δ_ij S_KL + λ J_iK J_jL + μ (δ_KL (JJᵀ)_ij + J_iL J_jK) into A (4, 4)."""
    s11, s22, s12 = S
    for i in range(2):
        for k in range(2):
            jik = J[2 * i + k]
            for j in range(2):
                bij = mu * (J[2 * i] * J[2 * j] + J[2 * i + 1] * J[2 * j + 1])
                for l in range(2):
                    v = lam * jik * J[2 * j + l] + mu * J[2 * i + l] * J[2 * j + k]
                    if k == l:
                        v += bij
                    if i == j:
                        v += s11 if k + l == 0 else (s22 if k + l == 2 else s12)
                    A[2 * i + k, 2 * j + l] = v


# Voigt index of the symmetric pair (M, N) in 2D: 00 -> 0, 11 -> 1, 01/10 -> 2.
@njit(cache=True, inline="always")
def _voigt(m, n):
    return m if m == n else 2


@njit(cache=True, inline="always")
def _voigt_A(J, S, D, A):
    """𝔸_iKjL = δ_ij S_KL + J_iM J_jN ℂ_MKNL with ℂ_MKNL = D[v(MK), v(NL)] into A (4, 4)."""
    s11, s22, s12 = S
    for i in range(2):
        for k in range(2):
            for j in range(2):
                for l in range(2):
                    v = 0.0
                    for m in range(2):
                        for n in range(2):
                            v += J[2 * i + m] * J[2 * j + n] * D[_voigt(m, k), _voigt(n, l)]
                    if i == j:
                        v += s11 if k + l == 0 else (s22 if k + l == 2 else s12)
                    A[2 * i + k, 2 * j + l] = v


@njit(cache=True, inline="always")
def _tabulate(G, el, q, na, w, A, Gt, T):
    """Point-major tables: Gt[a, L, q] = G_aL and T[a, 4i + 2j + L, q] = w Σ_K G_aK 𝔸_iKjL."""
    for a in range(na):
        g0 = G[el, q, a, 0]
        g1 = G[el, q, a, 1]
        Gt[a, 0, q] = g0
        Gt[a, 1, q] = g1
        for i in range(2):
            for c in range(4):           # c = 2j + L
                T[a, 4 * i + c, q] = w * (g0 * A[2 * i, c] + g1 * A[2 * i + 1, c])


@njit(cache=True, inline="always")
def _reduce_blocks(Gt, T, na, nqp, K):
    """K_ab,ij = Σ_q Σ_L T[a, 4i + 2j + L, q] Gt[b, L, q] for b ≥ a (SIMD over q); K_ba = K_abᵀ."""
    for a in range(na):
        for b in range(a, na):
            k00 = k01 = k10 = k11 = 0.0
            for q in range(nqp):
                g0 = Gt[b, 0, q]
                g1 = Gt[b, 1, q]
                k00 += T[a, 0, q] * g0 + T[a, 1, q] * g1
                k01 += T[a, 2, q] * g0 + T[a, 3, q] * g1
                k10 += T[a, 4, q] * g0 + T[a, 5, q] * g1
                k11 += T[a, 6, q] * g0 + T[a, 7, q] * g1
            r = 2 * a
            c = 2 * b
            K[r, c] = k00
            K[r, c + 1] = k01
            K[r + 1, c] = k10
            K[r + 1, c + 1] = k11
            if b > a:
                K[c, r] = k00
                K[c + 1, r] = k01
                K[c, r + 1] = k10
                K[c + 1, r + 1] = k11


# --------------------------------------------------------------------------- kernels

@njit(cache=True, fastmath=FASTMATH)
def internal_forces(e_nv, conn_nv, G, wdet, law, params, out):
    """Q_int per element (ne, na, 2) into out: Q_a = Σ_q wdet (J S) G_a (eqs. 12, 15)."""
    ne, nq, na = check2(e_nv, conn_nv, G, wdet)
    ee = np.empty((na, 2))
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for a in range(na):
            out[el, a, 0] = 0.0
            out[el, a, 1] = 0.0
        for q in range(nq):
            J = jacobian2(ee, G, el, q, na)
            s11, s22, s12 = pk2_stress(law, params, J)
            j00, j01, j10, j11 = J
            w = wdet[el, q]
            p00 = w * (j00 * s11 + j01 * s12)      # weighted first Piola–Kirchhoff P = w J S
            p01 = w * (j00 * s12 + j01 * s22)
            p10 = w * (j10 * s11 + j11 * s12)
            p11 = w * (j10 * s12 + j11 * s22)
            for a in range(na):
                g0 = G[el, q, a, 0]
                g1 = G[el, q, a, 1]
                out[el, a, 0] += p00 * g0 + p01 * g1
                out[el, a, 1] += p10 * g0 + p11 * g1


@njit(cache=True, fastmath=FASTMATH)
def _tangents(e_nv, conn_nv, G, wdet, law, params, closed_form, out):
    """Shared tangent driver: per point 𝔸 (closed-form Hooke or from the Voigt D), then the
    block reduction K_ab = Σ_q wdet G_aᵀ 𝔸 G_b (DESIGN §3: material + geometric stiffness)."""
    ne, nq, na = check2(e_nv, conn_nv, G, wdet)
    nqp = ((nq + LANES - 1) // LANES) * LANES
    ee = np.empty((na, 2))
    A = np.empty((4, 4))
    D = np.empty((6, 6))              # 6×6: scratch of the 3D hyperelastic tangents (in place)
    Gt = np.zeros((na, 2, nqp))       # padding columns stay zero: they add nothing
    T = np.zeros((na, 8, nqp))
    lam = mu = 0.0
    if closed_form:
        lam = params[0]             # λ, or λ̄ in plane stress (`materials.plane`)
        mu = params[1]
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            J = jacobian2(ee, G, el, q, na)
            S = pk2_stress(law, params, J)
            if closed_form:
                _hooke_A(J, S, lam, mu, A)
            else:
                material_tangent(law, params, J, D)
                _voigt_A(J, S, D, A)
            _tabulate(G, el, q, na, wdet[el, q], A, Gt, T)
        _reduce_blocks(Gt, T, na, nqp, out[el])


@njit(cache=True)
def internal_tangents_voigt(e_nv, conn_nv, G, wdet, law, params, out):
    """Generic tangent (ne, 2na, 2na) into out, for any law providing D = ∂{S}/∂{ε}_eng:
    𝔸 = δ S + J J ℂ with ℂ_MKNL = D[v(MK), v(NL)] (equivalent to B_aᵀ D B_b + (G_aᵀ S G_b) I₂)."""
    _tangents(e_nv, conn_nv, G, wdet, law, params, False, out)


@njit(cache=True)
def internal_tangents(e_nv, conn_nv, G, wdet, law, params, out):
    """K = ∂Q_int/∂e per element (ne, 2na, 2na) into out, dof order 2a + i.

    Hooke (plane stress or strain) uses the closed-form 𝔸; other laws the generic Voigt path.
    """
    _tangents(e_nv, conn_nv, G, wdet, law, params, law == HOOKE, out)


@njit(cache=True)
def strain_at_points(e_nv, conn_nv, G):
    """Green–Lagrange strain (ne, nq, 3), Voigt (11, 22, 12), tensor components."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    out = np.empty((ne, nq, 3))
    ee = np.empty((na, 2))
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            eps = green_lagrange2(jacobian2(ee, G, el, q, na))
            for k in range(3):
                out[el, q, k] = eps[k]
    return out


@njit(cache=True)
def elastic_energy(e_nv, conn_nv, G, wdet, law, params):
    """Total strain energy U = Σ_el Σ_q wdet Ψ(J) (Q_int = ∂U/∂e for hyperelastic laws)."""
    ne, nq, na = check2(e_nv, conn_nv, G, wdet)
    ee = np.empty((na, 2))
    total = 0.0
    for el in range(ne):
        gather2(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            total += wdet[el, q] * energy_density(law, params, jacobian2(ee, G, el, q, na))
    return total
