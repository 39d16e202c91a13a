"""The Yeoh law (`materials.yeoh`, a row of the law table), both forms: element tangents and
forces against differences of the kernels (3D and planar), the neo-Hookean special case,
reference state and rigid motion, the uniaxial curve against its closed form, and a Yeoh beam
under load through the whole stack. The pointwise S = ∂W/∂E, ℂ = ∂S/∂E checks of every law
row are in test_laws.py."""

import numpy as np
import pytest
from petsc4py import PETSc
from scipy.optimize import brentq

from ancf_petsc.elements import beam2d, beam3d
from ancf_petsc.integrators import make_integrator
from ancf_petsc.kernels import elastic2d, elastic3d
from ancf_petsc.materials import laws, neo_hookean, yeoh
from ancf_petsc.scene import parse_scene
from ancf_petsc.scene.builder import build_model

WIDTH, HEIGHT = 0.1, 0.08
C10, C20, C30, K = 0.4e6, -0.05e6, 0.02e6, 2.0e8
FORMS = ["paper", "isochoric"]
SCALE = 2 * C10 * WIDTH * HEIGHT


def code(form):
    return laws.code("yeoh", form)


def params(k=K, c20=C20, c30=C30):
    return yeoh.params(C10, c20, c30, k)


def mesh3(n=3, length=0.9, rule=(3, 2, 2)):
    nodes, conn = beam3d.straight_mesh(length, n)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn), width=WIDTH,
                                    height=HEIGHT, rule=rule)
    return nodes, beam3d.node_vector_connectivity(conn), G, wdet


def forces(kern, e_nv, cnv, G, wdet, law, p):
    out = np.empty((cnv.shape[0], cnv.shape[1], e_nv.shape[1]))
    kern.internal_forces(e_nv, cnv, G, wdet, law, p, out)
    return out


def rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_params():
    assert np.array_equal(yeoh.params(1.0, -2.0, 3.0, 4.0), [1.0, -2.0, 3.0, 4.0])
    for bad in [(0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), (1.0, np.nan, 0.0, 1.0)]:
        with pytest.raises(ValueError):
            yeoh.params(*bad)


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("dim", [3, 2])
def test_element_tangent_and_energy_gradient(form, dim):
    """K = ∂Q/∂e and Q = ∂U/∂e by central differences of the kernels, 3D beam and planar
    beam (plane strain), at a large random deformation (I₁ − 3 of order 0.5)."""
    rng = np.random.default_rng(5 if dim == 3 else 6)
    if dim == 3:
        nodes, cnv, G, wdet = mesh3()
        kern = elastic3d
    else:
        nodes, conn = beam2d.straight_mesh(0.9, 3)
        G, wdet = beam2d.reference_data(beam2d.element_vectors(nodes, conn),
                                        beam2d.element_lengths(nodes, conn), width=WIDTH,
                                        height=HEIGHT, rule=(5, 3))
        cnv = beam2d.node_vector_connectivity(conn)
        kern = elastic2d
    e_nv = nodes.reshape(-1, dim) + 0.03 * rng.standard_normal((nodes.size // dim, dim))
    law, p = code(form), params()
    ne, na = cnv.shape
    K_ = np.empty((ne, dim * na, dim * na))
    kern.internal_tangents(e_nv, cnv, G, wdet, law, p, K_)
    h = 1e-6
    Q = forces(kern, e_nv, cnv, G, wdet, law, p)
    for el in range(ne):
        Kfd = np.empty((dim * na, dim * na))
        for a in range(na):
            for i in range(dim):
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                dQ = (forces(kern, ep, cnv, G, wdet, law, p)[el]
                      - forces(kern, em, cnv, G, wdet, law, p)[el])
                Kfd[:, dim * a + i] = dQ.ravel() / (2 * h)
                if el == 0:       # the element's force from the energy of that element alone
                    sel = cnv[el:el + 1]
                    dU = (kern.elastic_energy(ep, sel, G[:1], wdet[:1], law, p)
                          - kern.elastic_energy(em, sel, G[:1], wdet[:1], law, p))
                    assert abs(dU / (2 * h) - Q[0, a, i]) < 1e-6 * np.abs(Q[0]).max()
        assert np.linalg.norm(K_[el] - Kfd) < 1e-6 * np.linalg.norm(K_[el])
        assert np.allclose(K_[el], K_[el].T, rtol=0, atol=1e-12 * np.abs(K_[el]).max())


@pytest.mark.parametrize("form", FORMS)
def test_neo_hookean_special_case(form):
    """c20 = c30 = 0: the neo-Hookean law with φ = 2 c10 (forces and tangents to round-off)."""
    rng = np.random.default_rng(7)
    nodes, cnv, G, wdet = mesh3()
    e_nv = nodes.reshape(-1, 3) + 0.03 * rng.standard_normal((nodes.size // 3, 3))
    py, pn = params(c20=0.0, c30=0.0), neo_hookean.params(2 * C10, K)
    nh = laws.code("neo_hookean", form)
    Qy, Qn = (forces(elastic3d, e_nv, cnv, G, wdet, c, p) for c, p in ((code(form), py), (nh, pn)))
    assert np.allclose(Qy, Qn, rtol=1e-10, atol=1e-10 * np.abs(Qn).max())
    Ky, Kn = np.empty((3, 24, 24)), np.empty((3, 24, 24))
    elastic3d.internal_tangents(e_nv, cnv, G, wdet, code(form), py, Ky)
    elastic3d.internal_tangents(e_nv, cnv, G, wdet, nh, pn, Kn)
    assert np.allclose(Ky, Kn, rtol=1e-10, atol=1e-10 * np.abs(Kn).max())


@pytest.mark.parametrize("form", FORMS)
def test_reference_and_rigid_motion(form):
    """Isochoric: no force at the reference nor after a rigid motion; paper: S = 2 c10 I at
    the reference (Q_a = 2 c10 ∫ G_a dV) and forces rotate with the body."""
    rng = np.random.default_rng(8)
    nodes, cnv, G, wdet = mesh3()
    law, p = code(form), params()
    R, b = rotation(rng), 5 * rng.standard_normal(3)

    def moved(e):
        out = e.copy()
        out[:, 0] = e[:, 0] @ R.T + b
        out[:, 1:] = e[:, 1:] @ R.T
        return out.reshape(-1, 3)

    Q0 = forces(elastic3d, nodes.reshape(-1, 3), cnv, G, wdet, law, p)
    Qr = forces(elastic3d, moved(nodes), cnv, G, wdet, law, p)
    if form == "isochoric":
        assert np.abs(Q0).max() < 1e-9 * SCALE and np.abs(Qr).max() < 1e-9 * SCALE
        assert abs(elastic3d.elastic_energy(moved(nodes), cnv, G, wdet, law, p)) < 1e-9 * SCALE
    else:
        assert np.allclose(Q0, 2 * C10 * np.einsum("eq,eqai->eai", wdet, G), rtol=1e-12,
                           atol=1e-9 * SCALE)
        e = nodes + 3e-2 * rng.standard_normal(nodes.shape)
        Qd = forces(elastic3d, e.reshape(-1, 3), cnv, G, wdet, law, p)
        assert np.allclose(forces(elastic3d, moved(e), cnv, G, wdet, law, p), Qd @ R.T, rtol=0,
                           atol=1e-9 * np.abs(Qd).max())


def incompressible_curve(lam):
    """Nominal axial stress of the incompressible Yeoh solid in uniaxial tension (both forms:
    Ī₁ = I₁ at J = 1): P = 2 (λ − λ⁻²) W₁(I₁), I₁ = λ² + 2/λ, W₁ = Σ i c_i0 (I₁ − 3)^(i−1)."""
    x = lam**2 + 2 / lam - 3
    return 2 * (lam - lam**-2) * (C10 + 2 * C20 * x + 3 * C30 * x * x)


@pytest.mark.parametrize("form", FORMS)
def test_uniaxial_stretch_against_closed_form(form):
    """One element stretched homogeneously, diag(λ, λt, λt) with λt from S22 = 0: the end
    force is P11·A, and P11 tends to the incompressible closed form as k grows (error and
    |J − 1| fall like 1/k)."""
    nodes, cnv, G, wdet = mesh3(n=1, length=1.0)
    law, area = code(form), WIDTH * HEIGHT
    stretches = np.linspace(0.7, 2.0, 6)
    prev = None
    for k_over_c in (1e2, 1e4, 1e6):
        p = params(k=k_over_c * C10)

        def S(F):
            return np.array(elastic3d.pk2_stress(law, p, tuple(F.ravel())))

        err = np.empty_like(stretches)
        for n, lam in enumerate(stretches):
            lt = brentq(lambda t: S(np.diag([lam, t, t]))[1], 0.2, 3.0, xtol=1e-15,
                        rtol=4 * np.finfo(float).eps)
            F = np.diag([lam, lt, lt])
            e = nodes.copy()
            e[:, 0] = nodes[:, 0] @ F.T
            e[:, 1:] = nodes[:, 1:] @ F.T
            Q = forces(elastic3d, e.reshape(-1, 3), cnv, G, wdet, law, p)[0]
            P11 = Q[4, 0] / area                        # the tip node's position vector
            assert np.isclose(P11, lam * S(F)[0], rtol=1e-10, atol=1e-9 * C10)
            assert np.isclose(Q[0, 0], -P11 * area, rtol=1e-10, atol=1e-9 * C10 * area)
            assert abs(lam * lt * lt - 1.0) < 5.0 / k_over_c
            err[n] = abs(P11 - incompressible_curve(lam))
        assert err.max() < 20.0 * C10 / k_over_c
        if prev is not None:
            assert np.all(err < 0.03 * prev + 1e-9 * C10)
        prev = err


SCENE = """
[scene]
name = "rubber_bar"
[materials.rubber]
density = 1100.0
{law}
[bodies.bar]
element = "beam3d"
material = "rubber"
length = 1.0
width = 0.1
height = 0.1
elements = 4
[[constraints]]
type = "clamp"
body = "bar"
node = 0
coordinates = ["r", "r_x.y", "r_x.z", "r_y.z"]
[[loads]]
type = "point_force"
body = "bar"
node = "last"
force = [{force}, 0.0, 0.0]
ramp = "linear"
t0 = 1.0
[integrator]
method = "static"
t_end = 1.0
dt = 0.1
[[probes]]
name = "tip"
body = "bar"
node = "last"
quantity = "displacement"
"""
NEO = 'law = "neo_hookean"\nphi = {phi}\nk = {k}'
YEOH = 'law = "yeoh"\nc10 = {c10}\nc20 = {c20}\nc30 = {c30}\nk = {k}'
K_BAR = 1e9


def tip(law_text, force):
    scene = parse_scene(SCENE.format(law=law_text, force=force))
    model = build_model(scene, PETSc.COMM_WORLD)
    last = {}
    make_integrator(model, scene.data["integrator"]).run(
        lambda t, X, V=None: last.update(v=model.probe_values(X)))
    return last["v"][0]


def test_yeoh_bar_under_load():
    """A rubber bar (c10 = 0.4 MPa, k = 1 GPa) pulled to 1.5 times its length by a tip force,
    static, its end free to contract: the stretch is the root of the closed-form uniaxial
    curve F/A = P(λ) (to the O(c10/k) of the penalty), and with c20 = c30 = 0 the bar is the
    neo-Hookean one (φ = 2 c10) to solver precision."""
    area, lam_target = 0.01, 1.5
    force = area * incompressible_curve(lam_target)
    u = tip(YEOH.format(c10=C10, c20=C20, c30=C30, k=K_BAR), force)
    assert abs(u[0] / 1.0 + 1.0 - lam_target) < 2e-3
    assert np.abs(u[1:]).max() < 1e-9                   # a straight pull
    u_nh = tip(NEO.format(phi=2 * C10, k=K_BAR), force / 2)
    u_y = tip(YEOH.format(c10=C10, c20=0.0, c30=0.0, k=K_BAR), force / 2)
    assert np.allclose(u_y, u_nh, rtol=1e-8, atol=1e-12)
    assert abs(u_nh[0] - u[0]) > 1e-2                   # the other constants matter
