"""Tangent paths of the 3D continuum kernels (DESIGN §3): for every law, the fast closed-form
`internal_tangents` equals the generic reference `internal_tangents_voigt` to round-off and
matches central differences of `internal_forces`, on deformed beam3d and curved plate meshes."""

import numpy as np
import pytest

from ancf_petsc.elements import beam3d, plate, plate_meshes
from ancf_petsc.kernels import elastic3d as continuum
from ancf_petsc.kernels import elastic3d_tangents
from ancf_petsc.materials import laws
from ancf_petsc.materials import mooney_rivlin as mr
from ancf_petsc.materials import neo_hookean as nh
from ancf_petsc.materials.hooke import lame

MU10, MU01 = 0.8e6, 0.2e6                      # Table 1
PHI = nh.phi_from_mooney_rivlin(MU10, MU01)
KAPPA = 20.0 * PHI
PARAMS = {
    laws.HOOKE: np.array(lame(2.0e7, 0.3)),
    laws.code("neo_hookean", "paper"): nh.params(PHI, KAPPA),
    laws.code("neo_hookean", "isochoric"): nh.params(PHI, KAPPA),
    laws.code("mooney_rivlin", "paper"): mr.params(MU10, MU01, KAPPA),
    laws.code("mooney_rivlin", "isochoric"): mr.params(MU10, MU01, KAPPA),
}
LAWS = sorted(PARAMS)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def deform(nodes, rng, stretch, amplitude):
    """Affine map X -> A X + b (A = R (I + stretch·sym. random)) on positions and gradient
    node vectors, then a random perturbation of every node vector -> e_nv (n_vectors, 3)."""
    M = rng.standard_normal((3, 3))
    A = random_rotation(rng) @ (np.eye(3) + stretch * 0.5 * (M + M.T))
    cur = np.empty_like(nodes)
    cur[:, 0] = nodes[:, 0] @ A.T + rng.standard_normal(3)
    cur[:, 1:] = nodes[:, 1:] @ A.T
    e_nv = cur.reshape(-1, 3)
    return e_nv + amplitude * rng.standard_normal(e_nv.shape)


def beam_case(seed=3):
    rng = np.random.default_rng(seed)
    nodes, conn = beam3d.straight_mesh(0.9, 3)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn),
                                    width=0.1, height=0.08, rule=(5, 3, 1))
    e_nv = deform(nodes, rng, 0.15, 2e-2)
    return e_nv, beam3d.node_vector_connectivity(conn), G, wdet


def plate_case(seed=4):
    """A curved patch: 6 × 2 elements of an open cylinder (R = 0.5, L = 0.6, t = 0.02)."""
    rng = np.random.default_rng(seed)
    nodes, conn, sizes, t = plate_meshes.cylinder(0.5, 0.6, 6, 2, 0.02)
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t, (4, 4, 2))
    e_nv = deform(nodes, rng, 0.15, 1e-2)
    return e_nv, plate.node_vector_connectivity(conn), G, wdet


CASES = {"beam3d": beam_case, "plate": plate_case}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    return CASES[request.param]()


def tangent(kernel, e_nv, cnv, G, wdet, law):
    ne, na = cnv.shape
    K = np.full((ne, 3 * na, 3 * na), np.nan)
    kernel(e_nv, cnv, G, wdet, law, PARAMS[law], K)
    return K


def forces(e_nv, cnv, G, wdet, law):
    out = np.empty((cnv.shape[0], cnv.shape[1], 3))
    continuum.internal_forces(e_nv, cnv, G, wdet, law, PARAMS[law], out)
    return out


def fd_tangent(e_nv, cnv, G, wdet, law, h=1e-6):
    """Central differences of the element forces w.r.t. the element-local dofs: one perturbed
    node vector component gives the columns of every element that holds it."""
    ne, na = cnv.shape
    Kfd = np.full((ne, 3 * na, 3 * na), np.nan)
    for k in range(e_nv.shape[0]):
        els, locs = np.nonzero(cnv == k)
        for i in range(3):
            ep, em = e_nv.copy(), e_nv.copy()
            ep[k, i] += h
            em[k, i] -= h
            dQ = (forces(ep, cnv, G, wdet, law) - forces(em, cnv, G, wdet, law)) / (2.0 * h)
            for el, a in zip(els, locs):
                Kfd[el, :, 3 * a + i] = dQ[el].reshape(-1)
    return Kfd


@pytest.mark.parametrize("law", LAWS)
def test_fast_path_equals_voigt_reference(case, law):
    K = tangent(continuum.internal_tangents, *case, law)
    Kv = tangent(continuum.internal_tangents_voigt, *case, law)
    assert np.all(np.isfinite(K))
    scale = np.abs(Kv).max()
    assert np.abs(K - Kv).max() < 1e-12 * scale
    assert np.abs(K - K.transpose(0, 2, 1)).max() < 1e-12 * scale


@pytest.mark.parametrize("law", LAWS)
def test_closed_form_kernel_equals_voigt_reference(case, law):
    """The generic closed form also covers Hooke (a₁ = λ, a₂ = 2μ): all six basis terms are
    checked against the reference, including the ones Hooke's own kernel uses."""
    K = tangent(elastic3d_tangents.closed_form_tangents, *case, law)
    Kv = tangent(continuum.internal_tangents_voigt, *case, law)
    assert np.abs(K - Kv).max() < 1e-12 * np.abs(Kv).max()


@pytest.mark.parametrize("law", LAWS)
def test_fast_path_matches_central_differences(case, law):
    K = tangent(continuum.internal_tangents, *case, law)
    Kfd = fd_tangent(*case, law)
    for el in range(K.shape[0]):
        assert np.linalg.norm(K[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K[el])


def test_coefficients_reproduce_material_tangent():
    """The basis coefficients of `tangent_coefficients` rebuild `material_tangent` exactly."""
    from numba import njit

    from ancf_petsc.materials.invariants import fill_tangent, inverse, right_cauchy_green

    @njit
    def both(law, params, J):
        D = np.empty((6, 6))
        continuum.material_tangent(law, params, J, D)
        a1, a2, a3, a4, a5, a6 = continuum.tangent_coefficients(law, params, J)
        C = right_cauchy_green(J)
        dj = J[0] * (J[4] * J[8] - J[5] * J[7]) - J[1] * (J[3] * J[8] - J[5] * J[6]) \
            + J[2] * (J[3] * J[7] - J[4] * J[6])
        D2 = np.empty((6, 6))
        fill_tangent(D2, C, inverse(C, dj * dj), a1, a2, a3, a4, a5, a6)
        return D, D2

    rng = np.random.default_rng(5)
    for law in LAWS:
        Jm = random_rotation(rng) @ (np.eye(3) + 0.2 * rng.standard_normal((3, 3)))
        D, D2 = both(law, PARAMS[law], tuple(Jm.reshape(-1)))
        assert np.abs(D - D2).max() <= 1e-14 * np.abs(D).max()
