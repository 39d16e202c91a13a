"""Internal-damping (viscous) ANCF kernels in 3D (Grossi & Shabana 2019, eqs. 5–9, 12–14; DESIGN §3).

For an element with node vectors e_a and rates ė_a, at quadrature point q (G_a = J0⁻ᵀ∇ₓs_a,
wdet = w·det J0):

    J = Σ_a e_a ⊗ G_a,   J̇ = Σ_a ė_a ⊗ G_a,   ε̇ = ½(J̇ᵀJ + JᵀJ̇),
    Q_v,a = Σ_q wdet (J S_v) G_a                                                   (eqs. 12, 14)

so that M ë = Q_ext − Q_int − Q_v. Damping laws (kernel code from `materials.laws.DAMPING`,
float64 params):

    VISCOUS_NAVIER_STOKES = 0   params = [λ, μ]   S_v = det J · J⁻¹(λ tr(D) I + 2μ D)J⁻ᵀ,
                                                  D = J⁻ᵀ ε̇ J⁻¹                (eqs. 8, 9, 13)
    VISCOUS_KELVIN_VOIGT = 1    params = [ξ, β]   S_v = ξ tr(ε̇) I + 2β ε̇       (eq. 7)

(`materials.navier_stokes.navier_stokes_params(mu, lam=0)`, `materials.kelvin_voigt.
kelvin_voigt_params(E, ν, γ_v1, γ_v2)`, μ = Gγ_v2 by `navier_stokes.mu_from_dissipation`).
Both forces vanish for any rigid motion (ε̇ = 0).

Tangents. ∂Q_v/∂ė is symmetric, ∂Q_v/∂e is not (it holds the geometric part (G_a·S_v G_b) I and
the dependence of S_v and ε̇ on J). Both laws give per point blocks of one shape,

    ∂Q_a/∂ė_b = Σ_q [λ' X_a X_bᵀ + μ' X_b X_aᵀ + (Y_a·Y_b) M]
    ∂Q_a/∂e_b = Σ_q [A_a X_bᵀ − A_b X_aᵀ + λ' X_a B_bᵀ + μ' X_b B_aᵀ + (Y_a·Y_b) N + (Y_a·Z_b) I]

    Navier–Stokes (spatial, f_a = J⁻ᵀG_a, L = J̇J⁻¹, σ = σ_v(L), c = wdet·det J):
        X = Y = f, λ' = cλ, μ' = cμ, M = cμ I, A = cσf, B = −Lᵀf, N = −cμ L, Z = 0
    Kelvin–Voigt (material, F_a = J G_a, Ḟ_a = J̇ G_a, w = wdet):
        X = F, Y = G, λ' = wξ, μ' = wβ, M = wβ JJᵀ, A = 0, B = Ḟ, N = wβ JJ̇ᵀ, Z = w S_v G

(derivations in `materials.navier_stokes` and below in `_kv_tables`). Each element is done in
two passes: point tables (point-major, padded with zero-weight points to whole SIMD vectors),
then one register reduction over the points per block pair.

Data layout as `elastic3d`: e_nv, ed_nv (n_vectors, 3); conn_nv (ne, na) int64; G
(ne, nq, na, 3); wdet (ne, nq); element dof 3a + i. Serial kernels, scratch once per call.
"""

import numpy as np
from numba import njit

from ..jit import FASTMATH, LANES
from ..materials import kelvin_voigt as kv
from ..materials import navier_stokes as ns
from ..materials.laws import DAMPING

__all__ = [
    "VISCOUS_NAVIER_STOKES", "VISCOUS_KELVIN_VOIGT", "viscous_forces", "viscous_tangents",
    "dissipation", "strain_rate_at_points", "viscous_stress_at_points",
]

VISCOUS_NAVIER_STOKES = DAMPING["navier_stokes"].code
VISCOUS_KELVIN_VOIGT = DAMPING["kelvin_voigt"].code


# --------------------------------------------------------------------------- helpers

