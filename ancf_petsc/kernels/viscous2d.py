"""Internal-damping (viscous) ANCF kernels in 2D, the planar counterpart of `viscous3d`
(Grossi & Shabana 2019, eqs. 5–9, 12–14; DESIGN §3; planar examples §§8.4, 8.5).

Node vectors e_a, ė_a ∈ R², J = Σ_a e_a ⊗ G_a and J̇ = Σ_a ė_a ⊗ G_a are 2×2, element dof 2a + i,
Q_v,a = Σ_q wdet (J S_v) G_a with wdet = w·width·det J0 (as `elastic2d`). Damping laws
(kernel code from `materials.laws.DAMPING`):

    VISCOUS_NAVIER_STOKES = 0   params = [λ, μ]   S_v = det J · J⁻¹(λ tr(D) I₂ + 2μ D)J⁻ᵀ,
                                                  D = J⁻ᵀ ε̇ J⁻¹                  (eqs. 8, 9, 13)
    VISCOUS_KELVIN_VOIGT = 1    params = [ξ, β]   S_v = ξ tr(ε̇) I₂ + 2β ε̇        (eq. 7)

Planar assumption. The kinematics is plane: the thickness (width) is constant, so the
out-of-plane stretch is 1 and its rate 0 (D33 = ε̇33 = 0, D13 = D23 = 0), det J = det J₂, and the
out-of-plane viscous stress (σ33 = λ tr D) does no work. The kernels therefore use the 3D laws
restricted to the plane (plane strain rate) with the params as given. With λ = 0 (the paper's
eq. 13) Navier–Stokes needs no assumption at all: σ33 = 0 already. For a plane-stress viscous
response (S33 = 0, as the plane-stress elastic default of `elastic2d`) condense the first
coefficient with `materials.plane.plane_params(params, "stress")`: λ̄ = 2λμ/(λ + 2μ)
(resp. ξ̄ = 2ξβ/(ξ + 2β)), which is exact at small strain and leaves λ = 0 unchanged.

Tangents have the block form of `viscous3d` with 2-vectors and 2×2 M, N (formulas there and
in `materials.navier_stokes`). Data layout: e_nv, ed_nv (n_vectors, 2); conn_nv (ne, na) int64;
G (ne, nq, na, 2); wdet (ne, nq). Symmetric tensors are Voigt 3-tuples (11, 22, 12), J the
row-major 4-tuple. Serial kernels, scratch once per call.
"""

import numpy as np
from numba import njit

from ..jit import FASTMATH, LANES
from ..materials import kelvin_voigt as kv
from ..materials import navier_stokes as ns
from ..materials.laws import DAMPING

__all__ = [
    "VISCOUS_NAVIER_STOKES", "VISCOUS_KELVIN_VOIGT", "viscous_forces",
    "viscous_tangents", "dissipation", "strain_rate_at_points", "viscous_stress_at_points",
]

VISCOUS_NAVIER_STOKES = DAMPING["navier_stokes"].code
VISCOUS_KELVIN_VOIGT = DAMPING["kelvin_voigt"].code


# --------------------------------------------------------------------------- helpers

@njit(cache=True, inline="always")
def _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law):
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if G.shape[3] != 2 or e_nv.shape[1] != 2 or ed_nv.shape[1] != 2:
        raise ValueError("planar viscous kernels: G[..., 2], e_nv[:, 2], ed_nv[:, 2] expected")
    if ed_nv.shape[0] != e_nv.shape[0]:
        raise ValueError("ed_nv must have the shape of e_nv")
    if conn_nv.shape[0] != ne or conn_nv.shape[1] != na:
        raise ValueError("conn_nv must be (ne, na) matching G (ne, nq, na, 2)")
    if wdet.shape[0] != ne or wdet.shape[1] != nq:
        raise ValueError("wdet must be (ne, nq) matching G")
    if damping_law != VISCOUS_NAVIER_STOKES and damping_law != VISCOUS_KELVIN_VOIGT:
        raise ValueError("unknown damping law code")
    return ne, nq, na


