"""Planar shear-deformable ANCF beam and the 2D continuum kernels (DESIGN §§3, 4; paper §8.4)."""

import numpy as np
import pytest

from ancf_petsc.elements import beam2d
from ancf_petsc.kernels import elastic2d as c2
from ancf_petsc.materials import hooke
from ancf_petsc.materials.laws import HOOKE
from ancf_petsc.materials.plane import plane_params

HEIGHT, WIDTH, RHO, YOUNG, POISSON = 0.06, 0.1, 7800.0, 2.0e7, 0.3
PLANES = ["stress", "strain"]


def hooke_params(plane, young=YOUNG, poisson=POISSON):
    """Kernel params of planar Hooke: [λ̄, μ] (plane stress) or [λ, μ] (plane strain)."""
    return plane_params(hooke.lame(young, poisson), plane)


def mesh(n=3, length=1.2, origin=(0.3, -0.2)):
    nodes, conn = beam2d.straight_mesh(length, n, origin=origin)
    return nodes, conn, beam2d.element_vectors(nodes, conn), beam2d.element_lengths(nodes, conn)


def rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def transform(nodes, A, b):
    """Apply X -> A X + b to positions and A to the gradient node vectors."""
    out = np.empty_like(nodes)
    out[:, 0] = nodes[:, 0] @ A.T + b
    out[:, 1:] = nodes[:, 1:] @ A.T
    return out


def setup(rule=(5, 3), n=3, seed=0, amplitude=1e-2):
    """Rotated 3-element mesh with a random perturbation -> (e_nv, conn_nv, G, wdet)."""
    rng = np.random.default_rng(seed)
    nodes, conn, e0_el, lengths = mesh(n, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=rule)
    cur = transform(nodes, rotation(rng.uniform(0, 2 * np.pi)), rng.standard_normal(2))
    e_nv = cur.reshape(-1, 2) + amplitude * rng.standard_normal((cur.size // 2, 2))
    return e_nv, beam2d.node_vector_connectivity(conn), G, wdet


def forces(e_nv, cnv, G, wdet, plane="stress", params=None):
    out = np.empty((cnv.shape[0], cnv.shape[1], 2))
    params = hooke_params(plane) if params is None else params
    c2.internal_forces(e_nv, cnv, G, wdet, HOOKE, params, out)
    return out


def assemble(cnv, Qel, n_vectors):
    Q = np.zeros((n_vectors, 2))
    np.add.at(Q, cnv, Qel)
    return Q


# ------------------------------------------------------------------ shape functions

def test_constants():
    assert (beam2d.NAME, beam2d.DIM, beam2d.NODES_PER_ELEMENT, beam2d.VECTORS_PER_NODE,
            beam2d.SHAPE_COUNT) == ("beam2d", 2, 2, 3, 6)
    lam, mu = 2.0e11 * 0.3 / (1.3 * 0.4), 2.0e11 / 2.6
    assert np.allclose(hooke_params("strain", 2.0e11, 0.3), [lam, mu])
    assert np.allclose(hooke_params("stress", 2.0e11, 0.3), [2 * lam * mu / (lam + 2 * mu), mu])


def test_interpolation_conditions():
    l = 0.7
    e = np.random.default_rng(1).standard_normal((6, 2))
    for node, xn in ((0, 0.0), (1, l)):
        s = beam2d.shape_functions(xn, 0.0, l)
        g = beam2d.shape_gradients(xn, 0.0, l)
        assert np.allclose(s @ e, e[3 * node], atol=1e-14)                 # r
        for d in range(2):                                                 # r_x, r_y
            assert np.allclose(g[:, d] @ e, e[3 * node + 1 + d], atol=1e-14)


def test_gradients_match_finite_differences_and_partition_of_unity():
    l, x, y, h = 0.9, 0.31, 0.02, 1e-6
    g = beam2d.shape_gradients(x, y, l)
    for d, dx in enumerate(np.eye(2) * h):
        fd = (beam2d.shape_functions(x + dx[0], y + dx[1], l)
              - beam2d.shape_functions(x - dx[0], y - dx[1], l)) / (2 * h)
        assert np.allclose(g[:, d], fd, atol=1e-9)
    rng = np.random.default_rng(2)
    s = beam2d.shape_functions(rng.uniform(0, l, 50), rng.uniform(-0.1, 0.1, 50), l)
    assert s.shape == (50, 6) and np.allclose(s[:, 0] + s[:, 3], 1.0, atol=1e-14)


def test_affine_field_reproduced():
    """r = A X + b at the nodes gives r(x) = A x + b and J = A at every point."""
    rng = np.random.default_rng(3)
    A, b = rng.standard_normal((2, 2)), rng.standard_normal(2)
    nodes, conn, e0_el, lengths = mesh()
    e_el = beam2d.element_vectors(transform(nodes, A, b), conn)
    x, y = rng.uniform(0, lengths[0], 20), rng.uniform(-0.03, 0.03, 20)
    X = np.stack([x, y], 1) + nodes[conn[0, 0], 0]
    assert np.allclose(beam2d.shape_functions(x, y, lengths[0]) @ e_el[0], X @ A.T + b, atol=1e-13)
    G, _ = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=(3, 2))
    assert np.allclose(np.einsum("eai,eqaj->eqij", e_el, G), A, atol=1e-13)


# ------------------------------------------------------------------ mesh and reference data

def test_straight_mesh_layout():
    nodes, conn = beam2d.straight_mesh(2.0, 4)
    assert nodes.shape == (5, 3, 2) and conn.shape == (4, 2) and conn.dtype == np.int64
    assert np.allclose(nodes[:, 0, 0], np.linspace(0, 2, 5))
    assert np.allclose(nodes[:, 1:], np.eye(2))
    assert np.allclose(beam2d.element_lengths(nodes, conn), 0.5)
    e_el = beam2d.element_vectors(nodes, conn)
    assert e_el.shape == (4, 6, 2) and np.array_equal(e_el[1, 3], nodes[2, 0])
    cnv = beam2d.node_vector_connectivity(conn)
    assert np.array_equal(nodes.reshape(-1, 2)[cnv], e_el)


@pytest.mark.parametrize("rule", [(3, 2), (5, 3), (2, 1)])
def test_rule_is_honoured(rule):
    nodes, conn, e0_el, lengths = mesh()
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=rule)
    nq = rule[0] * rule[1]
    assert G.shape == (3, nq, 6, 2) and wdet.shape == (3, nq)
    assert G.flags.c_contiguous and wdet.flags.c_contiguous and G.dtype == np.float64
    assert np.allclose(wdet.sum(axis=1), lengths * HEIGHT * WIDTH, rtol=1e-13)


