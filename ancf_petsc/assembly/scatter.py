"""Numba gather/scatter between rank-local coordinate arrays and PETSc local forms."""

from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)


@njit(cache=True)
def gather_free(x_lf, e_fixed, free_ldofs, free_lf, out):
    """out = e_fixed; out[free_ldofs] = x_lf[free_lf]."""
    out[:] = e_fixed
    for k in range(free_ldofs.size):
        out[free_ldofs[k]] = x_lf[free_lf[k]]


@njit(cache=True)
def scatter_add(f_lf, lf_of_ldof, ldofs, values, scale=1.0):
    """f_lf[lf_of_ldof[ldofs[k]]] += scale · values[k], skipping fixed (negative) entries."""
    for k in range(ldofs.size):
        i = lf_of_ldof[ldofs[k]]
        if i >= 0:
            f_lf[i] += scale * values[k]
