"""Shape functions, reference data, kernels and mass of the ANCF plate (DESIGN §3, §4)."""

import numpy as np
import pytest

from ancf_petsc.elements import plate, plate_meshes
from ancf_petsc.kernels import elastic3d as continuum
from ancf_petsc.materials.laws import HOOKE
from ancf_petsc.elements.quadrature import box_rule
from ancf_petsc.materials.hooke import lame

YOUNG, POISSON, RHO = 2.0e8, 0.3, 1500.0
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


def forces(e_nv, cnv, G, wdet):
    out = np.empty((cnv.shape[0], cnv.shape[1], 3))
    continuum.internal_forces(e_nv, cnv, G, wdet, HOOKE, PARAMS, out)
    return out


def jacobians(e_el, G):
    return np.einsum("eai,eqaj->eqij", e_el, G)


# ------------------------------------------------------------------ shape functions

def test_interpolation_conditions():
    a, b = 0.7, 0.45
    e = np.random.default_rng(1).standard_normal((16, 3))
    for k, (xn, yn) in enumerate(((0, 0), (a, 0), (a, b), (0, b))):
        s = plate.shape_functions(xn, yn, 0.0, a, b)
        g = plate.shape_gradients(xn, yn, 0.0, a, b)
        assert np.allclose(s @ e, e[4 * k], rtol=0, atol=1e-14)            # r
        for d in range(3):                                                # r_x, r_y, r_z
            assert np.allclose(g[:, d] @ e, e[4 * k + 1 + d], rtol=0, atol=1e-14)


def test_shape_functions_span_the_basis():
    """Every s_a lies in span P (DESIGN §4) and the 16 s_a are linearly independent."""
    rng = np.random.default_rng(2)
    a, b = 1.3, 0.6
    x, y, z = rng.uniform(0, a, 80), rng.uniform(0, b, 80), rng.uniform(-0.1, 0.1, 80)
    P = np.stack([x**px * y**py * z**pz for px, py, pz in plate.MONOMIAL_POWERS], axis=1)
    s = plate.shape_functions(x, y, z, a, b)
    coef, *_ = np.linalg.lstsq(P, s, rcond=None)
    assert np.allclose(P @ coef, s, atol=1e-12)
    assert np.linalg.matrix_rank(coef) == 16


def test_gradients_match_finite_differences():
    a, b, h = 0.9, 0.5, 1e-6
    x, y, z = 0.31, 0.22, -0.015
    g = plate.shape_gradients(x, y, z, a, b)
    for d, dx in enumerate(np.eye(3) * h):
        fd = (plate.shape_functions(x + dx[0], y + dx[1], z + dx[2], a, b)
              - plate.shape_functions(x - dx[0], y - dx[1], z - dx[2], a, b)) / (2 * h)
        assert np.allclose(g[:, d], fd, atol=1e-8)


def test_affine_field_reproduced_flat():
    """r = A X + b at the nodes gives r(x) = A X(x) + b and J = A at every point."""
    rng = np.random.default_rng(3)
    A, c = rng.standard_normal((3, 3)), rng.standard_normal(3)
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(1.2, 0.8, 3, 2, 0.05,
                                                        origin=(0.1, 0.2, 0.3))
    e_el = plate.element_vectors(transform(nodes, A, c), conn)
    a, b = sizes[0]
    x, y, z = rng.uniform(0, a, 20), rng.uniform(0, b, 20), rng.uniform(-t / 2, t / 2, 20)
    X = np.stack([x, y, z], 1) + nodes[conn[4, 0], 0]
    assert np.allclose(plate.shape_functions(x, y, z, a, b) @ e_el[4], X @ A.T + c, atol=1e-13)
    G, _ = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)
    assert np.allclose(jacobians(e_el, G), A, atol=1e-12)


def test_affine_field_reproduced_curved():
    """J = Je J0⁻¹ = A also on a curved (cylinder) reference: Je = A J0 exactly."""
    rng = np.random.default_rng(4)
    A, c = rng.standard_normal((3, 3)), rng.standard_normal(3)
    nodes, conn, sizes, t = plate_meshes.cylinder(0.5, 0.4, 6, 2, 0.03)
    G, _ = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t, rule=(4, 4, 2))
    J = jacobians(plate.element_vectors(transform(nodes, A, c), conn), G)
    assert np.allclose(J, A, atol=1e-12)