def test_inverted_reference_rejected():
    nodes, conn, e0_el, lengths = mesh()
    e0_el = e0_el.copy()
    e0_el[:, [2, 5], 1] *= -1.0        # flip r_y
    with pytest.raises(ValueError):
        beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT)


# ------------------------------------------------------------------ kernels

@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("kernel", [c2.internal_tangents, c2.internal_tangents_voigt])
def test_tangent_matches_central_differences(kernel, plane):
    e_nv, cnv, G, wdet = setup(amplitude=5e-2)
    ne, na = cnv.shape
    K = np.full((ne, 2 * na, 2 * na), np.nan)
    kernel(e_nv, cnv, G, wdet, HOOKE, hooke_params(plane), K)
    h = 1e-6
    Kfd = np.zeros_like(K)
    for el in range(ne):       # perturb the element-local dof only (shared nodes!)
        for a in range(na):
            for i in range(2):
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                dQ = forces(ep, cnv, G, wdet, plane) - forces(em, cnv, G, wdet, plane)
                Kfd[el, :, 2 * a + i] = (dQ[el] / (2 * h)).reshape(-1)
    for el in range(ne):
        assert np.linalg.norm(K[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K[el])
        assert np.allclose(K[el], K[el].T, rtol=0, atol=1e-12 * np.abs(K[el]).max())


@pytest.mark.parametrize("plane", PLANES)
def test_tangent_paths_agree(plane):
    e_nv, cnv, G, wdet = setup(rule=(3, 2), seed=7, amplitude=5e-2)
    K1, K2 = np.empty((3, 12, 12)), np.empty((3, 12, 12))
    c2.internal_tangents(e_nv, cnv, G, wdet, HOOKE, hooke_params(plane), K1)
    c2.internal_tangents_voigt(e_nv, cnv, G, wdet, HOOKE, hooke_params(plane), K2)
    assert np.abs(K1 - K2).max() < 1e-12 * np.abs(K1).max()


@pytest.mark.parametrize("plane", PLANES)
def test_force_is_energy_gradient(plane):
    e_nv, cnv, G, wdet = setup(seed=1)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet, plane), e_nv.shape[0])
    h = 1e-6
    Qfd = np.zeros_like(Q)
    for k in range(e_nv.shape[0]):
        for i in range(2):
            ep, em = e_nv.copy(), e_nv.copy()
            ep[k, i] += h
            em[k, i] -= h
            Qfd[k, i] = (c2.elastic_energy(ep, cnv, G, wdet, HOOKE, hooke_params(plane))
                         - c2.elastic_energy(em, cnv, G, wdet, HOOKE, hooke_params(plane))) / (2 * h)
    assert np.linalg.norm(Q - Qfd) < 1e-6 * np.linalg.norm(Q)