@njit(cache=True, inline="always")
def _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if G.shape[3] != 3 or e_nv.shape[1] != 3 or ed_nv.shape[1] != 3:
        raise ValueError("viscous kernels are 3D: G[..., 3], e_nv[:, 3], ed_nv[:, 3] expected")
    if ed_nv.shape[0] != e_nv.shape[0]:
        raise ValueError("ed_nv must have the shape of e_nv")
    if conn_nv.shape[0] != ne or conn_nv.shape[1] != na:
        raise ValueError("conn_nv must be (ne, na) matching G (ne, nq, na, 3)")
    if wdet.shape[0] != ne or wdet.shape[1] != nq:
        raise ValueError("wdet must be (ne, nq) matching G")
    if damping_law != VISCOUS_NAVIER_STOKES and damping_law != VISCOUS_KELVIN_VOIGT:
        raise ValueError("unknown damping law code")
    return ne, nq, na


@njit(cache=True, inline="always")
def _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed):
    """Copy the element node vectors and their rates into the scratch ee, ed (na, 3)."""
    for a in range(na):
        k = conn_nv[el, a]
        for i in range(3):
            ee[a, i] = e_nv[k, i]
            ed[a, i] = ed_nv[k, i]


@njit(cache=True, inline="always")
def _jacobians(ee, ed, G, el, q, na):
    """(J, J̇) = Σ_a (e_a, ė_a) ⊗ G_a at point q, as row-major 9-tuples."""
    j00 = j01 = j02 = j10 = j11 = j12 = j20 = j21 = j22 = 0.0
    d00 = d01 = d02 = d10 = d11 = d12 = d20 = d21 = d22 = 0.0
    for a in range(na):
        g0 = G[el, q, a, 0]
        g1 = G[el, q, a, 1]
        g2 = G[el, q, a, 2]
        x0 = ee[a, 0]
        x1 = ee[a, 1]
        x2 = ee[a, 2]
        v0 = ed[a, 0]
        v1 = ed[a, 1]
        v2 = ed[a, 2]
        j00 += x0 * g0
        j01 += x0 * g1
        j02 += x0 * g2
        j10 += x1 * g0
        j11 += x1 * g1
        j12 += x1 * g2
        j20 += x2 * g0
        j21 += x2 * g1
        j22 += x2 * g2
        d00 += v0 * g0
        d01 += v0 * g1
        d02 += v0 * g2
        d10 += v1 * g0
        d11 += v1 * g1
        d12 += v1 * g2
        d20 += v2 * g0
        d21 += v2 * g1
        d22 += v2 * g2
    return ((j00, j01, j02, j10, j11, j12, j20, j21, j22),
            (d00, d01, d02, d10, d11, d12, d20, d21, d22))


@njit(cache=True, inline="always")
def _pk2(damping_law, params, J, Jd):
    """S_v (Voigt 6-tuple) of `damping_law` at (J, J̇)."""
    if damping_law == VISCOUS_NAVIER_STOKES:
        return ns.pk2_stress(J, Jd, params[0], params[1])
    return kv.pk2_stress(kv.strain_rate(J, Jd), params[0], params[1])


@njit(cache=True, inline="always")
def _first_piola(damping_law, params, J, Jd):
    """P_v = J S_v (row-major 9-tuple); for Navier–Stokes P_v = det J σ_v J⁻ᵀ."""
    if damping_law == VISCOUS_NAVIER_STOKES:
        det, H = ns.inverse_and_det(J)
        s11, s22, s33, s12, s13, s23 = ns.cauchy_stress(ns.velocity_gradient(Jd, H),
                                                         params[0], params[1])
        h00, h01, h02, h10, h11, h12, h20, h21, h22 = H
        # P_ik = det σ_im H_km
        return (det * (s11 * h00 + s12 * h01 + s13 * h02),
                det * (s11 * h10 + s12 * h11 + s13 * h12),
                det * (s11 * h20 + s12 * h21 + s13 * h22),
                det * (s12 * h00 + s22 * h01 + s23 * h02),
                det * (s12 * h10 + s22 * h11 + s23 * h12),
                det * (s12 * h20 + s22 * h21 + s23 * h22),
                det * (s13 * h00 + s23 * h01 + s33 * h02),
                det * (s13 * h10 + s23 * h11 + s33 * h12),
                det * (s13 * h20 + s23 * h21 + s33 * h22))
    s11, s22, s33, s12, s13, s23 = kv.pk2_stress(kv.strain_rate(J, Jd), params[0], params[1])
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    return (j00 * s11 + j01 * s12 + j02 * s13, j00 * s12 + j01 * s22 + j02 * s23,
            j00 * s13 + j01 * s23 + j02 * s33,
            j10 * s11 + j11 * s12 + j12 * s13, j10 * s12 + j11 * s22 + j12 * s23,
            j10 * s13 + j11 * s23 + j12 * s33,
            j20 * s11 + j21 * s12 + j22 * s13, j20 * s12 + j21 * s22 + j22 * s23,
            j20 * s13 + j21 * s23 + j22 * s33)