@njit(cache=True, inline="always")
def _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed):
    for a in range(na):
        k = conn_nv[el, a]
        ee[a, 0] = e_nv[k, 0]
        ee[a, 1] = e_nv[k, 1]
        ed[a, 0] = ed_nv[k, 0]
        ed[a, 1] = ed_nv[k, 1]


@njit(cache=True, inline="always")
def _jacobians(ee, ed, G, el, q, na):
    """(J, J̇) = Σ_a (e_a, ė_a) ⊗ G_a at point q, as row-major 4-tuples."""
    j00 = j01 = j10 = j11 = 0.0
    d00 = d01 = d10 = d11 = 0.0
    for a in range(na):
        g0 = G[el, q, a, 0]
        g1 = G[el, q, a, 1]
        j00 += ee[a, 0] * g0
        j01 += ee[a, 0] * g1
        j10 += ee[a, 1] * g0
        j11 += ee[a, 1] * g1
        d00 += ed[a, 0] * g0
        d01 += ed[a, 0] * g1
        d10 += ed[a, 1] * g0
        d11 += ed[a, 1] * g1
    return (j00, j01, j10, j11), (d00, d01, d10, d11)


@njit(cache=True, inline="always")
def _pk2(damping_law, params, J, Jd):
    if damping_law == VISCOUS_NAVIER_STOKES:
        return ns.pk2_stress_2d(J, Jd, params[0], params[1])
    return kv.pk2_stress_2d(kv.strain_rate_2d(J, Jd), params[0], params[1])


@njit(cache=True, inline="always")
def _first_piola(damping_law, params, J, Jd):
    """P_v = J S_v (row-major 4-tuple)."""
    s11, s22, s12 = _pk2(damping_law, params, J, Jd)
    j00, j01, j10, j11 = J
    return (j00 * s11 + j01 * s12, j00 * s12 + j01 * s22,
            j10 * s11 + j11 * s12, j10 * s12 + j11 * s22)


# --------------------------------------------------------------------------- forces, power

@njit(cache=True, fastmath=FASTMATH)
def viscous_forces(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params, out):
    """Q_v per element (ne, na, 2) into out: Q_a = Σ_q wdet (J S_v) G_a (eqs. 12, 14)."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    ee = np.empty((na, 2))
    ed = np.empty((na, 2))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for a in range(na):
            out[el, a, 0] = 0.0
            out[el, a, 1] = 0.0
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            p00, p01, p10, p11 = _first_piola(damping_law, params, J, Jd)
            w = wdet[el, q]
            for a in range(na):
                g0 = w * G[el, q, a, 0]
                g1 = w * G[el, q, a, 1]
                out[el, a, 0] += p00 * g0 + p01 * g1
                out[el, a, 1] += p10 * g0 + p11 * g1


@njit(cache=True, fastmath=FASTMATH)
def dissipation(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params):
    """Dissipated power Σ Q_v·ė = Σ_q wdet S_v:ε̇ (≥ 0 for admissible params)."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    ee = np.empty((na, 2))
    ed = np.empty((na, 2))
    total = 0.0
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            s11, s22, s12 = _pk2(damping_law, params, J, Jd)
            r11, r22, r12 = kv.strain_rate_2d(J, Jd)
            total += wdet[el, q] * (s11 * r11 + s22 * r22 + 2.0 * s12 * r12)
    return total


