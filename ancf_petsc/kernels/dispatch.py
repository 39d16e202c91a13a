"""The law dispatch of the elastic kernels, written once for both dimensions from the law table.

:func:`law_point` maps a kernel code (`materials.laws.FORMS`) to the law's pointwise function,
(W, S, a) = point(params, C, det J) (see `materials.laws`). The table fills :data:`SLOTS`
dispatch slots in code order; the slots beyond the table hold a placeholder that is never
reached (codes outside the table raise before the chain). With ``inline="always"`` every call
site compiles to a chain of integer compares around the inlined law, and what a call site does
not use of (W, S, a) is removed by the compiler: the force kernels evaluate only S.

A new law needs no change here while the table has fewer than :data:`SLOTS` codes (a test
checks the margin). :data:`TANGENT_LEVEL` gives, per code, the terms the closed-form tangent
needs (`materials.laws.tangent_level`).
"""

import numpy as np
from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)
from ..materials.laws import FORMS, tangent_level

__all__ = ["SLOTS", "N_LAWS", "TANGENT_LEVEL", "law_point"]

SLOTS = 16
"""Dispatch slots (kernel codes 0 … SLOTS − 1)."""

N_LAWS = len(FORMS)
if N_LAWS > SLOTS:
    raise ImportError(f"the law table has {N_LAWS} codes but the dispatch has {SLOTS} slots: "
                      "raise SLOTS and extend the chain in kernels/dispatch.py")

TANGENT_LEVEL = np.array([tangent_level(c) for c in range(N_LAWS)], dtype=np.int64)
"""Terms of the closed-form tangent per kernel code (0 … 3, `materials.laws.tangent_level`)."""


@njit(cache=True, inline="always")
def _vacant(params, C, detJ):
    """Placeholder of an empty slot (never called: `law_point` checks the code first)."""
    z = 0.0 * detJ
    return z, (z, z, z, z, z, z), (z, z, z, z, z, z)


(_P0, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8, _P9, _P10, _P11, _P12, _P13, _P14,
 _P15) = [form.point for _, form in FORMS] + [_vacant] * (SLOTS - N_LAWS)


@njit(cache=True, inline="always")
def law_point(law, params, C, detJ):
    """(W, S, a) of kernel code ``law`` at (C, det J): energy density, second Piola–Kirchhoff
    stress (Voigt 6-tuple) and tangent coefficients (a₁, …, a₆) (`materials.laws`)."""
    if law < 0 or law >= N_LAWS:
        raise ValueError("unknown material law code")
    if law == 0:
        return _P0(params, C, detJ)
    if law == 1:
        return _P1(params, C, detJ)
    if law == 2:
        return _P2(params, C, detJ)
    if law == 3:
        return _P3(params, C, detJ)
    if law == 4:
        return _P4(params, C, detJ)
    if law == 5:
        return _P5(params, C, detJ)
    if law == 6:
        return _P6(params, C, detJ)
    if law == 7:
        return _P7(params, C, detJ)
    if law == 8:
        return _P8(params, C, detJ)
    if law == 9:
        return _P9(params, C, detJ)
    if law == 10:
        return _P10(params, C, detJ)
    if law == 11:
        return _P11(params, C, detJ)
    if law == 12:
        return _P12(params, C, detJ)
    if law == 13:
        return _P13(params, C, detJ)
    if law == 14:
        return _P14(params, C, detJ)
    return _P15(params, C, detJ)
