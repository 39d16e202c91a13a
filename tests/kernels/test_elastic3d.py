"""3D elastic kernels on beam3d meshes (DESIGN §3): FD checks, rigid and affine states."""

import numpy as np
import pytest

from ancf_petsc.elements import beam3d
from ancf_petsc.kernels import elastic3d as continuum
from ancf_petsc.materials.laws import HOOKE
from ancf_petsc.materials.hooke import lame

WIDTH, HEIGHT, YOUNG, POISSON = 0.1, 0.08, 2.0e7, 0.3
PARAMS = np.array(lame(YOUNG, POISSON))


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def transform(nodes, A, b):
    """Apply X -> A X + b to positions and A to the gradient node vectors."""
    out = np.empty_like(nodes)
    out[:, 0] = nodes[:, 0] @ A.T + b
    out[:, 1:] = nodes[:, 1:] @ A.T
    return out


def setup(rule=(5, 3, 3), n=3, seed=0, amplitude=1e-2):
    """Rotated 3-element mesh with a random perturbation -> (e_nv, conn_nv, G, wdet, ref)."""
    rng = np.random.default_rng(seed)
    nodes, conn = beam3d.straight_mesh(0.9, n)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn),
                                    width=WIDTH, height=HEIGHT, rule=rule)
    cur = transform(nodes, random_rotation(rng), rng.standard_normal(3))
    e_nv = cur.reshape(-1, 3) + amplitude * rng.standard_normal((cur.size // 3, 3))
    return e_nv, beam3d.node_vector_connectivity(conn), G, wdet, nodes


def forces(e_nv, cnv, G, wdet):
    out = np.empty((cnv.shape[0], cnv.shape[1], 3))
    continuum.internal_forces(e_nv, cnv, G, wdet, HOOKE, PARAMS, out)
    return out


def assemble(cnv, Qel, n_vectors):
    Q = np.zeros((n_vectors, 3))
    np.add.at(Q, cnv, Qel)
    return Q


@pytest.mark.parametrize("kernel", [continuum.internal_tangents, continuum.internal_tangents_voigt])
def test_tangent_matches_central_differences(kernel):
    e_nv, cnv, G, wdet, _ = setup()
    ne, na = cnv.shape
    K = np.full((ne, 3 * na, 3 * na), np.nan)
    kernel(e_nv, cnv, G, wdet, HOOKE, PARAMS, K)
    h = 1e-6
    Kfd = np.zeros_like(K)
    for a in range(na):
        for i in range(3):
            ep, em = e_nv.copy(), e_nv.copy()
            for el in range(ne):   # perturb the element-local dof only (shared nodes!)
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                Kfd[el, :, 3 * a + i] = ((forces(ep, cnv, G, wdet) - forces(em, cnv, G, wdet))[el]
                                         / (2 * h)).reshape(-1)
    for el in range(ne):
        assert np.linalg.norm(K[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K[el])
        assert np.allclose(K[el], K[el].T, rtol=0, atol=1e-12 * np.abs(K[el]).max())


def test_tangent_paths_agree():
    e_nv, cnv, G, wdet, _ = setup(rule=(5, 3, 1), seed=7, amplitude=5e-2)
    K1 = np.empty((3, 24, 24))
    K2 = np.empty((3, 24, 24))
    continuum.internal_tangents(e_nv, cnv, G, wdet, HOOKE, PARAMS, K1)
    continuum.internal_tangents_voigt(e_nv, cnv, G, wdet, HOOKE, PARAMS, K2)
    assert np.abs(K1 - K2).max() < 1e-12 * np.abs(K1).max()


def test_force_is_energy_gradient():
    e_nv, cnv, G, wdet, _ = setup(seed=1)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet), e_nv.shape[0])
    h = 1e-6
    Qfd = np.zeros_like(Q)
    for k in range(e_nv.shape[0]):
        for i in range(3):
            ep, em = e_nv.copy(), e_nv.copy()
            ep[k, i] += h
            em[k, i] -= h
            Qfd[k, i] = (continuum.elastic_energy(ep, cnv, G, wdet, HOOKE, PARAMS)
                         - continuum.elastic_energy(em, cnv, G, wdet, HOOKE, PARAMS)) / (2 * h)
    assert np.linalg.norm(Q - Qfd) < 1e-6 * np.linalg.norm(Q)


def test_rigid_motion_is_strain_and_force_free():
    rng = np.random.default_rng(11)
    nodes, conn = beam3d.straight_mesh(0.9, 3)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn), width=WIDTH, height=HEIGHT)
    cnv = beam3d.node_vector_connectivity(conn)
    e_nv = transform(nodes, random_rotation(rng), 10 * rng.standard_normal(3)).reshape(-1, 3)
    # round-off scales with the translation (|b| ~ 20 here) times the gradients (~1/l)
    assert np.abs(continuum.strain_at_points(e_nv, cnv, G)).max() < 1e-13
    assert np.abs(forces(e_nv, cnv, G, wdet)).max() < 1e-9 * YOUNG * WIDTH * HEIGHT
    assert abs(continuum.elastic_energy(e_nv, cnv, G, wdet, HOOKE, PARAMS)) < 1e-20


