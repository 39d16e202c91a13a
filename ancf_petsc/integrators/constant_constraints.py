"""The TLISMNI inner loop for constant affine constraints on one rank (a lean special case).

When every constraint equation is affine with constant coefficients, C = B q − c (pins,
spherical joints, sliders and rigid attachments to ground: the §8.4 pendulum), C_q = B is
constant and so are all the small matrices of the replicated algebra
(:mod:`.replicated_algebra`): the dependent block C_qd, its inverse, Y = M⁻¹C_qᵀ and the
Schur complement S = C_q Y. Then one evaluation of eqs. 18, 19, 17 is

* eq. 18: C = B q − c; q_d ← q_d − C_qd⁻¹ C (one Newton step is exact for an affine C;
  ‖C‖∞ is checked once more against the tolerance);
* eq. 19: q̇_d = −C_qd⁻¹ B_i q̇_i (C_t = 0);
* eq. 17: z = M⁻¹Q (one solve with the stored factor of M), λ = S⁻¹ B z (Q_c = 0),
  q̈ = z − Y λ;

a handful of dense m × n products on owned arrays and one residual. The class holds those
matrices (B over the owned free coordinates with the eliminated ones folded into c) for the
current partition; the core uses it on a single rank, where no reduction is needed, and
keeps the general path (the same algebra, written for any number of ranks) otherwise.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

__all__ = ["ConstantConstraints", "positions_velocities", "accelerations"]


@njit(cache=True)
def positions_velocities(qg, vg, q, v, B, c, Bd_inv, dep, indep, tol_rel, max_iter):
    """Eqs. 18 and 19 for constant affine constraints C = B q − c: q from the guess qg (its
    independent entries kept), v from the independent entries of vg. Returns (converged,
    Newton iterations, ‖C‖∞); the Newton iteration stops at ‖C‖∞ ≤ tol_rel·max(1, ‖qg‖∞)."""
    n, m = q.size, c.size
    scale = 1.0
    for k in range(n):
        q[k] = qg[k]
        if abs(qg[k]) > scale:
            scale = abs(qg[k])
    C = np.empty(m)
    it = 0
    cn = 0.0
    while True:
        cn = 0.0
        for r in range(m):
            acc = -c[r]
            for k in range(n):
                acc += B[r, k] * q[k]
            C[r] = acc
            if not abs(acc) <= cn:                      # NaN propagates as "not <="
                cn = abs(acc) if acc == acc else np.inf
        if cn <= tol_rel * scale:
            break
        if it >= max_iter or not np.isfinite(cn):
            return False, it, cn
        for a in range(dep.size):
            d = 0.0
            for r in range(m):
                d += Bd_inv[a, r] * C[r]
            q[dep[a]] -= d
        it += 1
    for k in range(n):
        v[k] = vg[k] * indep[k]
    for r in range(m):
        acc = 0.0
        for k in range(n):
            acc += B[r, k] * v[k]
        C[r] = acc
    for a in range(dep.size):
        d = 0.0
        for r in range(m):
            d += Bd_inv[a, r] * C[r]
        v[dep[a]] = -d
    return True, it, cn


@njit(cache=True)
def accelerations(f, z, B, T, S_inv, lam):
    """Eq. 17 by the Schur complement: on entry z = M⁻¹R (R = −Q, from the stored factor of
    M), on exit z = q̈ = −M⁻¹R − T B (−M⁻¹R) and lam = S⁻¹ B (−M⁻¹R). Returns False if the
    forces R or the result are not finite."""
    n, m = z.size, lam.size
    ok = True
    for k in range(n):
        if not np.isfinite(f[k]):
            ok = False
        z[k] = -z[k]
    r = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += B[i, k] * z[k]
        r[i] = acc
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += S_inv[i, j] * r[j]
        lam[i] = acc
    for k in range(n):
        acc = z[k]
        for j in range(m):
            acc -= T[k, j] * r[j]
        z[k] = acc
        if not np.isfinite(acc):
            ok = False
    return ok


class ConstantConstraints:
    """Dense constant matrices of the inner loop for ``cs`` (a ConstraintSet with constant
    C_q, one rank) and the dependent mask of the current partition."""

    def __init__(self, cs, dep_mask: np.ndarray, mass):
        m, n = cs.m, cs.n
        i, j, v = cs.cq_triples()
        B = np.zeros((m, n))
        np.add.at(B, (i, j), v)
        # c: constraint values at q = 0 with the eliminated coordinates at their values
        qn0 = np.zeros(cs.need.size)
        self.c = -cs.c_values(0.0, qn0).copy()
        self.B = B
        self.dep = np.flatnonzero(dep_mask)
        self.indep = (~dep_mask).astype(float)
        Bd = B[:, self.dep]
        self.Bd_inv = np.linalg.inv(Bd)
        # Y = M⁻¹ Bᵀ with the stored factor of M, S = B Y, T = Y S⁻¹ (q̈ = z − T B z)
        Y = np.empty((n, m))
        if m:
            from petsc4py import PETSc
            Bt = PETSc.Mat().createDense((n, m), array=np.asfortranarray(B.T.copy()),
                                         comm=PETSc.COMM_SELF)
            Yp = Bt.duplicate()
            if not mass.factored():
                raise np.linalg.LinAlgError(f"mass matrix: {mass.failure}")
            mass.ksp.matSolve(Bt, Yp)
            Y[:] = Yp.getDenseArray(readonly=True)
            Bt.destroy()
            Yp.destroy()
        if not np.all(np.isfinite(Y)):
            raise np.linalg.LinAlgError("M^-1 C_q^T is not finite: the mass matrix is singular")
        S = B @ Y
        self.S_inv = scipy.linalg.inv(S)
        self.T = np.ascontiguousarray(Y @ self.S_inv)
        self.B = np.ascontiguousarray(self.B)
        self.Bd_inv = np.ascontiguousarray(self.Bd_inv)
        self.dep = self.dep.astype(np.int64)

    def positions(self, q: np.ndarray, tol_scaled: float, max_iter: int):
        """Eq. 18 in place on the owned coordinates q; returns (converged, iterations, ‖C‖∞)."""
        it = 0
        while True:
            C = self.B @ q - self.c
            cn = float(np.abs(C).max(initial=0.0))
            if not np.isfinite(cn):
                return False, it, cn
            if cn <= tol_scaled:
                return True, it, cn
            if it >= max_iter:
                return False, it, cn
            q[self.dep] -= self.Bd_inv @ C
            it += 1

    def velocities(self, v: np.ndarray, v_guess: np.ndarray):
        """Eq. 19 into v from the independent entries of v_guess."""
        np.multiply(v_guess, self.indep, out=v)
        v[self.dep] = -(self.Bd_inv @ (self.B @ v))

    def accelerations(self, z: np.ndarray) -> np.ndarray:
        """Eq. 17 in place: z = M⁻¹Q on entry, q̈ on exit; returns λ."""
        r = self.B @ z
        z -= self.T @ r
        return self.S_inv @ r
