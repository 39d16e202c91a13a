"""Viscous (internal-damping) kernels on beam3d/beam2d meshes (DESIGN §3; paper eqs. 7–9, 12–14)."""

import numpy as np
import pytest

from ancf_petsc.elements import beam2d, beam3d
from ancf_petsc.kernels import viscous2d, viscous3d as viscous
from ancf_petsc.materials import kelvin_voigt as kv
from ancf_petsc.materials import navier_stokes as ns
from ancf_petsc.materials.plane import plane_params

WIDTH, HEIGHT, YOUNG, POISSON = 0.1, 0.08, 2.0e7, 0.3
NS_PARAMS = ns.navier_stokes_params(150.0, lam=40.0)      # λ ≠ 0 exercises every term
NS_PAPER = ns.navier_stokes_params(150.0)                  # eq. 13
KV_PARAMS = kv.kelvin_voigt_params(YOUNG, POISSON, 3e-5, 1e-5)
KV_NEG_XI = kv.kelvin_voigt_params(YOUNG, POISSON, 1e-6, 1e-5, form="decoupled")   # ξ < 0
DAMPING_LAWS = [(viscous.VISCOUS_NAVIER_STOKES, NS_PARAMS),
                (viscous.VISCOUS_KELVIN_VOIGT, KV_PARAMS)]
IDS = ["navier_stokes", "kelvin_voigt"]


