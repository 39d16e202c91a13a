"""The physical-state kernel (kernels.inversion): principal stretches against an eigensolver,
det J, and the element of each extreme, on a hand-made block."""

import numpy as np
import pytest

from ancf_petsc.kernels.inversion import extremes, principal_squares2, principal_squares3
from ancf_petsc.materials.invariants import right_cauchy_green


def random_J(rng, n):
    return np.eye(3) + 0.6 * rng.standard_normal((n, 3, 3))


def test_principal_squares3_match_an_eigensolver():
    rng = np.random.default_rng(7)
    cases = list(random_J(rng, 200)) + [np.eye(3), np.diag([2.0, 2.0, 0.5]),
                                          np.diag([1.0, 3.0, 3.0]), 5.0 * np.eye(3)]
    for J in cases:
        lo, hi = principal_squares3(right_cauchy_green(tuple(J.ravel())))
        w = np.linalg.eigvalsh(J.T @ J)
        # the trigonometric solution loses half the digits at a double eigenvalue (acos near
        # ±1): ~1e-8 relative, ample for a guard
        assert lo == pytest.approx(w[0], rel=1e-7, abs=1e-12)
        assert hi == pytest.approx(w[-1], rel=1e-7, abs=1e-12)


def test_the_screen_finds_every_point_out_of_range():
    """Random deformations, one point per element: the element of the smallest and largest
    stretch among those out of [0.8, 1.25] is the eigensolver's."""
    rng = np.random.default_rng(9)
    Js = np.eye(3) + 0.15 * rng.standard_normal((300, 3, 3))
    e_nv, conn, G = block(Js[:, None])
    for el, J in enumerate(Js):
        e_nv[3 * el:3 * el + 3] = J.T
    lam = np.sqrt(np.linalg.eigvalsh(np.einsum("nki,nkj->nij", Js, Js)))
    _, (lo, el_lo), (hi, el_hi) = extremes(e_nv, conn, G, (0.8, 1.25))
    assert lam[:, 0].min() < 0.8 and lam[:, -1].max() > 1.25
    assert (el_lo, el_hi) == (lam[:, 0].argmin(), lam[:, -1].argmax())
    assert (lo, hi) == (pytest.approx(lam[:, 0].min()), pytest.approx(lam[:, -1].max()))


def test_principal_squares2_match_an_eigensolver():
    rng = np.random.default_rng(8)
    for J in list(np.eye(2) + 0.6 * rng.standard_normal((100, 2, 2))) + [np.eye(2)]:
        lo, hi = principal_squares2(*J.ravel())
        w = np.linalg.eigvalsh(J.T @ J)
        assert (lo, hi) == pytest.approx((w[0], w[-1]), rel=1e-12, abs=1e-14)


def block(Js):
    """A block of one-node 'elements' whose J at its points are Js (e_a = rows of J, G = I)."""
    ne, nq = Js.shape[:2]
    G = np.zeros((ne, nq, 3, 3))
    G[:, :, np.arange(3), np.arange(3)] = 1.0     # J = Σ_a e_a ⊗ G_a with G_a = unit vector a
    e_nv = np.zeros((ne * 3, 3))
    conn = np.arange(ne * 3).reshape(ne, 3)
    return e_nv, conn, G


def test_extremes_name_the_element_of_each_extreme():
    # three elements, one point each: the same J at every point of an element
    Js = np.array([np.diag([1.0, 1.0, 1.0]), np.diag([2.5, 1.0, 1.0]),
                   np.diag([1.0, 0.4, 1.0])])[:, None]
    e_nv, conn, G = block(Js)
    for el, J in enumerate(Js[:, 0]):
        e_nv[3 * el:3 * el + 3] = J.T                # e_a = column a of J
    (d, el_d), (lo, el_lo), (hi, el_hi) = extremes(e_nv, conn, G, (0.5, 2.0))
    assert (d, el_d) == (pytest.approx(0.4), 2)
    assert (lo, el_lo) == (pytest.approx(0.4), 2) and (hi, el_hi) == (pytest.approx(2.5), 1)
    # a range that holds every point: Gershgorin's discs screen them all out
    _, (lo, el_lo), (hi, el_hi) = extremes(e_nv, conn, G, (0.3, 3.0))
    assert (lo, el_lo, hi, el_hi) == (np.inf, -1, -np.inf, -1)
    _, (lo, el_lo), (hi, el_hi) = extremes(e_nv, conn, G)         # no range: det J only
    assert (lo, el_lo, hi, el_hi) == (np.inf, -1, -np.inf, -1)
    # an inverted element (det J < 0) and NaN coordinates
    e_nv[0] = [-1.0, 0.0, 0.0]
    assert extremes(e_nv, conn, G)[0] == (-1.0, 0)
    e_nv[4, 1] = np.nan
    d, el = extremes(e_nv, conn, G)[0]
    assert np.isnan(d) and el == 1
