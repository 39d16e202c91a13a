"""Follower pressure on an ANCF plate face (DESIGN §3; Grossi & Shabana 2019, §8.3).

On the face z = z_f of the straight plate element, parametrized by (u, v) = (x, y), the current
face point is r(u, v) = S(u, v, z_f) e and the pressure force on the area element is
p (r_,u × r_,v) du dv: the current area vector, i.e. Nanson's n da = det J J⁻ᵀ N dA that
§8.3 of the paper writes with J and the unit normal, without needing J0 or J. The generalized
external force and its tangent are

    Q_a = σ p Σ_q w_q s_a(q) (r_,u × r_,v),
    ∂Q_a/∂e_b = σ p Σ_q w_q s_a(q) [∂_v s_b r_,u − ∂_u s_b r_,v]×,

with [m]× y = m × y. The element tangent is not symmetric (after assembly over a closed
surface it is: the load then derives from the potential −σ p V).

Direction: the force is σ p (r_,u × r_,v), and r_,u × r_,v points along +r_z for a
well-oriented element, so σ = +1 when the pressurized side is the −z side of the face (e.g.
inflation on the inner face z = −t/2 of the `plate_meshes` cylinder and tire, whose r_z is
the outward normal) and σ = −1 when it is the +z side.
Sign convention: Q_p is part of Q_ext in M ë = Q_ext − Q_int, so the residual R = Q_int − Q_ext
gets the Jacobian contribution −∂Q_p/∂e.
"""

import numpy as np
from numba import njit

from ..elements import plate
from ..elements.quadrature import box_rule
from ..jit import FASTMATH

__all__ = ["FACES", "face_data", "pressure_forces", "pressure_tangents"]

# face name -> z_f / t
FACES = {"inner": -0.5, "outer": 0.5, "mid": 0.0}


