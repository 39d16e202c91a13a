"""Hyperelastic laws (neo-Hookean, Mooney–Rivlin; paper and isochoric forms) on the planar beam:
plane-strain restriction of the 3D laws (`kernels.elastic2d` module docstring; DESIGN §3, eq. 16)."""

import numpy as np
import pytest
from scipy.optimize import brentq

from ancf_petsc.elements import beam2d
from ancf_petsc.kernels import elastic2d as c2, elastic3d as c3
from ancf_petsc.materials import laws, mooney_rivlin, neo_hookean

HEIGHT, WIDTH = 0.06, 0.1
PHI, MU10, MU01, K = 2.0e6, 0.8e6, 0.2e6, 5.0e7
NH = neo_hookean.params(PHI, K)
MR = mooney_rivlin.params(MU10, MU01, K)
NH_PAPER, NH_ISO = laws.code("neo_hookean", "paper"), laws.code("neo_hookean", "isochoric")
MR_PAPER, MR_ISO = laws.code("mooney_rivlin", "paper"), laws.code("mooney_rivlin", "isochoric")
# planar code -> (params, 3D code of `elastic3d`): one law table, the same codes
LAWS = {NH_PAPER: (NH, NH_PAPER), NH_ISO: (NH, NH_ISO), MR_PAPER: (MR, MR_PAPER),
        MR_ISO: (MR, MR_ISO)}
ISOCHORIC = [NH_ISO, MR_ISO]
PAPER = [NH_PAPER, MR_PAPER]
IN_PLANE = [0, 1, 3]            # Voigt 11, 22, 12 of the 3D 6-tuple
SCALE = PHI * HEIGHT * WIDTH    # force scale


# ------------------------------------------------------------------ mesh helpers (as test_beam2d)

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