@pytest.mark.parametrize("plane", PLANES)
def test_rigid_motion_is_strain_and_force_free(plane):
    nodes, conn, e0_el, lengths = mesh(4, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT)
    cnv = beam2d.node_vector_connectivity(conn)
    e_nv = transform(nodes, rotation(2.1), np.array([7.0, -12.0])).reshape(-1, 2)
    assert np.abs(c2.strain_at_points(e_nv, cnv, G)).max() < 1e-13
    assert np.abs(forces(e_nv, cnv, G, wdet, plane)).max() < 1e-9 * YOUNG * HEIGHT * WIDTH
    assert abs(c2.elastic_energy(e_nv, cnv, G, wdet, HOOKE, hooke_params(plane))) < 1e-20


@pytest.mark.parametrize("plane", PLANES)
def test_constant_strain_of_affine_map(plane):
    """X -> A X (also from a curved, affinely mapped reference) gives ε = ½(AᵀA − I) exactly."""
    rng = np.random.default_rng(12)
    A = np.eye(2) + 0.1 * rng.standard_normal((2, 2))
    B = np.eye(2) + 0.1 * rng.standard_normal((2, 2))
    nodes, conn, _, lengths = mesh(3, 0.9)
    cnv = beam2d.node_vector_connectivity(conn)
    E = 0.5 * (A.T @ A - np.eye(2))
    lam, mu = hooke.lame(YOUNG, POISSON)
    lam = 2 * lam * mu / (lam + 2 * mu) if plane == "stress" else lam
    psi = 0.5 * lam * np.trace(E) ** 2 + mu * np.sum(E * E)
    for ref in (nodes, transform(nodes, B, np.zeros(2))):
        G, wdet = beam2d.reference_data(beam2d.element_vectors(ref, conn), lengths,
                                        width=WIDTH, height=HEIGHT,
                                        rule=(4, 2))
        eps = c2.strain_at_points(transform(ref, A, rng.standard_normal(2)).reshape(-1, 2), cnv, G)
        assert eps.shape == (3, 8, 3)
        assert np.allclose(eps, [E[0, 0], E[1, 1], E[0, 1]], rtol=0, atol=1e-14)
        stretched = transform(ref, A, np.zeros(2)).reshape(-1, 2)
        U = c2.elastic_energy(stretched, cnv, G, wdet, HOOKE, hooke_params(plane))
        assert np.isclose(U, psi * wdet.sum(), rtol=1e-12)


@pytest.mark.parametrize("plane", PLANES)
def test_uniaxial_stress(plane):
    """Stretch (λ1, λ2) with S22 = 0: end forces ±λ1 S11 h w, S11 = E ε11 (plane stress) or
    E/(1 − ν²) ε11 (plane strain); the interior node is balanced."""
    nodes, conn, e0_el, lengths = mesh(2, 1.0, (0.0, 0.0))
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=(3, 2))
    cnv = beam2d.node_vector_connectivity(conn)
    stretch, eps11 = 1.01, 0.5 * (1.01**2 - 1.0)
    lam, mu = hooke.lame(YOUNG, POISSON)
    lam = 2 * lam * mu / (lam + 2 * mu) if plane == "stress" else lam
    eps22 = -lam * eps11 / (lam + 2 * mu)
    modulus = YOUNG if plane == "stress" else YOUNG / (1 - POISSON**2)
    e_nv = transform(nodes, np.diag([stretch, np.sqrt(1 + 2 * eps22)]), np.zeros(2)).reshape(-1, 2)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet, plane), e_nv.shape[0])
    P11 = stretch * modulus * eps11
    assert np.isclose(Q[6, 0], P11 * HEIGHT * WIDTH, rtol=1e-12)
    assert np.isclose(Q[0, 0], -P11 * HEIGHT * WIDTH, rtol=1e-12)
    assert abs(Q[3, 0]) < 1e-9 * P11 * HEIGHT * WIDTH
    assert np.abs(Q[:, 1]).max() < 1e-9 * P11 * HEIGHT * WIDTH


def test_unknown_law_rejected():
    e_nv, cnv, G, wdet = setup()
    with pytest.raises(ValueError):
        c2.internal_forces(e_nv, cnv, G, wdet, 99, hooke_params("stress"), np.empty((3, 6, 2)))
    with pytest.raises(ValueError):
        c2.internal_tangents(e_nv, cnv, G, wdet, 99, hooke_params("stress"), np.empty((3, 12, 12)))


# ------------------------------------------------------------------ mass and gravity

