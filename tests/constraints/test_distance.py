"""The distance joint (`constraints.distance`): node to node and node to ground, 2D and 3D,
with body-frame offsets: C at admissible configurations, C_q, C_t, Q_c (eq. 17) and the
Hessian against finite differences, C_q = ∂|d|/∂q at the solution, bad input."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ancf_petsc.constraints.distance import Distance
from ancf_petsc.constraints.reference_node import planar_rotation


def frame(rng, d):
    R = planar_rotation(rng.uniform(-np.pi, np.pi)) if d == 2 else \
        Rotation.random(random_state=rng).as_matrix()
    return R @ (np.eye(d) + 0.15 * rng.normal(size=(d, d)))      # ANCF-like: stretched


def node(r, A):
    return np.concatenate([r, A.T.ravel()])


def case(rng, d, ground):
    """(constraint, admissible(s) -> qs at distance L for a parameter s)."""
    L, u1, u2 = 0.7, rng.normal(size=d), rng.normal(size=d)
    if ground:
        p = rng.normal(size=d)
        c = Distance(3, L, d, u=(u1, None), ground=p)
    else:
        c = Distance((1, 4), L, d, u=(u1, u2))

    def admissible(s):
        n = rng.normal(size=d)
        n /= np.linalg.norm(n)
        A1 = frame(rng, d)
        x1 = rng.normal(size=d)
        q1 = node(x1 - A1 @ u1, A1)
        if ground:
            q1 = node(p + L * n - A1 @ u1, A1)
            return q1
        A2 = frame(rng, d)
        return np.concatenate([q1, node(x1 + L * n - A2 @ u2, A2)])
    return c, admissible


CASES = [pytest.param(d, g, id=f"{d}d-{'ground' if g else 'nodes'}") for d in (2, 3)
         for g in (True, False)]


@pytest.mark.parametrize("d,ground", CASES)
def test_admissible_configurations_and_unit_row(d, ground):
    rng = np.random.default_rng(1)
    c, adm = case(rng, d, ground)
    assert c.n_eq == 1 and c.n_sub == len(c.nodes) * d * (d + 1)
    h = 1e-6
    for s in range(4):
        q = adm(s)
        assert abs(c.C(q)[0]) < 1e-13
        # on the solution C_q is the gradient of the distance |d| itself (scaled by 1/(2L))
        dist = lambda x: np.linalg.norm(c.D @ x - c.p)
        g = np.array([(dist(q + h * e) - dist(q - h * e)) / (2 * h) for e in np.eye(c.n_sub)])
        assert np.abs(c.C_q(q)[0] - g).max() < 1e-8 * np.abs(g).max()
    assert abs(c.C(rng.normal(size=c.n_sub))[0]) > 1e-3


@pytest.mark.parametrize("d,ground", CASES)
def test_derivatives_against_finite_differences(d, ground):
    """C_q = ∂C/∂q, C_t = 0, C_q q̈ − Q_c = d²C/dt² along a trajectory, ∂²C/∂q² = hessians()."""
    rng = np.random.default_rng(2)
    c, _ = case(rng, d, ground)
    q, v, a = (rng.normal(size=c.n_sub) for _ in range(3))
    h = 1e-6
    J = np.array([(c.C(q + h * e) - c.C(q - h * e))[0] / (2 * h) for e in np.eye(c.n_sub)])
    assert np.abs(c.C_q(q)[0] - J).max() < 1e-7 * max(1.0, np.abs(J).max())
    assert np.array_equal(c.C_t(q, 0.3), [0.0])
    f = lambda s: c.C(q + v * s + 0.5 * a * s**2)[0]
    hh = 1e-3
    d2 = (-f(2 * hh) + 16 * f(hh) - 30 * f(0.0) + 16 * f(-hh) - f(-2 * hh)) / (12 * hh * hh)
    lhs = c.C_q(q)[0] @ a - c.Q_c(q, v)[0]
    assert abs(lhs - d2) < 1e-6 * max(1.0, abs(d2))
    (row, H), = c.hessians()
    Hfd = np.array([(c.C_q(q + h * e) - c.C_q(q - h * e))[0] / (2 * h) for e in np.eye(c.n_sub)])
    assert row == 0 and np.abs(H - Hfd.T).max() < 1e-7 * np.abs(H).max()
    assert np.allclose(H, H.T)


def test_bad_input():
    with pytest.raises(ValueError):
        Distance((1, 1), 1.0, 2)                       # same node twice
    with pytest.raises(ValueError):
        Distance(1, 0.0, 2, ground=[0.0, 0.0])         # zero length
    with pytest.raises(ValueError):
        Distance(1, 1.0, 3, ground=[0.0, 0.0])         # ground of the wrong dimension
    with pytest.raises(ValueError):
        Distance((1, 2), 1.0, 2, ground=[0.0, 0.0])    # two nodes and a ground
    with pytest.raises(ValueError):
        Distance(1, 1.0, 2)                            # one node, no ground