def deformed_mesh(rule=(5, 3), n=3, seed=0, amplitude=1e-2):
    """Rotated 3-element mesh with a random perturbation -> (e_nv, conn_nv, G, wdet)."""
    rng = np.random.default_rng(seed)
    nodes, conn, e0_el, lengths = mesh(n, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=rule)
    cur = transform(nodes, rotation(rng.uniform(0, 2 * np.pi)), rng.standard_normal(2))
    e_nv = cur.reshape(-1, 2) + amplitude * rng.standard_normal((cur.size // 2, 2))
    return e_nv, beam2d.node_vector_connectivity(conn), G, wdet


def assemble(cnv, Qel, n_vectors):
    Q = np.zeros((n_vectors, 2))
    np.add.at(Q, cnv, Qel)
    return Q


def forces(e_nv, cnv, G, wdet, law):
    out = np.empty((cnv.shape[0], cnv.shape[1], 2))
    c2.internal_forces(e_nv, cnv, G, wdet, law, LAWS[law][0], out)
    return out


def embed(J2):
    """diag(J, 1) as the row-major 9-tuple of `elastic3d`."""
    return (J2[0, 0], J2[0, 1], 0.0, J2[1, 0], J2[1, 1], 0.0, 0.0, 0.0, 1.0)


def test_law_codes():
    """One table for both dimensions: Hooke 0, then the hyperelastic (law, form) pairs."""
    assert laws.HOOKE == 0
    assert (NH_PAPER, NH_ISO, MR_PAPER, MR_ISO) == (1, 2, 3, 4)
    assert laws.HOOKE not in LAWS


@pytest.mark.parametrize("law", list(LAWS))
def test_pointwise_equals_3d_law_with_unit_out_of_plane_stretch(law):
    """S, Ψ and the in-plane 3×3 block of D equal the 3D law at diag(J, 1), J33 = 1."""
    params, law3 = LAWS[law]
    rng = np.random.default_rng(40 + law)
    for _ in range(20):
        J2 = rng.uniform(0.6, 1.4) * rotation(rng.uniform(0, 2 * np.pi)) @ (
            np.eye(2) + 0.3 * rng.standard_normal((2, 2)))
        if np.linalg.det(J2) < 0.2:
            continue
        J4, J9 = tuple(J2.ravel()), embed(J2)
        S3 = np.array(c3.pk2_stress(law3, params, J9))
        assert np.allclose(c2.pk2_stress(law, params, J4), S3[IN_PLANE], rtol=1e-13,
                           atol=1e-13 * np.abs(S3).max())
        assert np.isclose(c2.energy_density(law, params, J4),
                          c3.energy_density(law3, params, J9), rtol=1e-13)
        D6 = np.empty((6, 6))
        c3.material_tangent(law3, params, J9, D6)
        for shape in ((3, 3), (6, 6)):       # 3×3 D, or 6×6 used as scratch in place
            D = np.full(shape, np.nan)
            c2.material_tangent(law, params, J4, D)
            assert np.allclose(D[:3, :3], D6[np.ix_(IN_PLANE, IN_PLANE)], rtol=1e-13,
                               atol=1e-13 * np.abs(D6).max())
        # planar C is diag(C₂, 1) with det J = det J₂
        C, dj = c2.plane_strain_cauchy_green(J4)
        C2 = J2.T @ J2
        assert np.allclose(C, [C2[0, 0], C2[1, 1], 1.0, C2[0, 1], 0.0, 0.0], rtol=1e-14)
        assert np.isclose(dj, np.linalg.det(J2), rtol=1e-13)


@pytest.mark.parametrize("law", ISOCHORIC)
def test_isochoric_small_strain_tangent_is_plane_strain_hooke(law):
    """At C = I the isochoric forms linearize to Hooke with μ = φ (resp. 2(μ10 + μ01)) and
    λ = k − 2μ/3: the element tangents at the reference coincide with plane-strain Hooke."""
    mu = PHI if law == NH_ISO else 2.0 * (MU10 + MU01)
    hooke = np.array([K - 2.0 * mu / 3.0, mu])
    D, Dh = np.empty((3, 3)), np.empty((3, 3))
    c2.material_tangent(law, LAWS[law][0], (1.0, 0.0, 0.0, 1.0), D)
    c2.material_tangent(laws.HOOKE, hooke, (1.0, 0.0, 0.0, 1.0), Dh)
    assert np.allclose(D, Dh, rtol=1e-13)
    nodes, conn, e0_el, lengths = mesh(3, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=(5, 3))
    cnv = beam2d.node_vector_connectivity(conn)
    e_nv = nodes.reshape(-1, 2)
    K1, K2 = np.empty((3, 12, 12)), np.empty((3, 12, 12))
    c2.internal_tangents(e_nv, cnv, G, wdet, law, LAWS[law][0], K1)
    c2.internal_tangents(e_nv, cnv, G, wdet, laws.HOOKE, hooke, K2)
    assert np.abs(K1 - K2).max() < 1e-12 * np.abs(K2).max()


@pytest.mark.parametrize("law", list(LAWS))
def test_tangent_matches_central_differences(law):
    params = LAWS[law][0]
    e_nv, cnv, G, wdet = deformed_mesh(amplitude=5e-2, seed=law)
    ne, na = cnv.shape
    K1 = np.full((ne, 2 * na, 2 * na), np.nan)
    K2 = np.full_like(K1, np.nan)
    c2.internal_tangents(e_nv, cnv, G, wdet, law, params, K1)
    c2.internal_tangents_voigt(e_nv, cnv, G, wdet, law, params, K2)
    assert np.abs(K1 - K2).max() < 1e-12 * np.abs(K1).max()   # hyperelastic: the Voigt path
    h = 1e-6
    Kfd = np.zeros_like(K1)
    for el in range(ne):       # perturb the element-local dof only (shared nodes!)
        for a in range(na):
            for i in range(2):
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                dQ = forces(ep, cnv, G, wdet, law) - forces(em, cnv, G, wdet, law)
                Kfd[el, :, 2 * a + i] = (dQ[el] / (2 * h)).reshape(-1)
    for el in range(ne):
        assert np.linalg.norm(K1[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K1[el])
        assert np.allclose(K1[el], K1[el].T, rtol=0, atol=1e-12 * np.abs(K1[el]).max())


@pytest.mark.parametrize("law", list(LAWS))
def test_force_is_energy_gradient(law):
    params = LAWS[law][0]
    e_nv, cnv, G, wdet = deformed_mesh(seed=10 + law, amplitude=3e-2)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet, law), e_nv.shape[0])
    h = 1e-6
    Qfd = np.zeros_like(Q)
    for k in range(e_nv.shape[0]):
        for i in range(2):
            ep, em = e_nv.copy(), e_nv.copy()
            ep[k, i] += h
            em[k, i] -= h
            Qfd[k, i] = (c2.elastic_energy(ep, cnv, G, wdet, law, params)
                         - c2.elastic_energy(em, cnv, G, wdet, law, params)) / (2 * h)
    assert np.linalg.norm(Q - Qfd) < 1e-6 * np.linalg.norm(Q)


@pytest.mark.parametrize("law", ISOCHORIC)
def test_isochoric_reference_and_rigid_motion_are_force_free(law):
    params = LAWS[law][0]
    nodes, conn, e0_el, lengths = mesh(4, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT)
    cnv = beam2d.node_vector_connectivity(conn)
    for cur in (nodes, transform(nodes, rotation(2.1), np.array([7.0, -12.0]))):
        e_nv = cur.reshape(-1, 2)
        assert np.abs(forces(e_nv, cnv, G, wdet, law)).max() < 1e-9 * SCALE
        assert abs(c2.elastic_energy(e_nv, cnv, G, wdet, law, params)) < 1e-9 * SCALE


@pytest.mark.parametrize("law", PAPER)
def test_paper_force_rotates_with_the_body(law):
    """Paper forms carry S = 2∂Ψ/∂C ≠ 0 at C = I, but are objective: Q(R e + b) = R Q(e)."""
    params = LAWS[law][0]
    s0 = PHI if law == NH_PAPER else 2.0 * (MU10 + 2.0 * MU01)
    assert np.allclose(c2.pk2_stress(law, params, (1.0, 0.0, 0.0, 1.0)), [s0, s0, 0.0],
                       rtol=1e-14, atol=1e-14 * s0)
    rng = np.random.default_rng(3)
    nodes, conn, e0_el, lengths = mesh(3, 0.9)
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT)
    cnv = beam2d.node_vector_connectivity(conn)
    cur = nodes + 3e-2 * rng.standard_normal(nodes.shape)
    R = rotation(1.3)
    Q = forces(cur.reshape(-1, 2), cnv, G, wdet, law)
    Qr = forces(transform(cur, R, np.array([-4.0, 2.5])).reshape(-1, 2), cnv, G, wdet, law)
    assert np.abs(Q).max() > 1e-2 * SCALE
    assert np.abs(Qr - Q @ R.T).max() < 1e-12 * np.abs(Q).max()
    U = c2.elastic_energy(cur.reshape(-1, 2), cnv, G, wdet, law, params)
    Ur = c2.elastic_energy(transform(cur, R, np.zeros(2)).reshape(-1, 2), cnv, G, wdet, law,
                           params)
    assert np.isclose(U, Ur, rtol=1e-12)


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("stretch", [0.85, 1.0, 1.2, 1.5])
def test_plane_strain_uniaxial_stretch(law, stretch):
    """Homogeneous diag(λ, λt) with S22 = 0 (λt by brentq on the 3D law at (λ, λt, 1)): the beam
    end forces are ±λ S11 h w with S11 of the 3D law, the rest is balanced, U = Ψ V."""
    params, law3 = LAWS[law]

    def s3(lt):
        return np.array(c3.pk2_stress(law3, params, embed(np.diag([stretch, lt]))))

    lt = brentq(lambda t: s3(t)[1], 0.2, 5.0, xtol=1e-15, rtol=1e-15)
    S = s3(lt)
    assert abs(S[3]) == 0.0 and abs(S[1]) < 1e-8 * PHI
    nodes, conn, e0_el, lengths = mesh(2, 1.0, (0.0, 0.0))
    G, wdet = beam2d.reference_data(e0_el, lengths, width=WIDTH, height=HEIGHT, rule=(3, 2))
    cnv = beam2d.node_vector_connectivity(conn)
    e_nv = transform(nodes, np.diag([stretch, lt]), np.zeros(2)).reshape(-1, 2)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet, law), e_nv.shape[0])
    P11 = stretch * S[0] * HEIGHT * WIDTH
    assert abs(P11) > 1e-3 * SCALE or stretch == 1.0
    tol = 1e-9 * max(abs(P11), SCALE)
    assert abs(Q[6, 0] - P11) < tol and abs(Q[0, 0] + P11) < tol
    assert abs(Q[3, 0]) < tol
    assert np.abs(Q[:, 1]).max() < tol
    psi = c3.energy_density(law3, params, embed(np.diag([stretch, lt])))
    U = c2.elastic_energy(e_nv, cnv, G, wdet, law, params)
    assert np.isclose(U, psi * wdet.sum(), rtol=1e-12, atol=1e-12 * SCALE)


def test_unknown_law_rejected():
    e_nv, cnv, G, wdet = deformed_mesh()
    for law in (len(laws.FORMS), 99, -1):
        with pytest.raises(ValueError):
            c2.internal_forces(e_nv, cnv, G, wdet, law, MR, np.empty((3, 6, 2)))
        with pytest.raises(ValueError):
            c2.internal_tangents(e_nv, cnv, G, wdet, law, MR, np.empty((3, 12, 12)))
        with pytest.raises(ValueError):
            c2.elastic_energy(e_nv, cnv, G, wdet, law, MR)