# --------------------------------------------------------------------------- forces, power

@njit(cache=True, fastmath=FASTMATH)
def viscous_forces(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params, out):
    """Q_v per element (ne, na, 3) into out: Q_a = Σ_q wdet (J S_v) G_a (eqs. 12, 14)."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    ee = np.empty((na, 3))
    ed = np.empty((na, 3))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for a in range(na):
            out[el, a, 0] = 0.0
            out[el, a, 1] = 0.0
            out[el, a, 2] = 0.0
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            p00, p01, p02, p10, p11, p12, p20, p21, p22 = _first_piola(damping_law, params, J, Jd)
            w = wdet[el, q]
            for a in range(na):
                g0 = w * G[el, q, a, 0]
                g1 = w * G[el, q, a, 1]
                g2 = w * G[el, q, a, 2]
                out[el, a, 0] += p00 * g0 + p01 * g1 + p02 * g2
                out[el, a, 1] += p10 * g0 + p11 * g1 + p12 * g2
                out[el, a, 2] += p20 * g0 + p21 * g1 + p22 * g2


@njit(cache=True, fastmath=FASTMATH)
def dissipation(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params):
    """Dissipated power Σ Q_v·ė = Σ_q wdet S_v:ε̇ (≥ 0 for admissible params)."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    ee = np.empty((na, 3))
    ed = np.empty((na, 3))
    total = 0.0
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            if damping_law == VISCOUS_NAVIER_STOKES:
                det, H = ns.inverse_and_det(J)
                p = ns.dissipation_density(det, ns.velocity_gradient(Jd, H), params[0], params[1])
            else:
                p = kv.dissipation_density(kv.strain_rate(J, Jd), params[0], params[1])
            total += wdet[el, q] * p
    return total


@njit(cache=True)
def strain_rate_at_points(e_nv, ed_nv, conn_nv, G):
    """ε̇ (ne, nq, 6), Voigt (11, 22, 33, 12, 13, 23), tensor components."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    out = np.empty((ne, nq, 6))
    ee = np.empty((na, 3))
    ed = np.empty((na, 3))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            r = kv.strain_rate(J, Jd)
            for k in range(6):
                out[el, q, k] = r[k]
    return out


@njit(cache=True)
def viscous_stress_at_points(e_nv, ed_nv, conn_nv, G, damping_law, params):
    """S_v (ne, nq, 6), Voigt (11, 22, 33, 12, 13, 23), of `damping_law` at every point."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if damping_law != VISCOUS_NAVIER_STOKES and damping_law != VISCOUS_KELVIN_VOIGT:
        raise ValueError("unknown damping law code")
    out = np.empty((ne, nq, 6))
    ee = np.empty((na, 3))
    ed = np.empty((na, 3))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            s = _pk2(damping_law, params, J, Jd)
            for k in range(6):
                out[el, q, k] = s[k]
    return out


# --------------------------------------------------------------------------- tangents