def test_mass_rigid_translation_and_spd():
    nodes, conn, e0_el, lengths = mesh(n=4, length=2.0)
    Mbar = beam2d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    assert Mbar.shape == (4, 6, 6)
    assert np.allclose(Mbar, Mbar.transpose(0, 2, 1), rtol=0, atol=1e-15 * np.abs(Mbar).max())
    total = RHO * HEIGHT * WIDTH * 2.0
    v = np.array([0.3, -1.2])
    edot = np.zeros((4, 6, 2))
    edot[:, [0, 3]] = v
    T = 0.5 * np.einsum("eai,eab,ebi->", edot, Mbar, edot)
    assert np.isclose(T, 0.5 * total * v @ v, rtol=1e-12)
    lam = np.linalg.eigvalsh(Mbar)          # every coordinate, gradients included, has mass
    assert lam.min() > 1e-12 * lam.max()
    # assembled over shared nodes (M = M̄ ⊗ I₂) as well
    cnv = beam2d.node_vector_connectivity(conn)
    M = np.zeros((nodes.shape[0] * 3,) * 2)
    np.add.at(M, (cnv[:, :, None], cnv[:, None, :]), Mbar)
    assert np.linalg.eigvalsh(M).min() > 0.0


def test_mass_is_exact_and_volume_weights(monkeypatch):
    rng = np.random.default_rng(5)
    nodes, conn, e0_el, lengths = mesh()
    vw0 = beam2d.volume_weights(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    l, m = lengths[0], RHO * HEIGHT * WIDTH * lengths[0]
    assert np.allclose(vw0[0], [m / 2, m * l / 12, 0, m / 2, -m * l / 12, 0], atol=1e-12 * m)
    e0_el = e0_el + 0.05 * rng.standard_normal(e0_el.shape)        # curved reference
    M = beam2d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    vw = beam2d.volume_weights(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO)
    assert np.allclose(vw, M[:, 0] + M[:, 3], rtol=1e-13)          # s1 + s4 = 1
    monkeypatch.setattr(beam2d, "MASS_RULE", (10, 6))
    assert np.allclose(beam2d.mass_bar(e0_el, lengths, width=WIDTH, height=HEIGHT, rho=RHO), M,
                       rtol=1e-12, atol=1e-14 * np.abs(M).max())


# ------------------------------------------------------------------ cantilever vs Euler–Bernoulli

def cantilever_tip(n, poisson, plane, length=1.0, h=0.01, w=0.01, young=2.0e11, load=0.05):
    """Static tip deflection over PL³/(3EI): dense Newton, node 0 clamped (its 6 dof removed)."""
    nodes, conn, e0_el, lengths = mesh(n, length, (0.0, 0.0))
    G, wdet = beam2d.reference_data(e0_el, lengths, width=w, height=h, rule=(5, 3))
    cnv = beam2d.node_vector_connectivity(conn)
    params = hooke_params(plane, young, poisson)
    dofs = (2 * cnv[:, :, None] + np.arange(2)).reshape(n, 12)
    ndof = 6 * (n + 1)
    free = np.arange(6, ndof)
    tip = 2 * 3 * n + 1                        # y-dof of the last node's position
    F = np.zeros(ndof)
    F[tip] = -load
    e = nodes.reshape(-1).copy()
    Kel = np.empty((n, 12, 12))
    for _ in range(10):
        Q = np.zeros(ndof)
        np.add.at(Q, dofs, forces(e.reshape(-1, 2), cnv, G, wdet, plane, params).reshape(n, 12))
        c2.internal_tangents(e.reshape(-1, 2), cnv, G, wdet, HOOKE, params, Kel)
        K = np.zeros((ndof, ndof))
        np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Kel)
        de = np.linalg.solve(K[np.ix_(free, free)], (Q - F)[free])
        e[free] -= de
        if np.abs(de).max() < 1e-13 * length:
            break
    else:
        raise AssertionError("Newton did not converge")
    inertia = w * h**3 / 12
    return -e[tip] / (load * length**3 / (3 * young * inertia))


def test_cantilever_converges_to_euler_bernoulli():
    """L/h = 100, ν = 0: relative errors ≈ 6.2, 1.6, 0.39, 0.093 % for 2, 4, 8, 16 elements."""
    ratio = {n: cantilever_tip(n, 0.0, "stress") for n in (2, 4, 8, 16)}
    err = {n: abs(r - 1.0) for n, r in ratio.items()}
    assert err[8] < 0.01
    assert err[2] > err[4] > err[8] > err[16]
    assert err[16] < 0.3 * err[8]               # second order: ratio ≈ 1/4
    assert np.isclose(cantilever_tip(8, 0.0, "strain"), ratio[8], rtol=1e-10)


def test_cantilever_poisson_locking():
    """ν = 0.3: the constant ε22 through the height locks the Poisson contraction, so the bending
    stiffness tends to E/(1 − ν²) (plane stress) or λ + 2μ (plane strain) instead of E."""
    nu = POISSON
    stress = cantilever_tip(16, nu, "stress")
    strain = cantilever_tip(16, nu, "strain")
    assert np.isclose(stress, (1 - nu**2) * 0.99907, rtol=2e-3)
    assert np.isclose(strain, (1 + nu) * (1 - 2 * nu) / (1 - nu) * 0.99907, rtol=2e-3)
