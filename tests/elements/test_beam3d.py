"""Shape functions, reference data and mass of the 3D ANCF beam (DESIGN §4)."""

import numpy as np
import pytest

from ancf_petsc.elements import beam3d
from ancf_petsc.elements.quadrature import box_rule, gauss_legendre

WIDTH, HEIGHT, RHO = 0.1, 0.06, 7800.0


def mesh(n=3, length=1.2):
    nodes, conn = beam3d.straight_mesh(length, n, origin=(0.3, -0.2, 0.1))
    return nodes, conn, beam3d.element_vectors(nodes, conn), beam3d.element_lengths(nodes, conn)


# ------------------------------------------------------------------ quadrature

def test_gauss_legendre_exact_degree():
    for n in range(1, 7):
        p, w = gauss_legendre(n)
        for k in range(2 * n):
            exact = (1.0 - (-1.0) ** (k + 1)) / (k + 1)
            assert np.isclose(w @ p**k, exact, rtol=0, atol=1e-13)


def test_box_rule_counts_and_mapping():
    pts, w = box_rule((4, 3, 2), (0.0, -1.0, 2.0), (2.0, 0.5, 3.0))
    assert pts.shape == (24, 3) and w.shape == (24,)
    assert np.isclose(w.sum(), 2.0 * 1.5 * 1.0)
    f = pts[:, 0] ** 7 * pts[:, 1] ** 5 * pts[:, 2] ** 3   # degrees 7, 5, 3 are exact
    exact = (2.0**8 / 8) * ((0.5**6 - 1.0) / 6) * ((3.0**4 - 2.0**4) / 4)
    assert np.isclose(w @ f, exact, rtol=1e-13)


# ------------------------------------------------------------------ shape functions

def test_interpolation_conditions():
    l = 0.7
    rng = np.random.default_rng(1)
    e = rng.standard_normal((8, 3))
    for node, xn in ((0, 0.0), (1, l)):
        s = beam3d.shape_functions(xn, 0.0, 0.0, l)
        g = beam3d.shape_gradients(xn, 0.0, 0.0, l)
        assert np.allclose(s @ e, e[4 * node], atol=1e-14)          # r
        for d in range(3):                                          # r_x, r_y, r_z
            assert np.allclose(g[:, d] @ e, e[4 * node + 1 + d], atol=1e-14)


def test_gradients_match_finite_differences():
    l, x, y, z, h = 0.9, 0.31, 0.02, -0.015, 1e-6
    g = beam3d.shape_gradients(x, y, z, l)
    for d, dx in enumerate(np.eye(3) * h):
        fd = (beam3d.shape_functions(x + dx[0], y + dx[1], z + dx[2], l)
              - beam3d.shape_functions(x - dx[0], y - dx[1], z - dx[2], l)) / (2 * h)
        assert np.allclose(g[:, d], fd, atol=1e-9)


def test_partition_of_unity():
    rng = np.random.default_rng(2)
    l = 1.3
    x, y, z = rng.uniform(0, l, 50), rng.uniform(-0.1, 0.1, 50), rng.uniform(-0.1, 0.1, 50)
    s = beam3d.shape_functions(x, y, z, l)
    assert s.shape == (50, 8)
    assert np.allclose(s[:, 0] + s[:, 4], 1.0, atol=1e-14)


def test_affine_field_reproduced():
    """r = A X + b at the nodes gives r(x) = A x + b and J = A at every point."""
    rng = np.random.default_rng(3)
    A, b = rng.standard_normal((3, 3)), rng.standard_normal(3)
    nodes, conn, e0_el, lengths = mesh()
    cur = nodes.copy()
    cur[:, 0] = nodes[:, 0] @ A.T + b
    cur[:, 1:] = nodes[:, 1:] @ A.T         # gradients: A e_d
    e_el = beam3d.element_vectors(cur, conn)
    x, y, z = rng.uniform(0, lengths[0], 20), rng.uniform(-0.05, 0.05, 20), rng.uniform(-0.03, 0.03, 20)
    s = beam3d.shape_functions(x, y, z, lengths[0])
    X = np.stack([x, y, z], 1) + nodes[conn[0, 0], 0]
    assert np.allclose(s @ e_el[0], X @ A.T + b, atol=1e-13)
    G, _ = beam3d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=(3, 2, 2))
    J = np.einsum("eai,eqaj->eqij", e_el, G)
    assert np.allclose(J, A, atol=1e-13)


# ------------------------------------------------------------------ mesh and reference data

def test_straight_mesh_layout():
    nodes, conn = beam3d.straight_mesh(2.0, 4)
    assert nodes.shape == (5, 4, 3) and conn.shape == (4, 2) and conn.dtype == np.int64
    assert np.allclose(nodes[:, 0, 0], np.linspace(0, 2, 5))
    assert np.allclose(nodes[:, 1:], np.eye(3))
    assert np.allclose(beam3d.element_lengths(nodes, conn), 0.5)
    e_el = beam3d.element_vectors(nodes, conn)
    assert e_el.shape == (4, 8, 3) and np.array_equal(e_el[1, 4], nodes[2, 0])
    cnv = beam3d.node_vector_connectivity(conn)
    assert np.array_equal(nodes.reshape(-1, 3)[cnv], e_el)