@njit(cache=True, inline="always")
def _ns_tables(ee, ed, G, wdet, el, nq, na, lam, mu, X, A, B, N, M, WL, WM):
    """Point tables of Navier–Stokes (module docstring). With δJ = δe_b ⊗ G_b:
    δ det J = det J f_b·δe_b, δf_a = −f_b (f_a·δe_b), δL = −L δe_b ⊗ f_b, and Q_a = Σ c σ f_a."""
    for q in range(nq):
        J, Jd = _jacobians(ee, ed, G, el, q, na)
        det, H = ns.inverse_and_det(J)
        L = ns.velocity_gradient(Jd, H)
        s11, s22, s33, s12, s13, s23 = ns.cauchy_stress(L, lam, mu)
        h00, h01, h02, h10, h11, h12, h20, h21, h22 = H
        l00, l01, l02, l10, l11, l12, l20, l21, l22 = L
        c = wdet[el, q] * det
        cm = c * mu
        WL[q] = c * lam
        WM[q] = cm
        M[0, q] = cm
        M[1, q] = cm
        M[2, q] = cm
        for k in range(9):
            N[k, q] = -cm * L[k]
        for a in range(na):
            g0 = G[el, q, a, 0]
            g1 = G[el, q, a, 1]
            g2 = G[el, q, a, 2]
            f0 = h00 * g0 + h10 * g1 + h20 * g2      # f = Hᵀ G_a
            f1 = h01 * g0 + h11 * g1 + h21 * g2
            f2 = h02 * g0 + h12 * g1 + h22 * g2
            X[a, 0, q] = f0
            X[a, 1, q] = f1
            X[a, 2, q] = f2
            A[a, 0, q] = c * (s11 * f0 + s12 * f1 + s13 * f2)
            A[a, 1, q] = c * (s12 * f0 + s22 * f1 + s23 * f2)
            A[a, 2, q] = c * (s13 * f0 + s23 * f1 + s33 * f2)
            B[a, 0, q] = -(l00 * f0 + l10 * f1 + l20 * f2)   # −Lᵀ f
            B[a, 1, q] = -(l01 * f0 + l11 * f1 + l21 * f2)
            B[a, 2, q] = -(l02 * f0 + l12 * f1 + l22 * f2)


@njit(cache=True, inline="always")
def _kv_tables(ee, ed, G, wdet, el, nq, na, xi, beta, X, Y, B, Z, N, M, WL, WM):
    """Point tables of Kelvin–Voigt. δQ_a = δJ S_v G_a + J δS_v G_a, δS_v = ξ tr(δε̇) I + 2β δε̇,
    δε̇ = sym(JᵀδJ̇) + sym(δJᵀJ̇). δJ̇ = δė_b ⊗ G_b gives the ė blocks
    ξ F_aF_bᵀ + β(F_bF_aᵀ + (G_a·G_b) JJᵀ); δJ = δe_b ⊗ G_b gives the e blocks
    (G_a·S_v G_b) I + ξ F_aḞ_bᵀ + β(F_bḞ_aᵀ + (G_a·G_b) JJ̇ᵀ)."""
    for q in range(nq):
        J, Jd = _jacobians(ee, ed, G, el, q, na)
        s11, s22, s33, s12, s13, s23 = kv.pk2_stress(kv.strain_rate(J, Jd), xi, beta)
        j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
        d00, d01, d02, d10, d11, d12, d20, d21, d22 = Jd
        w = wdet[el, q]
        wb = w * beta
        WL[q] = w * xi
        WM[q] = wb
        M[0, q] = wb * (j00 * j00 + j01 * j01 + j02 * j02)
        M[1, q] = wb * (j10 * j10 + j11 * j11 + j12 * j12)
        M[2, q] = wb * (j20 * j20 + j21 * j21 + j22 * j22)
        M[3, q] = wb * (j00 * j10 + j01 * j11 + j02 * j12)
        M[4, q] = wb * (j00 * j20 + j01 * j21 + j02 * j22)
        M[5, q] = wb * (j10 * j20 + j11 * j21 + j12 * j22)
        N[0, q] = wb * (j00 * d00 + j01 * d01 + j02 * d02)     # wβ J J̇ᵀ
        N[1, q] = wb * (j00 * d10 + j01 * d11 + j02 * d12)
        N[2, q] = wb * (j00 * d20 + j01 * d21 + j02 * d22)
        N[3, q] = wb * (j10 * d00 + j11 * d01 + j12 * d02)
        N[4, q] = wb * (j10 * d10 + j11 * d11 + j12 * d12)
        N[5, q] = wb * (j10 * d20 + j11 * d21 + j12 * d22)
        N[6, q] = wb * (j20 * d00 + j21 * d01 + j22 * d02)
        N[7, q] = wb * (j20 * d10 + j21 * d11 + j22 * d12)
        N[8, q] = wb * (j20 * d20 + j21 * d21 + j22 * d22)
        for a in range(na):
            g0 = G[el, q, a, 0]
            g1 = G[el, q, a, 1]
            g2 = G[el, q, a, 2]
            Y[a, 0, q] = g0
            Y[a, 1, q] = g1
            Y[a, 2, q] = g2
            X[a, 0, q] = j00 * g0 + j01 * g1 + j02 * g2
            X[a, 1, q] = j10 * g0 + j11 * g1 + j12 * g2
            X[a, 2, q] = j20 * g0 + j21 * g1 + j22 * g2
            B[a, 0, q] = d00 * g0 + d01 * g1 + d02 * g2
            B[a, 1, q] = d10 * g0 + d11 * g1 + d12 * g2
            B[a, 2, q] = d20 * g0 + d21 * g1 + d22 * g2
            Z[a, 0, q] = w * (s11 * g0 + s12 * g1 + s13 * g2)
            Z[a, 1, q] = w * (s12 * g0 + s22 * g1 + s23 * g2)
            Z[a, 2, q] = w * (s13 * g0 + s23 * g1 + s33 * g2)