def random_rotation(rng, dim):
    q, r = np.linalg.qr(rng.standard_normal((dim, dim)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def skew(rng, dim, omega):
    if dim == 2:
        return omega * np.array([[0.0, -1.0], [1.0, 0.0]])
    w = omega * rng.standard_normal(3) / np.sqrt(3)
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class Mesh:
    """A 3-element beam mesh, rotated, translated and randomly deformed (det J > 0 checked)."""

    def __init__(self, dim, seed=0, amplitude=0.05, rule=None, n=3):
        rng = np.random.default_rng(seed)
        self.dim = dim
        mod = beam3d if dim == 3 else beam2d
        self.kern = viscous if dim == 3 else viscous2d
        nodes, conn = mod.straight_mesh(0.9, n)
        ref = (mod.element_vectors(nodes, conn), mod.element_lengths(nodes, conn))
        self.G, self.wdet = mod.reference_data(*ref, width=WIDTH, height=HEIGHT,
                                               rule=rule or ((5, 3, 3) if dim == 3 else (5, 3)))
        self.cnv = mod.node_vector_connectivity(conn)
        self.vpn = mod.VECTORS_PER_NODE
        R = random_rotation(rng, dim)
        e = nodes.reshape(-1, dim) @ R.T
        e[:: self.vpn] += rng.standard_normal(dim)                  # positions: translate
        noise = amplitude * rng.standard_normal(e.shape)
        noise[:: self.vpn] *= 0.3                                   # ~ element length
        self.e = e + noise
        J = np.einsum("eai,eqaj->eqij", self.e[self.cnv], self.G)
        assert np.linalg.det(J).min() > 0.2
        self.rng = rng

    def rates(self, scale=1.0):
        return scale * self.rng.standard_normal(self.e.shape)

    def rigid_rates(self, W, v):
        """ė_a = W e_a for gradient vectors and v + W e_a for positions (rigid motion)."""
        ed = self.e @ W.T
        ed[:: self.vpn] += v
        return ed

    def forces(self, e, ed, law, params):
        ne, na = self.cnv.shape
        out = np.full((ne, na, self.dim), np.nan)
        self.kern.viscous_forces(e, ed, self.cnv, self.G, self.wdet, law, params, out)
        return out

    def tangents(self, e, ed, law, params):
        ne, na = self.cnv.shape
        n = self.dim * na
        Kde = np.full((ne, n, n), np.nan)
        Kded = np.full((ne, n, n), np.nan)
        self.kern.viscous_tangents(e, ed, self.cnv, self.G, self.wdet, law, params, Kde, Kded)
        return Kde, Kded

    def power(self, e, ed, law, params):
        Q = self.forces(e, ed, law, params)
        return float(np.sum(Q * ed[self.cnv]))


# --------------------------------------------------------------------------- tangents

@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("law,params", DAMPING_LAWS + [(viscous.VISCOUS_KELVIN_VOIGT, KV_NEG_XI)],
                         ids=IDS + ["kelvin_voigt_neg_xi"])
def test_tangents_match_central_differences(dim, law, params):
    m = Mesh(dim, seed=1)
    ed = m.rates()
    Kde, Kded = m.tangents(m.e, ed, law, params)
    ne, na = m.cnv.shape
    h = 1e-6
    fd_de = np.zeros_like(Kde)
    fd_ded = np.zeros_like(Kded)
    for el in range(ne):          # perturb element-local dof only (nodes are shared)
        for a in range(na):
            for i in range(dim):
                k = m.cnv[el, a]
                for which, fd in ((0, fd_de), (1, fd_ded)):
                    xp = [m.e.copy(), ed.copy()]
                    xm = [m.e.copy(), ed.copy()]
                    xp[which][k, i] += h
                    xm[which][k, i] -= h
                    dQ = m.forces(*xp, law, params)[el] - m.forces(*xm, law, params)[el]
                    fd[el, :, dim * a + i] = dQ.reshape(-1) / (2 * h)
    for el in range(ne):
        assert np.linalg.norm(Kde[el] - fd_de[el]) < 1e-6 * np.linalg.norm(Kde[el])
        assert np.linalg.norm(Kded[el] - fd_ded[el]) < 1e-6 * np.linalg.norm(Kded[el])
        assert np.allclose(Kded[el], Kded[el].T, rtol=0, atol=1e-13 * np.abs(Kded[el]).max())
        # ∂Q/∂e is genuinely non-symmetric at a general state
        assert np.linalg.norm(Kde[el] - Kde[el].T) > 1e-3 * np.linalg.norm(Kde[el])
    # forces are linear in ė: Q = (∂Q/∂ė) ė exactly
    Q = m.forces(m.e, ed, law, params)
    Qlin = np.einsum("eij,ej->ei", Kded, ed[m.cnv].reshape(ne, -1)).reshape(Q.shape)
    assert np.allclose(Q, Qlin, rtol=0, atol=1e-12 * np.abs(Q).max())


# --------------------------------------------------------------------------- objectivity

@pytest.mark.parametrize("dim", [3, 2])
def test_rigid_motion_of_deformed_body_is_force_free(dim):
    """ė of a rigid motion (ω = 200 rad/s, |v| ~ 10 m/s) of an arbitrarily deformed mesh:
    ε̇ = 0, Q_v = 0 and zero power for both damping laws, to round-off."""
    m = Mesh(dim, seed=2, amplitude=0.1)
    W = skew(m.rng, dim, 200.0)
    v = 10.0 * m.rng.standard_normal(dim)
    ed = m.rigid_rates(W, v)
    # reference magnitudes: a deformation rate of the same size
    ed_def = m.rates(np.abs(ed).max())
    rate = m.kern.strain_rate_at_points(m.e, ed, m.cnv, m.G)
    rate_def = m.kern.strain_rate_at_points(m.e, ed_def, m.cnv, m.G)
    assert np.abs(rate).max() < 1e-13 * np.abs(rate_def).max()
    for law, params in DAMPING_LAWS + [(viscous.VISCOUS_NAVIER_STOKES, NS_PAPER)]:
        Q = m.forces(m.e, ed, law, params)
        Qdef = m.forces(m.e, ed_def, law, params)
        assert np.abs(Q).max() < 1e-12 * np.abs(Qdef).max()
        p = m.kern.dissipation(m.e, ed, m.cnv, m.G, m.wdet, law, params)
        assert abs(p) < 1e-12 * m.kern.dissipation(m.e, ed_def, m.cnv, m.G, m.wdet, law, params)
        # superposing the rigid rate on a deformation rate changes nothing
        Qsum = m.forces(m.e, ed_def + ed, law, params)
        assert np.allclose(Qsum, Qdef, rtol=0, atol=1e-12 * np.abs(Qdef).max())
    # zero rate: exactly zero
    zero = np.zeros_like(ed)
    assert not np.any(m.kern.strain_rate_at_points(m.e, zero, m.cnv, m.G))
    assert not np.any(m.forces(m.e, zero, *DAMPING_LAWS[0]))


# --------------------------------------------------------------------------- dissipation

@pytest.mark.parametrize("dim", [3, 2])
def test_dissipation_is_nonnegative_and_equals_power(dim):
    lowest = np.inf
    ns_min_bulk = ns.navier_stokes_params(10.0, -20.0 / 3 + 1e-9)          # λ + 2μ/3 ≈ 0
    laws = DAMPING_LAWS + [(viscous.VISCOUS_KELVIN_VOIGT, KV_NEG_XI),
                       (viscous.VISCOUS_NAVIER_STOKES, ns_min_bulk)]
    for seed in range(25):
        m = Mesh(dim, seed=100 + seed, amplitude=0.1, rule=(4, 2, 2) if dim == 3 else (4, 2))
        for _ in range(4):
            ed = m.rates(10.0 ** m.rng.uniform(-2, 2))
            for law, params in laws:
                p = m.kern.dissipation(m.e, ed, m.cnv, m.G, m.wdet, law, params)
                assert p == pytest.approx(m.power(m.e, ed, law, params), rel=1e-11)
                lowest = min(lowest, p / np.sum(ed * ed))
    assert lowest > 0.0


# --------------------------------------------------------------------------- stresses

def test_stress_at_points_matches_eq13_and_forces_match_eq14():
    """λ = 0: S_v = 2μ det J C⁻¹ ε̇ C⁻¹ at every point (eq. 13), and Q_a = Σ wdet (J S_v) G_a."""
    m = Mesh(3, seed=3, amplitude=0.1)
    ed = m.rates()
    mu = NS_PAPER[1]
    J = np.einsum("eai,eqaj->eqij", m.e[m.cnv], m.G)
    Jd = np.einsum("eai,eqaj->eqij", ed[m.cnv], m.G)
    Ci = np.linalg.inv(np.einsum("eqki,eqkj->eqij", J, J))
    Ed = 0.5 * (np.swapaxes(Jd, -1, -2) @ J + np.swapaxes(J, -1, -2) @ Jd)
    S = 2 * mu * np.linalg.det(J)[..., None, None] * Ci @ Ed @ Ci
    idx = ([0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2])
    Sk = viscous.viscous_stress_at_points(m.e, ed, m.cnv, m.G, viscous.VISCOUS_NAVIER_STOKES,
                                          NS_PAPER)
    assert np.allclose(Sk, S[..., idx[0], idx[1]], rtol=0, atol=1e-12 * np.abs(S).max())
    assert np.allclose(viscous.strain_rate_at_points(m.e, ed, m.cnv, m.G), Ed[..., idx[0], idx[1]],
                       rtol=0, atol=1e-13 * np.abs(Ed).max())
    Q = np.einsum("eq,eqij,eqjk,eqak->eai", m.wdet, J, S, m.G)
    Qk = m.forces(m.e, ed, viscous.VISCOUS_NAVIER_STOKES, NS_PAPER)
    assert np.allclose(Qk, Q, rtol=0, atol=1e-12 * np.abs(Q).max())


def test_planar_kernels_match_3d_plane_motion():
    """A planar motion of the 3D beam (z-gradients fixed, no z rates) equals the 2D kernels
    times the same thickness: the planar assumption of `viscous2d`."""
    m2 = Mesh(2, seed=4, amplitude=0.05, rule=(5, 3))
    nodes, conn = beam3d.straight_mesh(0.9, 3)
    G3, w3 = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                   beam3d.element_lengths(nodes, conn), width=HEIGHT,
                                   height=WIDTH, rule=(5, 3, 3))
    # beam3d y ↔ beam2d y (height HEIGHT), z is the thickness WIDTH
    e3 = nodes.copy()
    ed3 = np.zeros_like(e3)
    e2 = m2.e.reshape(-1, 3, 2)
    ed2 = m2.rates().reshape(-1, 3, 2)
    e3[:, :3, :2] = e2
    ed3[:, :3, :2] = ed2
    e3[:, :3, 2] = 0.0
    for law, params in DAMPING_LAWS:
        Q2 = m2.forces(e2.reshape(-1, 2), ed2.reshape(-1, 2), law, params)
        cnv3 = beam3d.node_vector_connectivity(conn)
        Q3 = np.empty((3, 8, 3))
        viscous.viscous_forces(e3.reshape(-1, 3), ed3.reshape(-1, 3), cnv3, G3, w3, law, params,
                               Q3)
        # 3D node vectors (r, r_x, r_y) of each node ↔ the 2D ones; no out-of-plane force on
        # them and no in-plane force on r_z (σ33 = λ tr D loads r_z along z, but ṙ_z = 0: no work)
        assert np.abs(Q3[:, [0, 1, 2, 4, 5, 6], 2]).max() < 1e-12 * np.abs(Q3).max()
        assert np.abs(Q3[:, [3, 7], :2]).max() < 1e-12 * np.abs(Q3).max()
        assert np.allclose(Q3[:, [0, 1, 2, 4, 5, 6], :2], Q2, rtol=0, atol=1e-10 * np.abs(Q2).max())


def test_planar_params():
    assert np.allclose(plane_params([0.0, 5.0], "stress"), [0.0, 5.0])
    assert np.allclose(plane_params([3.0, 5.0], "stress"), [2 * 3 * 5 / 13, 5.0])
    assert np.allclose(plane_params([3.0, 5.0], "strain"), [3.0, 5.0])
    with pytest.raises(ValueError):
        plane_params([3.0, 5.0], "membrane")


@pytest.mark.parametrize("dim", [3, 2])
def test_bad_damping_law_code_is_rejected(dim):
    m = Mesh(dim, seed=5)
    with pytest.raises(ValueError):
        m.forces(m.e, m.rates(), 7, NS_PARAMS)