def test_constant_strain_of_affine_map():
    """X -> A X (also from a curved, affinely mapped reference) gives ε = ½(AᵀA − I) exactly."""
    rng = np.random.default_rng(12)
    A = np.eye(3) + 0.1 * rng.standard_normal((3, 3))
    B = np.eye(3) + 0.1 * rng.standard_normal((3, 3))
    nodes, conn = beam3d.straight_mesh(0.9, 3)
    lengths = beam3d.element_lengths(nodes, conn)
    cnv = beam3d.node_vector_connectivity(conn)
    E = 0.5 * (A.T @ A - np.eye(3))
    voigt = E[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
    for ref in (nodes, transform(nodes, B, np.zeros(3))):
        G, wdet = beam3d.reference_data(beam3d.element_vectors(ref, conn), lengths,
                                        width=WIDTH, height=HEIGHT,
                                        rule=(4, 2, 3))
        eps = continuum.strain_at_points(transform(ref, A, rng.standard_normal(3)).reshape(-1, 3), cnv, G)
        assert eps.shape == (3, 24, 6)
        assert np.allclose(eps, voigt, rtol=0, atol=1e-14)
        # and the energy is Ψ(ε) times the reference volume
        lam, mu = PARAMS
        psi = 0.5 * lam * np.trace(E) ** 2 + mu * np.sum(E * E)
        U = continuum.elastic_energy(transform(ref, A, np.zeros(3)).reshape(-1, 3), cnv, G, wdet,
                                     HOOKE, PARAMS)
        assert np.isclose(U, psi * wdet.sum(), rtol=1e-12)


def test_uniaxial_stretch_force():
    """Uniform stretch λ along x with ν = 0: the end forces are ±P11·A, P11 = λ E ε11."""
    params = np.array(lame(YOUNG, 0.0))
    nodes, conn = beam3d.straight_mesh(1.0, 2)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn),
                                    width=WIDTH, height=HEIGHT, rule=(3, 2, 2))
    cnv = beam3d.node_vector_connectivity(conn)
    stretch = 1.01
    e_nv = transform(nodes, np.diag([stretch, 1.0, 1.0]), np.zeros(3)).reshape(-1, 3)
    out = np.empty((2, 8, 3))
    continuum.internal_forces(e_nv, cnv, G, wdet, HOOKE, params, out)
    Q = assemble(cnv, out, e_nv.shape[0])
    eps11 = 0.5 * (stretch**2 - 1.0)
    P11 = stretch * YOUNG * eps11               # first Piola–Kirchhoff, ν = 0
    tip = 4 * 2                                 # position vector of the last node
    assert np.isclose(Q[tip, 0], P11 * WIDTH * HEIGHT, rtol=1e-12)
    assert np.isclose(Q[0, 0], -P11 * WIDTH * HEIGHT, rtol=1e-12)
    assert np.isclose(Q[4, 0], 0.0, atol=1e-9 * P11 * WIDTH * HEIGHT)   # interior node balanced


def test_unknown_law_rejected():
    e_nv, cnv, G, wdet, _ = setup()
    with pytest.raises(ValueError):
        continuum.internal_forces(e_nv, cnv, G, wdet, 99, PARAMS, np.empty((3, 8, 3)))