@njit(cache=True, inline="always")
def _rate_blocks(X, Y, M, WL, WM, na, nqp, K):
    """K_ab = Σ_q [λ' X_a X_bᵀ + μ' X_b X_aᵀ + (Y_a·Y_b) M] for b ≥ a; then K_ba = K_abᵀ."""
    for a in range(na):
        for b in range(a, na):
            k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
            for q in range(nqp):
                wl = WL[q]
                wm = WM[q]
                xa0 = X[a, 0, q]
                xa1 = X[a, 1, q]
                xa2 = X[a, 2, q]
                xb0 = X[b, 0, q]
                xb1 = X[b, 1, q]
                xb2 = X[b, 2, q]
                gg = Y[a, 0, q] * Y[b, 0, q] + Y[a, 1, q] * Y[b, 1, q] + Y[a, 2, q] * Y[b, 2, q]
                la0 = wl * xa0
                la1 = wl * xa1
                la2 = wl * xa2
                mb0 = wm * xb0
                mb1 = wm * xb1
                mb2 = wm * xb2
                m01 = gg * M[3, q]
                m02 = gg * M[4, q]
                m12 = gg * M[5, q]
                k00 += la0 * xb0 + mb0 * xa0 + gg * M[0, q]
                k01 += la0 * xb1 + mb0 * xa1 + m01
                k02 += la0 * xb2 + mb0 * xa2 + m02
                k10 += la1 * xb0 + mb1 * xa0 + m01
                k11 += la1 * xb1 + mb1 * xa1 + gg * M[1, q]
                k12 += la1 * xb2 + mb1 * xa2 + m12
                k20 += la2 * xb0 + mb2 * xa0 + m02
                k21 += la2 * xb1 + mb2 * xa1 + m12
                k22 += la2 * xb2 + mb2 * xa2 + gg * M[2, q]
            _store(K, a, b, k00, k01, k02, k10, k11, k12, k20, k21, k22)
    for a in range(na):
        for b in range(a + 1, na):
            for i in range(3):
                for j in range(3):
                    K[3 * b + j, 3 * a + i] = K[3 * a + i, 3 * b + j]