def test_constant_strain_state_and_patch_test():
    """Homogeneous deformation: ε = ½(AᵀA − I) at every point, and the C⁰-conforming 3D field
    passes the patch test. At an interior node the r, r_x, r_y forces vanish; r_z = z N(x, y)
    is nonzero on the faces z = ±t/2, where the homogeneous stress has the traction P e_z:
    Q_{r_z} = ∫ P ∇(zN) dV = t ∫N dA · P e_z = t a b · P e_z (P = A S, bilinear hat N)."""
    rng = np.random.default_rng(5)
    A = np.eye(3) + 0.05 * rng.standard_normal((3, 3))
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(0.9, 0.6, 3, 3, 0.02)
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)
    cur = transform(nodes, A, np.zeros(3))
    cnv = plate.node_vector_connectivity(conn)
    eps = continuum.strain_at_points(cur.reshape(-1, 3), cnv, G)
    E = 0.5 * (A.T @ A - np.eye(3))
    voigt = E[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
    assert np.allclose(eps, voigt, rtol=0, atol=1e-13)
    Q = np.zeros((nodes.shape[0] * 4, 3))
    np.add.at(Q, cnv, forces(cur.reshape(-1, 3), cnv, G, wdet))
    Q = Q.reshape(-1, 4, 3)
    interior = [5, 6, 9, 10]                                     # 4 × 4 node grid
    lam, mu = PARAMS
    S = lam * np.trace(E) * np.eye(3) + 2 * mu * E
    a, b = sizes[0]
    scale = YOUNG * t * 0.3 * np.abs(E).max()
    assert np.abs(Q[interior, :3]).max() < 1e-11 * scale
    assert np.allclose(Q[interior, 3], t * a * b * (A @ S)[:, 2], rtol=0, atol=1e-11 * scale)
    assert np.abs(Q).max() > 1e-3 * scale


# ------------------------------------------------------------------ reference data

@pytest.mark.parametrize("rule", [(2, 2, 2), (3, 3, 2), (4, 4, 2), (3, 2, 1)])
def test_rule_is_honoured(rule):
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(1.0, 0.6, 2, 3, 0.04)
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t, rule=rule)
    nq = int(np.prod(rule))
    assert G.shape == (6, nq, 16, 3) and wdet.shape == (6, nq)
    assert G.flags.c_contiguous and wdet.flags.c_contiguous and G.dtype == np.float64
    assert np.allclose(wdet.sum(axis=1), 0.5 * 0.2 * 0.04, rtol=1e-13)


def test_reference_data_of_affinely_mapped_reference():
    rng = np.random.default_rng(6)
    B = np.eye(3) + 0.2 * rng.standard_normal((3, 3))
    B *= np.sign(np.linalg.det(B))
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(1.0, 0.6, 2, 2, 0.04)
    G0, w0 = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)
    G, w = plate.reference_data(plate.element_vectors(transform(nodes, B, np.ones(3)), conn),
                                sizes, t)
    assert np.allclose(w, w0 * np.linalg.det(B), rtol=1e-12)
    assert np.allclose(G, G0 @ np.linalg.inv(B), atol=1e-12)