@njit(cache=True)
def strain_rate_at_points(e_nv, ed_nv, conn_nv, G):
    """ε̇ (ne, nq, 3), Voigt (11, 22, 12), tensor components."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    out = np.empty((ne, nq, 3))
    ee = np.empty((na, 2))
    ed = np.empty((na, 2))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            r = kv.strain_rate_2d(J, Jd)
            for k in range(3):
                out[el, q, k] = r[k]
    return out


@njit(cache=True)
def viscous_stress_at_points(e_nv, ed_nv, conn_nv, G, damping_law, params):
    """S_v (ne, nq, 3), Voigt (11, 22, 12), of `damping_law` at every point."""
    ne, nq, na = G.shape[0], G.shape[1], G.shape[2]
    if damping_law != VISCOUS_NAVIER_STOKES and damping_law != VISCOUS_KELVIN_VOIGT:
        raise ValueError("unknown damping law code")
    out = np.empty((ne, nq, 3))
    ee = np.empty((na, 2))
    ed = np.empty((na, 2))
    for el in range(ne):
        _gather(e_nv, ed_nv, conn_nv, el, na, ee, ed)
        for q in range(nq):
            J, Jd = _jacobians(ee, ed, G, el, q, na)
            s = _pk2(damping_law, params, J, Jd)
            for k in range(3):
                out[el, q, k] = s[k]
    return out


# --------------------------------------------------------------------------- tangents

@njit(cache=True, inline="always")
def _ns_tables(ee, ed, G, wdet, el, nq, na, lam, mu, X, A, B, N, M, WL, WM):
    """Navier–Stokes point tables: X = f = J⁻ᵀG, A = cσf, B = −Lᵀf, N = −cμL, M = cμI."""
    for q in range(nq):
        J, Jd = _jacobians(ee, ed, G, el, q, na)
        det, H = ns.inverse_and_det_2d(J)
        L = ns.velocity_gradient_2d(Jd, H)
        s11, s22, s12 = ns.cauchy_stress_2d(L, lam, mu)
        h00, h01, h10, h11 = H
        l00, l01, l10, l11 = L
        c = wdet[el, q] * det
        cm = c * mu
        WL[q] = c * lam
        WM[q] = cm
        M[0, q] = cm
        M[1, q] = cm
        for k in range(4):
            N[k, q] = -cm * L[k]
        for a in range(na):
            g0 = G[el, q, a, 0]
            g1 = G[el, q, a, 1]
            f0 = h00 * g0 + h10 * g1
            f1 = h01 * g0 + h11 * g1
            X[a, 0, q] = f0
            X[a, 1, q] = f1
            A[a, 0, q] = c * (s11 * f0 + s12 * f1)
            A[a, 1, q] = c * (s12 * f0 + s22 * f1)
            B[a, 0, q] = -(l00 * f0 + l10 * f1)
            B[a, 1, q] = -(l01 * f0 + l11 * f1)


@njit(cache=True, inline="always")
def _kv_tables(ee, ed, G, wdet, el, nq, na, xi, beta, X, Y, B, Z, N, M, WL, WM):
    """Kelvin–Voigt point tables: X = JG, Y = G, B = J̇G, Z = wS_vG, N = wβJJ̇ᵀ, M = wβJJᵀ."""
    for q in range(nq):
        J, Jd = _jacobians(ee, ed, G, el, q, na)
        s11, s22, s12 = kv.pk2_stress_2d(kv.strain_rate_2d(J, Jd), xi, beta)
        j00, j01, j10, j11 = J
        d00, d01, d10, d11 = Jd
        w = wdet[el, q]
        wb = w * beta
        WL[q] = w * xi
        WM[q] = wb
        M[0, q] = wb * (j00 * j00 + j01 * j01)
        M[1, q] = wb * (j10 * j10 + j11 * j11)
        M[2, q] = wb * (j00 * j10 + j01 * j11)
        N[0, q] = wb * (j00 * d00 + j01 * d01)
        N[1, q] = wb * (j00 * d10 + j01 * d11)
        N[2, q] = wb * (j10 * d00 + j11 * d01)
        N[3, q] = wb * (j10 * d10 + j11 * d11)
        for a in range(na):
            g0 = G[el, q, a, 0]
            g1 = G[el, q, a, 1]
            Y[a, 0, q] = g0
            Y[a, 1, q] = g1
            X[a, 0, q] = j00 * g0 + j01 * g1
            X[a, 1, q] = j10 * g0 + j11 * g1
            B[a, 0, q] = d00 * g0 + d01 * g1
            B[a, 1, q] = d10 * g0 + d11 * g1
            Z[a, 0, q] = w * (s11 * g0 + s12 * g1)
            Z[a, 1, q] = w * (s12 * g0 + s22 * g1)


@njit(cache=True, inline="always")
def _rate_blocks(X, Y, M, WL, WM, na, nqp, K):
    """K_ab = Σ_q [λ' X_a X_bᵀ + μ' X_b X_aᵀ + (Y_a·Y_b) M] for b ≥ a; then K_ba = K_abᵀ."""
    for a in range(na):
        for b in range(a, na):
            k00 = k01 = k10 = k11 = 0.0
            for q in range(nqp):
                wl = WL[q]
                wm = WM[q]
                xa0 = X[a, 0, q]
                xa1 = X[a, 1, q]
                xb0 = X[b, 0, q]
                xb1 = X[b, 1, q]
                gg = Y[a, 0, q] * Y[b, 0, q] + Y[a, 1, q] * Y[b, 1, q]
                m01 = gg * M[2, q]
                k00 += wl * xa0 * xb0 + wm * xb0 * xa0 + gg * M[0, q]
                k01 += wl * xa0 * xb1 + wm * xb0 * xa1 + m01
                k10 += wl * xa1 * xb0 + wm * xb1 * xa0 + m01
                k11 += wl * xa1 * xb1 + wm * xb1 * xa1 + gg * M[1, q]
            K[2 * a, 2 * b] = k00
            K[2 * a, 2 * b + 1] = k01
            K[2 * a + 1, 2 * b] = k10
            K[2 * a + 1, 2 * b + 1] = k11
    for a in range(na):
        for b in range(a + 1, na):
            for i in range(2):
                for j in range(2):
                    K[2 * b + j, 2 * a + i] = K[2 * a + i, 2 * b + j]


@njit(cache=True, inline="always")
def _state_blocks(X, Y, A, B, Z, N, WL, WM, na, nqp, K):
    """K_ab = Σ_q [A_a X_bᵀ − A_b X_aᵀ + λ' X_a B_bᵀ + μ' X_b B_aᵀ + (Y_a·Y_b) N + (Y_a·Z_b) I]."""
    for a in range(na):
        for b in range(na):
            k00 = k01 = k10 = k11 = 0.0
            for q in range(nqp):
                wl = WL[q]
                wm = WM[q]
                xa0 = X[a, 0, q]
                xa1 = X[a, 1, q]
                xb0 = X[b, 0, q]
                xb1 = X[b, 1, q]
                ya0 = Y[a, 0, q]
                ya1 = Y[a, 1, q]
                gg = ya0 * Y[b, 0, q] + ya1 * Y[b, 1, q]
                gz = ya0 * Z[b, 0, q] + ya1 * Z[b, 1, q]
                la0 = wl * xa0
                la1 = wl * xa1
                mb0 = wm * xb0
                mb1 = wm * xb1
                k00 += (A[a, 0, q] * xb0 - A[b, 0, q] * xa0 + la0 * B[b, 0, q] + mb0 * B[a, 0, q]
                        + gg * N[0, q] + gz)
                k01 += (A[a, 0, q] * xb1 - A[b, 0, q] * xa1 + la0 * B[b, 1, q] + mb0 * B[a, 1, q]
                        + gg * N[1, q])
                k10 += (A[a, 1, q] * xb0 - A[b, 1, q] * xa0 + la1 * B[b, 0, q] + mb1 * B[a, 0, q]
                        + gg * N[2, q])
                k11 += (A[a, 1, q] * xb1 - A[b, 1, q] * xa1 + la1 * B[b, 1, q] + mb1 * B[a, 1, q]
                        + gg * N[3, q] + gz)
            K[2 * a, 2 * b] = k00
            K[2 * a, 2 * b + 1] = k01
            K[2 * a + 1, 2 * b] = k10
            K[2 * a + 1, 2 * b + 1] = k11


@njit(cache=True, fastmath=FASTMATH)
def viscous_tangents(e_nv, ed_nv, conn_nv, G, wdet, damping_law, params, out_de, out_ded):
    """∂Q_v/∂e into out_de and ∂Q_v/∂ė (symmetric) into out_ded, each (ne, 2na, 2na), dof 2a + i."""
    ne, nq, na = _check(e_nv, ed_nv, conn_nv, G, wdet, damping_law)
    nqp = ((nq + LANES - 1) // LANES) * LANES
    ee = np.empty((na, 2))
    ed = np.empty((na, 2))
    X = np.zeros((na, 2, nqp))
    Y = np.zeros((na, 2, nqp))
    A = np.zeros((na, 2, nqp))
    B = np.zeros((na, 2, nqp))
    Z = np.zeros((na, 2, nqp))
    N = np.zeros((4, nqp))
    M = np.zeros((3, nqp))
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