@njit(cache=True, inline="always")
def _state_blocks(X, Y, A, B, Z, N, WL, WM, na, nqp, K):
    """K_ab = Σ_q [A_a X_bᵀ − A_b X_aᵀ + λ' X_a B_bᵀ + μ' X_b B_aᵀ + (Y_a·Y_b) N + (Y_a·Z_b) I]."""
    for a in range(na):
        for b in range(na):
            k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
            for q in range(nqp):
                wl = WL[q]
                wm = WM[q]
                xa0 = X[a, 0, q]
                xa1 = X[a, 1, q]
                xa2 = X[a, 2, q]
                xb0 = X[b, 0, q]
                xb1 = X[b, 1, q]
                xb2 = X[b, 2, q]
                aa0 = A[a, 0, q]
                aa1 = A[a, 1, q]
                aa2 = A[a, 2, q]
                ab0 = A[b, 0, q]
                ab1 = A[b, 1, q]
                ab2 = A[b, 2, q]
                ba0 = B[a, 0, q]
                ba1 = B[a, 1, q]
                ba2 = B[a, 2, q]
                bb0 = B[b, 0, q]
                bb1 = B[b, 1, q]
                bb2 = B[b, 2, q]
                ya0 = Y[a, 0, q]
                ya1 = Y[a, 1, q]
                ya2 = Y[a, 2, q]
                gg = ya0 * Y[b, 0, q] + ya1 * Y[b, 1, q] + ya2 * Y[b, 2, q]
                gz = ya0 * Z[b, 0, q] + ya1 * Z[b, 1, q] + ya2 * Z[b, 2, q]
                la0 = wl * xa0
                la1 = wl * xa1
                la2 = wl * xa2
                mb0 = wm * xb0
                mb1 = wm * xb1
                mb2 = wm * xb2
                k00 += aa0 * xb0 - ab0 * xa0 + la0 * bb0 + mb0 * ba0 + gg * N[0, q] + gz
                k01 += aa0 * xb1 - ab0 * xa1 + la0 * bb1 + mb0 * ba1 + gg * N[1, q]
                k02 += aa0 * xb2 - ab0 * xa2 + la0 * bb2 + mb0 * ba2 + gg * N[2, q]
                k10 += aa1 * xb0 - ab1 * xa0 + la1 * bb0 + mb1 * ba0 + gg * N[3, q]
                k11 += aa1 * xb1 - ab1 * xa1 + la1 * bb1 + mb1 * ba1 + gg * N[4, q] + gz
                k12 += aa1 * xb2 - ab1 * xa2 + la1 * bb2 + mb1 * ba2 + gg * N[5, q]
                k20 += aa2 * xb0 - ab2 * xa0 + la2 * bb0 + mb2 * ba0 + gg * N[6, q]
                k21 += aa2 * xb1 - ab2 * xa1 + la2 * bb1 + mb2 * ba1 + gg * N[7, q]
                k22 += aa2 * xb2 - ab2 * xa2 + la2 * bb2 + mb2 * ba2 + gg * N[8, q] + gz
            _store(K, a, b, k00, k01, k02, k10, k11, k12, k20, k21, k22)


@njit(cache=True, inline="always")
def _store(K, a, b, k00, k01, k02, k10, k11, k12, k20, k21, k22):
    r = 3 * a
    c = 3 * b
    K[r, c] = k00
    K[r, c + 1] = k01
    K[r, c + 2] = k02
    K[r + 1, c] = k10
    K[r + 1, c + 1] = k11
    K[r + 1, c + 2] = k12
    K[r + 2, c] = k20
    K[r + 2, c + 1] = k21
    K[r + 2, c + 2] = k22


@njit(cache=True, fastmath=FASTMATH)
def viscous_tangents(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params, out_de, out_ded):
    """∂Q_v/∂e into out_de and ∂Q_v/∂ė (symmetric) into out_ded, each (ne, 3na, 3na), dof 3a + i."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    nqp = ((nq + LANES - 1) // LANES) * LANES
    ee = np.empty((na, 3))
    ed = np.empty((na, 3))
    # point-major tables; padding columns (q >= nq) and unused tables stay zero
    X = np.zeros((na, 3, nqp))
    Y = np.zeros((na, 3, nqp))
    A = np.zeros((na, 3, nqp))
    B = np.zeros((na, 3, nqp))
    Z = np.zeros((na, 3, nqp))
    N = np.zeros((9, nqp))
    M = np.zeros((6, nqp))
    WL = np.zeros(nqp)
    WM = np.zeros(nqp)
    p0 = params[0]
    p1 = params[1]
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        if damping_law == VISCOUS_NAVIER_STOKES:
            _ns_tables(ee, ed, G, wdet, el, nq, na, p0, p1, X, A, B, N, M, WL, WM)
            _rate_blocks(X, X, M, WL, WM, na, nqp, out_ded[el])
            _state_blocks(X, X, A, B, Z, N, WL, WM, na, nqp, out_de[el])
        else:
            _kv_tables(ee, ed, G, wdet, el, nq, na, p0, p1, X, Y, B, Z, N, M, WL, WM)
            _rate_blocks(X, Y, M, WL, WM, na, nqp, out_ded[el])
            _state_blocks(X, Y, A, B, Z, N, WL, WM, na, nqp, out_de[el])