def test_reference_data_matches_direct_evaluation():
    """The tabulated set-up equals J0 = Σ e0_a ⊗ ∇ₓs_a, G_a = J0⁻ᵀ∇ₓs_a evaluated directly,
    for a randomly perturbed curved reference with per-element sizes and thickness."""
    rng = np.random.default_rng(9)
    nodes, conn, sizes, _ = plate_meshes.tire(0.279, 1.054, 0.5715, 8, 3, 0.02)
    e0 = plate.element_vectors(nodes, conn) + 2e-3 * rng.standard_normal((24, 16, 3))
    sizes = sizes * rng.uniform(0.8, 1.2, (24, 2))
    t = rng.uniform(0.01, 0.03, 24)
    rule = (3, 2, 2)
    G, wdet = plate.reference_data(e0, sizes, t, rule)
    pts, w = box_rule(rule, (0, 0, -0.5), (1, 1, 0.5))
    a, b = sizes[:, :1], sizes[:, 1:]
    g = plate.shape_gradients(a * pts[:, 0], b * pts[:, 1], t[:, None] * pts[:, 2], a, b)
    J0 = np.einsum("eai,eqaj->eqij", e0, g)
    assert np.allclose(wdet, (a * b * t[:, None]) * w * np.linalg.det(J0), rtol=1e-12)
    assert np.allclose(G, np.einsum("eqjk,eqaj->eqak", np.linalg.inv(J0), g), rtol=1e-10,
                       atol=1e-12 * np.abs(G).max())
    # mass and gravity weights at MASS_RULE, directly: ∫ρ s_a s_b det J0 dV
    pts, w = box_rule(plate.MASS_RULE, (0, 0, -0.5), (1, 1, 0.5))
    x, y, z = a * pts[:, 0], b * pts[:, 1], t[:, None] * pts[:, 2]
    s = plate.shape_functions(x, y, z, a, b)
    det = np.linalg.det(np.einsum("eai,eqaj->eqij", e0, plate.shape_gradients(x, y, z, a, b)))
    d = RHO * (a * b * t[:, None]) * w * det
    M = plate.mass_bar(e0, sizes, t, RHO)
    assert np.allclose(M, np.einsum("eq,eqa,eqb->eab", d, s, s), rtol=0,
                       atol=1e-12 * np.abs(M).max())
    vw = plate.volume_weights(e0, sizes, t, RHO)
    assert np.allclose(vw, np.einsum("eq,eqa->ea", d, s), rtol=0, atol=1e-12 * np.abs(vw).max())


def test_inverted_reference_rejected():
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(1.0, 0.6, 2, 2, 0.04)
    nodes = nodes.copy()
    nodes[:, 3] *= -1.0                                          # flip r_z
    with pytest.raises(ValueError):
        plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)


# ------------------------------------------------------------------ kernels