def face_data(sizes, thickness, face="inner", rule=(5, 5)):
    """Face quadrature data -> (S, dS_du, dS_dv (nqf, 16), weights (nqf,)).

    S = s_a at the face points, dS_du = ∂s_a/∂x, dS_dv = ∂s_a/∂y, weights include the a × b
    mapping. The integrand s_a (r_,u × r_,v) has degree ≤ 8 per direction for any current
    configuration, so the default 5 × 5 rule is exact. The data are shared by all elements of
    one call: sizes (2,) or (ne, 2) and thickness must be uniform (mesh generators produce
    uniform sizes; group elements by size otherwise).
    face: "inner" (z = −t/2), "outer" (z = +t/2), "mid" (z = 0), or a number z_f/t.
    """
    sizes = np.asarray(sizes, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(thickness, dtype=np.float64).reshape(-1)
    if np.ptp(sizes[:, 0]) > 1e-12 * sizes[0, 0] or np.ptp(sizes[:, 1]) > 1e-12 * sizes[0, 1] \
            or np.ptp(t) > 1e-12 * t[0]:
        raise ValueError("face_data needs uniform element sizes and thickness; group elements")
    a, b, t = sizes[0, 0], sizes[0, 1], t[0]
    zeta = FACES[face] if isinstance(face, str) else float(face)
    pts, w = box_rule(rule, (0.0, 0.0), (a, b))
    x, y, z = pts[:, 0], pts[:, 1], np.full(len(w), zeta * t)
    S = plate.shape_functions(x, y, z, a, b)
    g = plate.shape_gradients(x, y, z, a, b)
    return (np.ascontiguousarray(S), np.ascontiguousarray(g[:, :, 0]),
            np.ascontiguousarray(g[:, :, 1]), np.ascontiguousarray(w))


@njit(cache=True, inline="always")
def _check(e_nv, conn_nv, S, dS_du, dS_dv, weights):
    ne, na = conn_nv.shape[0], conn_nv.shape[1]
    nq = S.shape[0]
    if S.shape[1] != na or dS_du.shape[0] != nq or dS_du.shape[1] != na \
            or dS_dv.shape[0] != nq or dS_dv.shape[1] != na or weights.shape[0] != nq:
        raise ValueError("face data must be (nqf, na) with weights (nqf,), na = conn_nv.shape[1]")
    if e_nv.shape[1] != 3:
        raise ValueError("e_nv must be (n_vectors, 3)")
    return ne, nq, na


@njit(cache=True, inline="always")
def _tangents_at(ee, dS_du, dS_dv, q, na):
    """r_,u and r_,v at face point q as 3-tuples."""
    u0 = u1 = u2 = v0 = v1 = v2 = 0.0
    for a in range(na):
        du = dS_du[q, a]
        dv = dS_dv[q, a]
        u0 += du * ee[a, 0]
        u1 += du * ee[a, 1]
        u2 += du * ee[a, 2]
        v0 += dv * ee[a, 0]
        v1 += dv * ee[a, 1]
        v2 += dv * ee[a, 2]
    return u0, u1, u2, v0, v1, v2


@njit(cache=True, fastmath=FASTMATH)
def pressure_forces(e_nv, conn_nv, S, dS_du, dS_dv, weights, p, sign, out):
    """Q_p per element (ne, na, 3) into out: Q_a = σ p Σ_q w_q s_a (r_,u × r_,v)."""
    ne, nq, na = _check(e_nv, conn_nv, S, dS_du, dS_dv, weights)
    ee = np.empty((na, 3))
    sp = sign * p
    for el in range(ne):
        for a in range(na):
            k = conn_nv[el, a]
            ee[a, 0] = e_nv[k, 0]
            ee[a, 1] = e_nv[k, 1]
            ee[a, 2] = e_nv[k, 2]
            out[el, a, 0] = 0.0
            out[el, a, 1] = 0.0
            out[el, a, 2] = 0.0
        for q in range(nq):
            u0, u1, u2, v0, v1, v2 = _tangents_at(ee, dS_du, dS_dv, q, na)
            c = sp * weights[q]
            n0 = c * (u1 * v2 - u2 * v1)
            n1 = c * (u2 * v0 - u0 * v2)
            n2 = c * (u0 * v1 - u1 * v0)
            for a in range(na):
                s = S[q, a]
                out[el, a, 0] += s * n0
                out[el, a, 1] += s * n1
                out[el, a, 2] += s * n2


@njit(cache=True, fastmath=FASTMATH)
def pressure_tangents(e_nv, conn_nv, S, dS_du, dS_dv, weights, p, sign, out, accumulate=False):
    """∂Q_p/∂e per element (ne, 3na, 3na) into out (dof 3a + i), non-symmetric; with
    ``accumulate`` added to out instead.

    K_ab = [T_ab]× with T_ab = σ p Σ_q w_q s_a (∂_v s_b r_,u − ∂_u s_b r_,v).
    """
    ne, nq, na = _check(e_nv, conn_nv, S, dS_du, dS_dv, weights)
    ee = np.empty((na, 3))
    m = np.empty((na, 3))
    T = np.empty((na, na, 3))
    sp = sign * p
    for el in range(ne):
        for a in range(na):
            k = conn_nv[el, a]
            ee[a, 0] = e_nv[k, 0]
            ee[a, 1] = e_nv[k, 1]
            ee[a, 2] = e_nv[k, 2]
        T[:] = 0.0
        for q in range(nq):
            u0, u1, u2, v0, v1, v2 = _tangents_at(ee, dS_du, dS_dv, q, na)
            for b in range(na):
                du = dS_du[q, b]
                dv = dS_dv[q, b]
                m[b, 0] = dv * u0 - du * v0
                m[b, 1] = dv * u1 - du * v1
                m[b, 2] = dv * u2 - du * v2
            c = sp * weights[q]
            for a in range(na):
                cs = c * S[q, a]
                for b in range(na):
                    T[a, b, 0] += cs * m[b, 0]
                    T[a, b, 1] += cs * m[b, 1]
                    T[a, b, 2] += cs * m[b, 2]
        K = out[el]
        for a in range(na):
            for b in range(na):
                t0 = T[a, b, 0]
                t1 = T[a, b, 1]
                t2 = T[a, b, 2]
                r = 3 * a
                s = 3 * b
                if accumulate:                  # out += (no scratch matrices)
                    K[r, s + 1] -= t2
                    K[r, s + 2] += t1
                    K[r + 1, s] += t2
                    K[r + 1, s + 2] -= t0
                    K[r + 2, s] -= t1
                    K[r + 2, s + 1] += t0
                    continue
                K[r, s] = 0.0
                K[r, s + 1] = -t2
                K[r, s + 2] = t1
                K[r + 1, s] = t2
                K[r + 1, s + 1] = 0.0
                K[r + 1, s + 2] = -t0
                K[r + 2, s] = -t1
                K[r + 2, s + 1] = t0
                K[r + 2, s + 2] = 0.0
