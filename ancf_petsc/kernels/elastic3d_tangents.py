"""Closed-form tangents K = ∂Q_int/∂e of the 3D elastic kernels (`elastic3d`; DESIGN §3).

St. Venant–Kirchhoff has its own block kernel (:func:`hooke_tangents`); every other law of the
table takes :func:`closed_form_tangents`, the tangent in the tensor basis of the law's
coefficients (a₁, …, a₆) (`materials.laws`), with only the terms its `TANGENT_LEVEL` needs.
Both equal the generic Voigt path `elastic3d.internal_tangents_voigt` to round-off. Data layout
as `elastic3d`: e_nv (n_vectors, 3), conn_nv (ne, na), G (ne, nq, na, 3), wdet (ne, nq), element
dof 3a + i; out (ne, 3na, 3na).
"""

import numpy as np
from numba import njit

from ..jit import FASTMATH, LANES
from ..materials import hooke
from ..materials.invariants import det3, right_cauchy_green
from .dispatch import TANGENT_LEVEL, law_point
from .points import check3, gather3, green_lagrange3, jacobian3

__all__ = ["hooke_tangents", "closed_form_tangents", "symmetrize_blocks"]

# Row-major 3×3 point matrices in P of `closed_form_tangents` (rows 9m … 9m + 8) and the
# vector tables X_a = X G_a in T (rows 3m … 3m + 2), in this order: the first three are used
# by every law, F and U unless a₁ = a₂ = a₅ = 0, M only if a₆ ≠ 0.
_P_H = 0           # J⁻ᵀ            -> H_a = J⁻ᵀ G_a
_P_S = 9           # w S            -> w S G_a
_P_V = 18          # c₃ J⁻ᵀ + c₅ J + c₆ J C   -> V_a
_P_F = 27          # J              -> F_a = J G_a
_P_U = 36          # c₁ J + c₅ J⁻ᵀ  -> U_a
_P_N = 45          # J C            -> M_a = J C G_a
_T_H = 0
_T_S = 3
_T_V = 6
_T_F = 9
_T_U = 12
_T_M = 15


@njit(cache=True, inline="always")
def _put3x3(P, r, q, x00, x01, x02, x10, x11, x12, x20, x21, x22):
    P[r, q] = x00
    P[r + 1, q] = x01
    P[r + 2, q] = x02
    P[r + 3, q] = x10
    P[r + 4, q] = x11
    P[r + 5, q] = x12
    P[r + 6, q] = x20
    P[r + 7, q] = x21
    P[r + 8, q] = x22