def test_tangent_matches_central_differences_on_curved_patch():
    """continuum.internal_tangents (Hooke) vs central FD on a deformed 2 × 2 cylinder patch."""
    rng = np.random.default_rng(7)
    nodes, conn, sizes, t = plate_meshes.cylinder(0.5, 0.6, 6, 2, 0.04)
    patch = np.array([0, 1, 6, 7])                               # 2 circumferential × 2 axial
    conn, sizes = conn[patch], sizes[patch]
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)
    cnv = plate.node_vector_connectivity(conn)
    cur = transform(nodes, random_rotation(rng), rng.standard_normal(3))
    e_nv = cur.reshape(-1, 3) + 2e-2 * rng.standard_normal((cur.size // 3, 3))
    ne = len(patch)
    K = np.full((ne, 48, 48), np.nan)
    continuum.internal_tangents(e_nv, cnv, G, wdet, HOOKE, PARAMS, K)
    h = 1e-6
    Kfd = np.zeros_like(K)
    for el in range(ne):
        for a in range(16):
            for i in range(3):
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                dQ = forces(ep, cnv[el:el + 1], G[el:el + 1], wdet[el:el + 1]) \
                    - forces(em, cnv[el:el + 1], G[el:el + 1], wdet[el:el + 1])
                Kfd[el, :, 3 * a + i] = dQ[0].reshape(-1) / (2 * h)
    for el in range(ne):
        assert np.linalg.norm(K[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K[el])
        assert np.allclose(K[el], K[el].T, rtol=0, atol=1e-12 * np.abs(K[el]).max())


@pytest.mark.parametrize("kind", ["cylinder", "tire"])
def test_rigid_motion_of_curved_mesh_is_stress_free(kind):
    """Consistent e0: the reference has J = I, and any rigid motion gives ε = 0 and Q_int = 0."""
    rng = np.random.default_rng(8)
    if kind == "cylinder":
        nodes, conn, sizes, t = plate_meshes.cylinder(0.5, 0.8, 12, 3, 0.02)
    else:
        nodes, conn, sizes, t = plate_meshes.tire(0.279, 1.054, 0.5715, 16, 6, 0.015)
    G, wdet = plate.reference_data(plate.element_vectors(nodes, conn), sizes, t)
    cnv = plate.node_vector_connectivity(conn)
    assert np.allclose(jacobians(plate.element_vectors(nodes, conn), G), np.eye(3), atol=1e-12)
    cur = transform(nodes, random_rotation(rng), 3.0 * rng.standard_normal(3))
    e_nv = cur.reshape(-1, 3)
    assert np.abs(continuum.strain_at_points(e_nv, cnv, G)).max() < 1e-12
    Q = forces(e_nv, cnv, G, wdet)
    scale = YOUNG * t * sizes.max()            # force scale of a unit strain on one element
    assert np.abs(Q).max() < 1e-11 * scale


# ------------------------------------------------------------------ mass and gravity

def test_mass_flat_rigid_translation_and_spd():
    Lx, Ly, t = 1.2, 0.7, 0.03
    nodes, conn, sizes, t = plate_meshes.flat_rectangle(Lx, Ly, 3, 2, t)
    e0 = plate.element_vectors(nodes, conn)
    Mbar = plate.mass_bar(e0, sizes, t, RHO)
    assert Mbar.shape == (6, 16, 16)
    assert np.allclose(Mbar, Mbar.transpose(0, 2, 1), rtol=0, atol=1e-15 * np.abs(Mbar).max())
    total = RHO * Lx * Ly * t
    pos = [0, 4, 8, 12]
    v = np.array([0.3, -1.2, 2.0])
    edot = np.zeros((6, 16, 3))
    edot[:, pos] = v
    T = 0.5 * np.einsum("eai,eab,ebi->", edot, Mbar, edot)
    assert np.isclose(T, 0.5 * total * v @ v, rtol=1e-12)
    assert np.isclose(Mbar[:, pos][:, :, pos].sum(), total, rtol=1e-12)
    lam = np.linalg.eigvalsh(Mbar)               # every coordinate, r_z included, carries mass
    assert lam.min() > 1e-12 * lam.max()
    vw = plate.volume_weights(e0, sizes, t, RHO)
    assert np.allclose(vw, Mbar[:, pos].sum(axis=1), rtol=1e-12)


def test_mass_is_exact_on_curved_reference(monkeypatch):
    nodes, conn, sizes, t = plate_meshes.tire(0.279, 1.054, 0.5715, 8, 4, 0.02)
    e0 = plate.element_vectors(nodes, conn)[:6]
    M, vw = plate.mass_bar(e0, sizes[:6], t, RHO), plate.volume_weights(e0, sizes[:6], t, RHO)
    monkeypatch.setattr(plate, "MASS_RULE", (10, 10, 5))
    assert np.allclose(plate.mass_bar(e0, sizes[:6], t, RHO), M, rtol=1e-12,
                       atol=1e-13 * np.abs(M).max())
    assert np.allclose(plate.volume_weights(e0, sizes[:6], t, RHO), vw, rtol=1e-12,
                       atol=1e-13 * np.abs(vw).max())


def test_cylinder_mass_converges():
    """Total mass → ρ 2πR L t; the bilinear r_z field shortens the thickness between nodes
    (|r_z| = cos(Δθ/2) mid-element), so the error is ≈ Δθ²/12 + … = O(n_circ⁻²)."""
    R, L, t = 0.5, 0.8, 0.02
    exact = RHO * 2 * np.pi * R * L * t
    errors = []
    for n in (12, 24, 48):
        nodes, conn, sizes, t = plate_meshes.cylinder(R, L, n, 2, t)
        vw = plate.volume_weights(plate.element_vectors(nodes, conn), sizes, t, RHO)
        errors.append(abs(vw[:, [0, 4, 8, 12]].sum() / exact - 1.0))
    assert errors[0] < 0.03 and errors[2] < 2e-3
    assert 3.5 < errors[0] / errors[1] < 4.5 and 3.5 < errors[1] / errors[2] < 4.5