@pytest.mark.parametrize("rule", [(3, 2, 2), (5, 3, 1), (5, 3, 3), (2, 1, 4)])
def test_rule_is_honoured(rule):
    nodes, conn, e0_el, lengths = mesh()
    G, wdet = beam3d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=rule)
    nq = rule[0] * rule[1] * rule[2]
    assert G.shape == (3, nq, 8, 3) and wdet.shape == (3, nq)
    assert G.flags.c_contiguous and wdet.flags.c_contiguous and G.dtype == np.float64
    assert np.allclose(wdet.sum(axis=1), lengths * WIDTH * HEIGHT, rtol=1e-13)


def test_reference_data_of_curved_reference():
    """An affinely mapped reference X = B x: det J0 = det B and J0 = B."""
    rng = np.random.default_rng(4)
    B = np.eye(3) + 0.2 * rng.standard_normal((3, 3))
    B *= np.sign(np.linalg.det(B))
    nodes, conn, _, lengths = mesh()
    ref = nodes.copy()
    ref[:, 0] = nodes[:, 0] @ B.T
    ref[:, 1:] = nodes[:, 1:] @ B.T
    G, wdet = beam3d.reference_data(beam3d.element_vectors(ref, conn), lengths,
                                    width=WIDTH, height=HEIGHT)
    G_straight, _ = beam3d.reference_data(beam3d.element_vectors(nodes, conn), lengths,
                                          width=WIDTH, height=HEIGHT)
    assert np.allclose(wdet.sum(axis=1), lengths * WIDTH * HEIGHT * np.linalg.det(B))
    assert np.allclose(G, G_straight @ np.linalg.inv(B), atol=1e-12)


# ------------------------------------------------------------------ mass and gravity

def test_mass_rigid_translation_and_spd():
    nodes, conn, e0_el, lengths = mesh(n=4, length=2.0)
    Mbar = beam3d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    assert Mbar.shape == (4, 8, 8)
    assert np.allclose(Mbar, Mbar.transpose(0, 2, 1), rtol=0, atol=1e-15 * np.abs(Mbar).max())
    total = RHO * WIDTH * HEIGHT * 2.0
    # rigid translation: ė_a = v for positions (a = 0, 4), 0 for gradients
    v = np.array([0.3, -1.2, 2.0])
    edot = np.zeros((4, 8, 3))
    edot[:, [0, 4]] = v
    T = 0.5 * np.einsum("eai,eab,ebi->", edot, Mbar, edot)
    assert np.isclose(T, 0.5 * total * v @ v, rtol=1e-12)
    assert np.isclose(Mbar[:, [0, 4]][:, :, [0, 4]].sum(), total, rtol=1e-12)
    # every ANCF coordinate, gradients included, carries mass
    lam = np.linalg.eigvalsh(Mbar)
    assert lam.min() > 1e-12 * lam.max()


def test_mass_is_exact(monkeypatch):
    """The mass rule is exact: a finer rule changes nothing (curved reference included)."""
    rng = np.random.default_rng(5)
    nodes, conn, e0_el, lengths = mesh()
    e0_el = e0_el + 0.05 * rng.standard_normal(e0_el.shape)
    M = beam3d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    vw = beam3d.volume_weights(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    monkeypatch.setattr(beam3d, "MASS_RULE", (10, 6, 6))
    assert np.allclose(beam3d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO), M,
                       rtol=1e-12, atol=1e-14 * np.abs(M).max())
    assert np.allclose(beam3d.volume_weights(e0_el, lengths,
                                             width=WIDTH, height=HEIGHT, rho=RHO), vw,
                       rtol=1e-12, atol=1e-14 * np.abs(vw).max())


def test_volume_weights():
    nodes, conn, e0_el, lengths = mesh(n=3, length=1.5)
    vw = beam3d.volume_weights(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    Mbar = beam3d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    assert vw.shape == (3, 8)
    # s1 + s5 = 1: the rigid-translation row of M̄ equals ∫ρ s_a dV
    assert np.allclose(vw, Mbar[:, 0] + Mbar[:, 4], rtol=1e-13)
    # gravity power under a rigid translation: Σ_a vw_a g·v over position vectors = ρAL g·v
    g, v = np.array([0, 0, -9.81]), np.array([1.0, 2.0, 0.5])
    edot = np.zeros((3, 8, 3))
    edot[:, [0, 4]] = v
    assert np.isclose(np.einsum("ea,i,eai->", vw, g, edot), RHO * WIDTH * HEIGHT * 1.5 * g @ v,
                      rtol=1e-12)
    l, m = lengths[0], RHO * WIDTH * HEIGHT * lengths[0]
    assert np.allclose(vw[0], [m / 2, m * l / 12, 0, 0, m / 2, -m * l / 12, 0, 0], atol=1e-12 * m)


def test_inverted_reference_rejected():
    nodes, conn, e0_el, lengths = mesh()
    e0_el = e0_el.copy()
    e0_el[:, [3, 7], 2] *= -1.0        # flip r_z
    with pytest.raises(ValueError):
        beam3d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT)