@njit(cache=True, fastmath=FASTMATH)
def hooke_tangents(e_nv, conn_nv, G, wdet, lam, mu, out):
    """Closed-form St. Venant–Kirchhoff tangent, per block pair (a, b), F_a = J G_a:

        K_ab = Σ_q wdet [λ F_a F_bᵀ + μ ((G_a·G_b) J Jᵀ + F_b F_aᵀ) + (G_aᵀ S G_b) I₃],

    from δQ_a = δJ S G_a + J δS G_a with δS = λ tr(δε) I + 2μ δε. Two passes per element:
    (1) per point J, S and the point-major tables G_a, F_a, w S G_a, w μ J Jᵀ, w λ, w μ;
    (2) for each pair b ≥ a a register reduction over the points (SIMD over q). K_ba = K_abᵀ.
    """
    ne, nq, na = check3(e_nv, conn_nv, G, wdet)
    nqp = ((nq + LANES - 1) // LANES) * LANES
    ee = np.empty((na, 3))
    Gt = np.zeros((na, 3, nqp))      # padding columns stay zero: they add nothing
    Ft = np.zeros((na, 3, nqp))
    SGt = np.zeros((na, 3, nqp))
    BB = np.zeros((6, nqp))          # w μ J Jᵀ in Voigt order (00, 11, 22, 01, 02, 12)
    WL = np.zeros(nqp)
    WM = np.zeros(nqp)
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            J = jacobian3(ee, G, el, q, na)
            s11, s22, s33, s12, s13, s23 = hooke.pk2_stress(green_lagrange3(J), lam, mu)
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
            w = wdet[el, q]
            wm = w * mu
            WL[q] = w * lam
            WM[q] = wm
            BB[0, q] = wm * (j00 * j00 + j01 * j01 + j02 * j02)
            BB[1, q] = wm * (j10 * j10 + j11 * j11 + j12 * j12)
            BB[2, q] = wm * (j20 * j20 + j21 * j21 + j22 * j22)
            BB[3, q] = wm * (j00 * j10 + j01 * j11 + j02 * j12)
            BB[4, q] = wm * (j00 * j20 + j01 * j21 + j02 * j22)
            BB[5, q] = wm * (j10 * j20 + j11 * j21 + j12 * j22)
            for a in range(na):
                g0 = G[el, q, a, 0]
                g1 = G[el, q, a, 1]
                g2 = G[el, q, a, 2]
                Gt[a, 0, q] = g0
                Gt[a, 1, q] = g1
                Gt[a, 2, q] = g2
                Ft[a, 0, q] = j00 * g0 + j01 * g1 + j02 * g2
                Ft[a, 1, q] = j10 * g0 + j11 * g1 + j12 * g2
                Ft[a, 2, q] = j20 * g0 + j21 * g1 + j22 * g2
                SGt[a, 0, q] = w * (s11 * g0 + s12 * g1 + s13 * g2)
                SGt[a, 1, q] = w * (s12 * g0 + s22 * g1 + s23 * g2)
                SGt[a, 2, q] = w * (s13 * g0 + s23 * g1 + s33 * g2)
        K = out[el]
        for a in range(na):
            for b in range(a, na):
                k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
                for q in range(nqp):
                    ga0 = Gt[a, 0, q]
                    ga1 = Gt[a, 1, q]
                    ga2 = Gt[a, 2, q]
                    fa0 = Ft[a, 0, q]
                    fa1 = Ft[a, 1, q]
                    fa2 = Ft[a, 2, q]
                    fb0 = Ft[b, 0, q]
                    fb1 = Ft[b, 1, q]
                    fb2 = Ft[b, 2, q]
                    gg = ga0 * Gt[b, 0, q] + ga1 * Gt[b, 1, q] + ga2 * Gt[b, 2, q]
                    gsg = ga0 * SGt[b, 0, q] + ga1 * SGt[b, 1, q] + ga2 * SGt[b, 2, q]
                    wl = WL[q]
                    wm = WM[q]
                    la0 = wl * fa0
                    la1 = wl * fa1
                    la2 = wl * fa2
                    mb0 = wm * fb0
                    mb1 = wm * fb1
                    mb2 = wm * fb2
                    b01 = BB[3, q]
                    b02 = BB[4, q]
                    b12 = BB[5, q]
                    k00 += la0 * fb0 + mb0 * fa0 + gg * BB[0, q] + gsg
                    k01 += la0 * fb1 + mb0 * fa1 + gg * b01
                    k02 += la0 * fb2 + mb0 * fa2 + gg * b02
                    k10 += la1 * fb0 + mb1 * fa0 + gg * b01
                    k11 += la1 * fb1 + mb1 * fa1 + gg * BB[1, q] + gsg
                    k12 += la1 * fb2 + mb1 * fa2 + gg * b12
                    k20 += la2 * fb0 + mb2 * fa0 + gg * b02
                    k21 += la2 * fb1 + mb2 * fa1 + gg * b12
                    k22 += la2 * fb2 + mb2 * fa2 + gg * BB[2, q] + gsg
                ra = 3 * a
                cb = 3 * b
                K[ra, cb] = k00
                K[ra, cb + 1] = k01
                K[ra, cb + 2] = k02
                K[ra + 1, cb] = k10
                K[ra + 1, cb + 1] = k11
                K[ra + 1, cb + 2] = k12
                K[ra + 2, cb] = k20
                K[ra + 2, cb + 1] = k21
                K[ra + 2, cb + 2] = k22
        symmetrize_blocks(K, na)


@njit(cache=True, inline="always")
def symmetrize_blocks(K, na):
    """Fill the lower block triangle from the upper one: K_ba = K_abᵀ for b > a."""
    for a in range(na):
        for b in range(a + 1, na):
            for i in range(3):
                for j in range(3):
                    K[3 * b + j, 3 * a + i] = K[3 * a + i, 3 * b + j]


@njit(cache=True, inline="always")
def _closed_form_pairs(Gt, T, CC, BB, na, nqp, K, has_f, has_i, has_m):
    """Pass 2 of `closed_form_tangents`: K_ab for all b ≥ a, a register reduction over the
    (padded) points per pair. has_f / has_i / has_m are literal flags at every call site
    (constant-folded after inlining): whether the F_a U_bᵀ term (a₁, a₅), the 𝕀 terms (a₂) and
    the M_a (c₆ H_b)ᵀ term (a₆) can be non-zero, so that each law runs only its own terms."""
    for a in range(na):
        for b in range(a, na):
            k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
            for q in range(nqp):
                ha0 = T[a, _T_H, q]
                ha1 = T[a, _T_H + 1, q]
                ha2 = T[a, _T_H + 2, q]
                hb0 = T[b, _T_H, q]
                hb1 = T[b, _T_H + 1, q]
                hb2 = T[b, _T_H + 2, q]
                vb0 = T[b, _T_V, q]
                vb1 = T[b, _T_V + 1, q]
                vb2 = T[b, _T_V + 2, q]
                c4 = CC[1, q]
                pa0 = c4 * ha0
                pa1 = c4 * ha1
                pa2 = c4 * ha2
                # scalar multiple of I₃: G_a·(w S G_b) + c₄ H_a·H_b
                s = (Gt[a, 0, q] * T[b, _T_S, q] + Gt[a, 1, q] * T[b, _T_S + 1, q]
                     + Gt[a, 2, q] * T[b, _T_S + 2, q] + pa0 * hb0 + pa1 * hb1 + pa2 * hb2)
                # H_a V_bᵀ + H_b (c₄ H_a)ᵀ
                k00 += ha0 * vb0 + hb0 * pa0 + s
                k01 += ha0 * vb1 + hb0 * pa1
                k02 += ha0 * vb2 + hb0 * pa2
                k10 += ha1 * vb0 + hb1 * pa0
                k11 += ha1 * vb1 + hb1 * pa1 + s
                k12 += ha1 * vb2 + hb1 * pa2
                k20 += ha2 * vb0 + hb2 * pa0
                k21 += ha2 * vb1 + hb2 * pa1
                k22 += ha2 * vb2 + hb2 * pa2 + s
                if has_f:
                    # F_a U_bᵀ
                    fa0 = T[a, _T_F, q]
                    fa1 = T[a, _T_F + 1, q]
                    fa2 = T[a, _T_F + 2, q]
                    ub0 = T[b, _T_U, q]
                    ub1 = T[b, _T_U + 1, q]
                    ub2 = T[b, _T_U + 2, q]
                    k00 += fa0 * ub0
                    k01 += fa0 * ub1
                    k02 += fa0 * ub2
                    k10 += fa1 * ub0
                    k11 += fa1 * ub1
                    k12 += fa1 * ub2
                    k20 += fa2 * ub0
                    k21 += fa2 * ub1
                    k22 += fa2 * ub2
                if has_i:
                    # F_b (c₂ F_a)ᵀ + (G_a·G_b) c₂ J Jᵀ
                    c2 = CC[0, q]
                    ea0 = c2 * T[a, _T_F, q]
                    ea1 = c2 * T[a, _T_F + 1, q]
                    ea2 = c2 * T[a, _T_F + 2, q]
                    fb0 = T[b, _T_F, q]
                    fb1 = T[b, _T_F + 1, q]
                    fb2 = T[b, _T_F + 2, q]
                    gg = (Gt[a, 0, q] * Gt[b, 0, q] + Gt[a, 1, q] * Gt[b, 1, q]
                          + Gt[a, 2, q] * Gt[b, 2, q])
                    b01 = gg * BB[3, q]
                    b02 = gg * BB[4, q]
                    b12 = gg * BB[5, q]
                    k00 += fb0 * ea0 + gg * BB[0, q]
                    k01 += fb0 * ea1 + b01
                    k02 += fb0 * ea2 + b02
                    k10 += fb1 * ea0 + b01
                    k11 += fb1 * ea1 + gg * BB[1, q]
                    k12 += fb1 * ea2 + b12
                    k20 += fb2 * ea0 + b02
                    k21 += fb2 * ea1 + b12
                    k22 += fb2 * ea2 + gg * BB[2, q]
                if has_m:
                    # M_a (c₆ H_b)ᵀ
                    c6 = CC[2, q]
                    ma0 = T[a, _T_M, q]
                    ma1 = T[a, _T_M + 1, q]
                    ma2 = T[a, _T_M + 2, q]
                    wb0 = c6 * hb0
                    wb1 = c6 * hb1
                    wb2 = c6 * hb2
                    k00 += ma0 * wb0
                    k01 += ma0 * wb1
                    k02 += ma0 * wb2
                    k10 += ma1 * wb0
                    k11 += ma1 * wb1
                    k12 += ma1 * wb2
                    k20 += ma2 * wb0
                    k21 += ma2 * wb1
                    k22 += ma2 * wb2
            ra = 3 * a
            cb = 3 * b
            K[ra, cb] = k00
            K[ra, cb + 1] = k01
            K[ra, cb + 2] = k02
            K[ra + 1, cb] = k10
            K[ra + 1, cb + 1] = k11
            K[ra + 1, cb + 2] = k12
            K[ra + 2, cb] = k20
            K[ra + 2, cb + 1] = k21
            K[ra + 2, cb + 2] = k22


@njit(cache=True, fastmath=FASTMATH)
def closed_form_tangents(e_nv, conn_nv, G, wdet, law, params, out):
    """Closed-form tangent of any law with ℂ in the basis of its coefficients a₁ … a₆.

    With δJ = v ⊗ G_a, δE_a(v) = sym(Jᵀv ⊗ G_a), and for a symmetric A, A : δE_a(v) =
    v·(J A G_a); hence with F_a = J G_a, H_a = J C⁻¹ G_a = J⁻ᵀ G_a, M_a = J C G_a = J Jᵀ F_a:

        I⊗I              → F_a F_bᵀ                     C⁻¹⊗C⁻¹          → H_a H_bᵀ
        𝕀                → ½((G_a·G_b) J Jᵀ + F_b F_aᵀ)  𝕀_{C⁻¹}          → ½((H_a·H_b) I₃ + H_b H_aᵀ)
        I⊗C⁻¹ + C⁻¹⊗I    → F_a H_bᵀ + H_a F_bᵀ          C⊗C⁻¹ + C⁻¹⊗C    → M_a H_bᵀ + H_a M_bᵀ

    (δE_a : 𝕀_{C⁻¹} : δE_b = tr(C⁻¹ δE_a C⁻¹ δE_b) and J C⁻¹ Jᵀ = I₃). With the weighted
    point coefficients c₁ = w a₁, c₂ = ½ w a₂, c₃ = w a₃, c₄ = ½ w a₄, c₅ = w a₅, c₆ = w a₆
    and the point tables U_b = c₁ F_b + c₅ H_b, V_b = c₃ H_b + c₅ F_b + c₆ M_b:

        K_ab = Σ_q [F_a U_bᵀ + H_a V_bᵀ + M_a (c₆ H_b)ᵀ + F_b (c₂ F_a)ᵀ + H_b (c₄ H_a)ᵀ
                    + (G_a·G_b) c₂ J Jᵀ + (G_a·w S G_b + c₄ H_a·H_b) I₃],

    equal to Σ_q w [B_aᵀ D B_b + (G_aᵀ S G_b) I₃] of `internal_tangents_voigt` to round-off.
    Same two passes as `hooke_tangents`: (1) point-major tables — J at all points, the law
    at each point giving the 3×3 point matrices J⁻ᵀ, w S, V, J, U, J C (U, V as matrices acting
    on G_a), then X_a = X G_a for every vector a, SIMD over q; (2) per pair b ≥ a a register
    reduction over the points (SIMD over q) with only the terms the law can have
    (`_closed_form_pairs`). Needs det J ≠ 0 (as the hyperelastic laws themselves do).
    """
    ne, nq, na = check3(e_nv, conn_nv, G, wdet)
    nqp = ((nq + LANES - 1) // LANES) * LANES
    # tables needed by the law: H, w S G, V always; F, U unless a₁ = a₂ = a₅ = 0; M if a₆ ≠ 0
    level = TANGENT_LEVEL[law] if 0 <= law < TANGENT_LEVEL.shape[0] else 3
    n_mat = 3 if level == 0 else (6 if level == 3 else 5)
    ee = np.empty((na, 3))
    # Point-major tables. Padding columns q ≥ nq have G_a = 0, and the point matrices there
    # stay zero (J from G, the others never written): every table entry there is zero.
    Gt = np.zeros((na, 3, nqp))
    T = np.zeros((na, 18, nqp))      # X_a = X G_a for the six matrices of P (3 rows each)
    P = np.zeros((54, nqp))          # per point, row-major 3×3: J⁻ᵀ, w S, V, J, U, J C
    CC = np.zeros((3, nqp))          # c₂, c₄, c₆
    BB = np.zeros((6, nqp))          # c₂ J Jᵀ in Voigt order (00, 11, 22, 01, 02, 12)
    for el in range(ne):
        gather3(e_nv, conn_nv, el, na, ee)
        for q in range(nq):
            for a in range(na):
                Gt[a, 0, q] = G[el, q, a, 0]
                Gt[a, 1, q] = G[el, q, a, 1]
                Gt[a, 2, q] = G[el, q, a, 2]
        # J = Σ_a e_a ⊗ G_a at all points, SIMD over q. Every vectorized loop here stores a
        # single row: LLVM does not vectorize two stores into rows of one array (runtime
        # distance), it falls back to scalar code ~20× slower.
        for k in range(9):
            i = k // 3
            c = k - 3 * i
            r = _P_F + k
            for q in range(nqp):
                P[r, q] = 0.0
            for a in range(na):
                x = ee[a, i]
                for q in range(nqp):
                    P[r, q] += x * Gt[a, c, q]
        # the law at each point (scalar)
        for q in range(nq):
            J = (P[_P_F, q], P[_P_F + 1, q], P[_P_F + 2, q], P[_P_F + 3, q], P[_P_F + 4, q],
                 P[_P_F + 5, q], P[_P_F + 6, q], P[_P_F + 7, q], P[_P_F + 8, q])
            _, S, a = law_point(law, params, right_cauchy_green(J), det3(J))
            s11, s22, s33, s12, s13, s23 = S
            a1, a2, a3, a4, a5, a6 = a
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
            w = wdet[el, q]
            c1 = w * a1
            c2 = 0.5 * w * a2
            c3 = w * a3
            c5 = w * a5
            c6 = w * a6
            CC[0, q] = c2
            CC[1, q] = 0.5 * w * a4
            CC[2, q] = c6
            # J Jᵀ
            b00 = j00 * j00 + j01 * j01 + j02 * j02
            b11 = j10 * j10 + j11 * j11 + j12 * j12
            b22 = j20 * j20 + j21 * j21 + j22 * j22
            b01 = j00 * j10 + j01 * j11 + j02 * j12
            b02 = j00 * j20 + j01 * j21 + j02 * j22
            b12 = j10 * j20 + j11 * j21 + j12 * j22
            BB[0, q] = c2 * b00
            BB[1, q] = c2 * b11
            BB[2, q] = c2 * b22
            BB[3, q] = c2 * b01
            BB[4, q] = c2 * b02
            BB[5, q] = c2 * b12
            # J⁻ᵀ = cof(J)/det J
            r = 1.0 / det3(J)
            t00 = (j11 * j22 - j12 * j21) * r
            t01 = (j12 * j20 - j10 * j22) * r
            t02 = (j10 * j21 - j11 * j20) * r
            t10 = (j02 * j21 - j01 * j22) * r
            t11 = (j00 * j22 - j02 * j20) * r
            t12 = (j01 * j20 - j00 * j21) * r
            t20 = (j01 * j12 - j02 * j11) * r
            t21 = (j02 * j10 - j00 * j12) * r
            t22 = (j00 * j11 - j01 * j10) * r
            # J C = (J Jᵀ) J
            n00 = b00 * j00 + b01 * j10 + b02 * j20
            n01 = b00 * j01 + b01 * j11 + b02 * j21
            n02 = b00 * j02 + b01 * j12 + b02 * j22
            n10 = b01 * j00 + b11 * j10 + b12 * j20
            n11 = b01 * j01 + b11 * j11 + b12 * j21
            n12 = b01 * j02 + b11 * j12 + b12 * j22
            n20 = b02 * j00 + b12 * j10 + b22 * j20
            n21 = b02 * j01 + b12 * j11 + b22 * j21
            n22 = b02 * j02 + b12 * j12 + b22 * j22
            _put3x3(P, _P_H, q, t00, t01, t02, t10, t11, t12, t20, t21, t22)
            _put3x3(P, _P_S, q, w * s11, w * s12, w * s13, w * s12, w * s22, w * s23,
                    w * s13, w * s23, w * s33)
            # V = c₃ J⁻ᵀ + c₅ J + c₆ J C, U = c₁ J + c₅ J⁻ᵀ
            _put3x3(P, _P_V, q,
                    c3 * t00 + c5 * j00 + c6 * n00, c3 * t01 + c5 * j01 + c6 * n01,
                    c3 * t02 + c5 * j02 + c6 * n02, c3 * t10 + c5 * j10 + c6 * n10,
                    c3 * t11 + c5 * j11 + c6 * n11, c3 * t12 + c5 * j12 + c6 * n12,
                    c3 * t20 + c5 * j20 + c6 * n20, c3 * t21 + c5 * j21 + c6 * n21,
                    c3 * t22 + c5 * j22 + c6 * n22)
            _put3x3(P, _P_U, q, c1 * j00 + c5 * t00, c1 * j01 + c5 * t01, c1 * j02 + c5 * t02,
                    c1 * j10 + c5 * t10, c1 * j11 + c5 * t11, c1 * j12 + c5 * t12,
                    c1 * j20 + c5 * t20, c1 * j21 + c5 * t21, c1 * j22 + c5 * t22)
            _put3x3(P, _P_N, q, n00, n01, n02, n10, n11, n12, n20, n21, n22)
        # the per-vector tables X_a = X G_a, SIMD over q (one stored row per loop, as above)
        for k in range(3 * n_mat):
            r = 3 * k
            for a in range(na):
                for q in range(nqp):
                    T[a, k, q] = (P[r, q] * Gt[a, 0, q] + P[r + 1, q] * Gt[a, 1, q]
                                  + P[r + 2, q] * Gt[a, 2, q])
        K = out[el]
        if level == 0:              # a₁ = a₂ = a₅ = a₆ = 0
            _closed_form_pairs(Gt, T, CC, BB, na, nqp, K, False, False, False)
        elif level == 1:            # a₂ = a₆ = 0
            _closed_form_pairs(Gt, T, CC, BB, na, nqp, K, True, False, False)
        elif level == 2:            # a₆ = 0
            _closed_form_pairs(Gt, T, CC, BB, na, nqp, K, True, True, False)
        else:
            _closed_form_pairs(Gt, T, CC, BB, na, nqp, K, True, True, True)
        symmetrize_blocks(K, na)
