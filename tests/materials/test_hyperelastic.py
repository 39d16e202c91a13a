"""Neo-Hookean and Mooney–Rivlin laws, `paper` and `isochoric` forms (eq. 16, DESIGN §3).

Pointwise S = ∂Ψ/∂E and D = ∂S/∂E by central differences; element tangent and force vs
differences of the kernels; stress-free reference, objectivity, homogeneous uniaxial stretch
against the analytical curves, and the unloaded contraction J ≈ 1 − φ/k of the paper forms.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from ancf_petsc.elements import beam3d
from ancf_petsc.kernels import elastic3d as continuum
from ancf_petsc.materials import laws
from ancf_petsc.materials.invariants import fill_tangent, inverse
from ancf_petsc.materials import mooney_rivlin as mr
from ancf_petsc.materials import neo_hookean as nh

WIDTH, HEIGHT = 0.1, 0.08
MU10, MU01 = 0.8e6, 0.2e6                      # Table 1
PHI = nh.phi_from_mooney_rivlin(MU10, MU01)    # same small-strain shear modulus (DESIGN §8)

NH_PAPER = laws.code("neo_hookean", "paper")
NH_ISO = laws.code("neo_hookean", "isochoric")
MR_PAPER = laws.code("mooney_rivlin", "paper")
MR_ISO = laws.code("mooney_rivlin", "isochoric")
LAWS = [NH_PAPER, NH_ISO, MR_PAPER, MR_ISO]
PAPER = {NH_PAPER, MR_PAPER}



def pointwise(point):
    """(Ψ(C, J, *p), S(C, J, *p), fill D(C, J, *p, D)) of a law-table point function."""
    def psi(C, dj, *p):
        return point(np.array(p), C, dj)[0]

    def pk2(C, dj, *p):
        return point(np.array(p), C, dj)[1]

    def tangent(C, dj, *args):
        *p, D = args
        fill_tangent(D, C, inverse(C, dj * dj), *point(np.array(p), C, dj)[2])
    return psi, pk2, tangent


# pointwise functions per law: (Ψ, S, D)
POINTWISE = {NH_PAPER: pointwise(nh.point_paper), NH_ISO: pointwise(nh.point_isochoric),
             MR_PAPER: pointwise(mr.point_paper), MR_ISO: pointwise(mr.point_isochoric)}

VI, VJ = [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]


def params(law, k_over_phi=20.0):
    k = k_over_phi * PHI
    return nh.params(PHI, k) if law in (NH_PAPER, NH_ISO) else mr.params(MU10, MU01, k)


def reference_stress(law):
    """S at C = I of the paper forms: φ I, resp. 2(μ10 + 2μ01) I."""
    return PHI if law == NH_PAPER else 2.0 * (MU10 + 2.0 * MU01)


def voigt(A):
    return A[VI, VJ]


def full(v):
    return np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])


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


def mesh(length=0.9, n=3, rule=(5, 3, 3)):
    nodes, conn = beam3d.straight_mesh(length, n)
    G, wdet = beam3d.reference_data(beam3d.element_vectors(nodes, conn),
                                    beam3d.element_lengths(nodes, conn),
                                    width=WIDTH, height=HEIGHT, rule=rule)
    return nodes, beam3d.node_vector_connectivity(conn), G, wdet


def forces(e_nv, cnv, G, wdet, law, p):
    out = np.empty((cnv.shape[0], cnv.shape[1], 3))
    continuum.internal_forces(e_nv, cnv, G, wdet, law, p, out)
    return out


def assemble(cnv, Qel, n_vectors):
    Q = np.zeros((n_vectors, 3))
    np.add.at(Q, cnv, Qel)
    return Q


def stress(law, p, F):
    """Pointwise S(F) through the kernel dispatch, as a 3×3 array."""
    return full(continuum.pk2_stress(law, p, tuple(np.asarray(F, dtype=float).ravel())))


# --------------------------------------------------------------------------- parameters

def test_params_helpers():
    assert np.array_equal(nh.params(2.0, 3.0), [2.0, 3.0])
    assert np.array_equal(mr.params(0.8, 0.2, 5.0), [0.8, 0.2, 5.0])
    assert nh.phi_from_mooney_rivlin(0.8e6, 0.2e6) == 2.0e6
    for bad in [(0.0, 1.0), (1.0, 0.0), (-1.0, 1.0), (np.nan, 1.0), (1.0, np.inf)]:
        with pytest.raises(ValueError):
            nh.params(*bad)
    for bad in [(0.0, 0.0, 1.0), (-1.0, 2.0, 1.0), (1.0, 0.2, 0.0), (1.0, np.nan, 1.0)]:
        with pytest.raises(ValueError):
            mr.params(*bad)


# --------------------------------------------------------------------------- pointwise

@pytest.mark.parametrize("law", LAWS)
def test_pointwise_stress_and_tangent_match_central_differences(law):
    """S_r = ∂Ψ/∂{E}_r and D[:, c] = ∂{S}/∂{E}_c with engineering shear components of E."""
    psi, pk2, tangent = POINTWISE[law]
    p = tuple(params(law))
    rng = np.random.default_rng(law)
    h = 1e-6

    def at(Cv):
        return tuple(Cv), np.sqrt(np.linalg.det(full(Cv)))

    for _ in range(5):
        F = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
        if np.linalg.det(F) < 0.2:
            continue
        Cv = voigt(F.T @ F)
        S = np.array(pk2(*at(Cv), *p))
        D = np.empty((6, 6))
        tangent(tuple(Cv), np.linalg.det(F), *p, D)
        dS = np.empty(6)
        Dfd = np.empty((6, 6))
        for c in range(6):
            d = np.zeros(6)
            d[c] = 2 * h if c < 3 else h        # δ{E}_c = h (engineering shear 2δE_ij = δC_ij)
            dS[c] = (psi(*at(Cv + d), *p) - psi(*at(Cv - d), *p)) / (2 * h)
            Dfd[:, c] = (np.array(pk2(*at(Cv + d), *p)) - np.array(pk2(*at(Cv - d), *p))) / (2 * h)
        assert np.linalg.norm(dS - S) < 1e-6 * np.linalg.norm(S)
        assert np.linalg.norm(D - Dfd) < 1e-6 * np.linalg.norm(D)
        assert np.array_equal(D, D.T)
        # the kernel dispatch reaches the same functions
        Jt = tuple(F.ravel())
        Sk = np.array(continuum.pk2_stress(law, np.array(p), Jt))
        assert np.abs(Sk - S).max() < 1e-12 * np.abs(S).max()
        assert np.isclose(continuum.energy_density(law, np.array(p), Jt), psi(*at(Cv), *p),
                          rtol=1e-12)
        Dk = np.empty((6, 6))
        continuum.material_tangent(law, np.array(p), Jt, Dk)
        assert np.allclose(Dk, D, rtol=1e-12, atol=1e-12 * np.abs(D).max())


@pytest.mark.parametrize("law", LAWS)
def test_reference_stress(law):
    """Paper forms: S(I) = φ I, resp. 2(μ10 + 2μ01) I; isochoric forms: S(I) = 0, Ψ(I) = 0.
    At C = I both forms share the tangent λ 1⊗1 + 2G 𝕀 with G = φ (resp. 2(μ10 + μ01)) for the
    isochoric forms, and with volumetric part k 1⊗1 for all."""
    p = params(law)
    S = stress(law, p, np.eye(3))
    s0 = reference_stress(law) if law in PAPER else 0.0
    assert np.allclose(S, s0 * np.eye(3), rtol=1e-14, atol=1e-9 * PHI)
    if law not in PAPER:
        assert abs(continuum.energy_density(law, p, tuple(np.eye(3).ravel()))) < 1e-9 * PHI
        D = np.empty((6, 6))
        continuum.material_tangent(law, p, tuple(np.eye(3).ravel()), D)
        k = p[-1]
        lam = k - 2.0 * PHI / 3.0
        D_lin = np.zeros((6, 6))
        D_lin[:3, :3] = lam
        D_lin[range(3), range(3)] += 2.0 * PHI
        D_lin[range(3, 6), range(3, 6)] = PHI
        assert np.allclose(D, D_lin, rtol=1e-12, atol=1e-12 * k)


# --------------------------------------------------------------------------- element level

def deformed(seed, amplitude=3e-2):
    rng = np.random.default_rng(seed)
    nodes, cnv, G, wdet = mesh()
    cur = transform(nodes, random_rotation(rng), rng.standard_normal(3))
    e_nv = cur.reshape(-1, 3) + amplitude * rng.standard_normal((cur.size // 3, 3))
    return e_nv, cnv, G, wdet


@pytest.mark.parametrize("law", LAWS)
def test_element_tangent_matches_central_differences(law):
    e_nv, cnv, G, wdet = deformed(seed=10 + law)
    p = params(law)
    ne, na = cnv.shape
    K = np.full((ne, 3 * na, 3 * na), np.nan)
    continuum.internal_tangents(e_nv, cnv, G, wdet, law, p, K)
    h = 1e-6
    Kfd = np.zeros_like(K)
    for el in range(ne):          # perturb the element-local dof only (shared nodes)
        for a in range(na):
            for i in range(3):
                ep, em = e_nv.copy(), e_nv.copy()
                ep[cnv[el, a], i] += h
                em[cnv[el, a], i] -= h
                Kfd[el, :, 3 * a + i] = ((forces(ep, cnv, G, wdet, law, p)
                                          - forces(em, cnv, G, wdet, law, p))[el] / (2 * h)).ravel()
    for el in range(ne):
        assert np.linalg.norm(K[el] - Kfd[el]) < 1e-6 * np.linalg.norm(K[el])
        assert np.allclose(K[el], K[el].T, rtol=0, atol=1e-12 * np.abs(K[el]).max())


@pytest.mark.parametrize("law", LAWS)
def test_force_is_energy_gradient(law):
    e_nv, cnv, G, wdet = deformed(seed=20 + law)
    p = params(law)
    Q = assemble(cnv, forces(e_nv, cnv, G, wdet, law, p), e_nv.shape[0])
    h = 1e-6
    Qfd = np.zeros_like(Q)
    for k in range(e_nv.shape[0]):
        for i in range(3):
            ep, em = e_nv.copy(), e_nv.copy()
            ep[k, i] += h
            em[k, i] -= h
            Qfd[k, i] = (continuum.elastic_energy(ep, cnv, G, wdet, law, p)
                         - continuum.elastic_energy(em, cnv, G, wdet, law, p)) / (2 * h)
    assert np.linalg.norm(Q - Qfd) < 1e-6 * np.linalg.norm(Q)


@pytest.mark.parametrize("law", LAWS)
def test_reference_and_rigid_motion(law):
    """Isochoric: no force at the reference nor after a rigid motion. Paper: the reference
    force is that of S = s₀ I, and forces rotate with the body, Q_a(R e + b) = R Q_a(e)."""
    rng = np.random.default_rng(30 + law)
    nodes, cnv, G, wdet = mesh()
    p = params(law)
    scale = PHI * WIDTH * HEIGHT
    R, b = random_rotation(rng), 10 * rng.standard_normal(3)
    Q0 = forces(nodes.reshape(-1, 3), cnv, G, wdet, law, p)
    Qr = forces(transform(nodes, R, b).reshape(-1, 3), cnv, G, wdet, law, p)
    if law in PAPER:
        # S = s₀ I, J = I: Q_a = s₀ ∫ G_a dV
        s0 = reference_stress(law)
        Q_ref = s0 * np.einsum("eq,eqai->eai", wdet, G)
        assert np.allclose(Q0, Q_ref, rtol=1e-12, atol=1e-9 * scale)
        assert np.abs(Q0).max() > 1e-3 * scale
        assert np.allclose(Qr, Q0 @ R.T, rtol=0, atol=1e-9 * scale)
        # and for a deformed state
        e_nv = nodes + 3e-2 * rng.standard_normal(nodes.shape)
        Qd = forces(e_nv.reshape(-1, 3), cnv, G, wdet, law, p)
        Qdr = forces(transform(e_nv, R, b).reshape(-1, 3), cnv, G, wdet, law, p)
        assert np.allclose(Qdr, Qd @ R.T, rtol=0, atol=1e-9 * np.abs(Qd).max())
    else:
        assert np.abs(Q0).max() < 1e-9 * scale
        assert np.abs(Qr).max() < 1e-9 * scale
        assert abs(continuum.elastic_energy(transform(nodes, R, b).reshape(-1, 3), cnv, G, wdet,
                                            law, p)) < 1e-9 * scale


# --------------------------------------------------------------------------- uniaxial stretch

def incompressible_curve(law, lam):
    """First PK axial stress for k → ∞ (λt = λ^(−1/2)); the same for both forms, since
    Ī = I at J = 1 and the pressure is a Lagrange multiplier:
    neo-Hookean P = φ(λ − λ⁻²), Mooney–Rivlin P = 2(μ10 + μ01/λ)(λ − λ⁻²)."""
    if law in (NH_PAPER, NH_ISO):
        return PHI * (lam - lam**-2)
    return 2.0 * (MU10 + MU01 / lam) * (lam - lam**-2)


def lateral_stretch(law, p, lam):
    """λt with S22 = S33 = 0 under F = diag(λ, λt, λt)."""
    return brentq(lambda t: stress(law, p, np.diag([lam, t, t]))[1, 1], 0.2, 3.0,
                  xtol=1e-15, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("law", LAWS)
def test_uniaxial_stretch(law):
    """One element under diag(λ, λt, λt): tip force = P11·A; P → incompressible curve and
    J → 1 like 1/k. Paper neo-Hookean in closed form: J = 1 − φ/(kλ), P = φ(λ − J λ⁻²)."""
    nodes, cnv, G, wdet = mesh(length=1.0, n=1, rule=(3, 2, 2))
    area = WIDTH * HEIGHT
    stretches = np.linspace(0.7, 2.0, 8)
    prev_dJ = prev_dP = None
    for k_over_phi in (1e2, 1e4, 1e6):
        p = params(law, k_over_phi)
        dJ = np.empty_like(stretches)
        dP = np.empty_like(stretches)
        for n, lam in enumerate(stretches):
            lt = lateral_stretch(law, p, lam)
            F = np.diag([lam, lt, lt])
            S = stress(law, p, F)
            # the root is exact to round-off in λt, i.e. to ~k·eps in stress
            assert abs(S[2, 2]) < 1e-13 * p[-1] + 1e-9 * PHI
            assert np.abs(S - np.diag(np.diag(S))).max() < 1e-9 * PHI
            Q = forces(transform(nodes, F, np.zeros(3)).reshape(-1, 3), cnv, G, wdet, law, p)[0]
            P11 = Q[4, 0] / area                   # position vector of the tip node
            assert np.isclose(P11, lam * S[0, 0], rtol=1e-10, atol=1e-9 * PHI)
            assert np.isclose(Q[0, 0], -P11 * area, rtol=1e-10, atol=1e-9 * PHI * area)
            J = lam * lt * lt
            if law == NH_PAPER:
                J_exact = 1.0 - PHI / (p[1] * lam)
                assert np.isclose(J, J_exact, rtol=1e-13)
                assert np.isclose(P11, PHI * (lam - J_exact / lam**2), rtol=1e-9, atol=1e-9 * PHI)
            dJ[n] = abs(J - 1.0)
            dP[n] = abs(P11 - incompressible_curve(law, lam))
        assert dJ.max() < 2.0 / k_over_phi            # |J − 1| ~ |mean stress|/k
        assert dP.max() < 5.0 * PHI / k_over_phi      # P = P_inc + O(φ²/k)
        if prev_dJ is not None:                       # ×100 in k -> ÷100 in |J − 1| and error
            assert np.all((prev_dJ / dJ > 50) & (prev_dJ / dJ < 200))
            assert np.all(dP < 0.02 * prev_dP + 1e-9 * PHI)
        prev_dJ, prev_dP = dJ, dP


# --------------------------------------------------------------------------- paper forms unloaded

@pytest.mark.parametrize("law", [NH_PAPER, MR_PAPER])
def test_paper_forms_contract_when_unloaded(law):
    """S(c I) = 0 for C = c I, J = c^(3/2): s₀ + k(J − 1) J^(1/3) = 0 (NH; MR with the c-dependent
    s₀ = 2μ10 + 4μ01 c) gives J = 1 − s₀/k + O((s₀/k)²). The element is force-free there."""
    nodes, cnv, G, wdet = mesh(length=1.0, n=1, rule=(3, 2, 2))
    s0 = reference_stress(law)
    for k_over_phi in (1e2, 1e3, 1e4):
        p = params(law, k_over_phi)
        k = p[-1]
        J = brentq(lambda j: stress(law, p, j ** (1.0 / 3.0) * np.eye(3))[0, 0], 0.5, 1.0,
                   xtol=1e-15, rtol=4 * np.finfo(float).eps)
        S = stress(law, p, J ** (1.0 / 3.0) * np.eye(3))
        assert np.abs(S).max() < 1e-8 * PHI
        eps = s0 / k
        assert abs(J - (1.0 - eps)) < 2.0 * eps**2
        Q = forces(transform(nodes, J ** (1.0 / 3.0) * np.eye(3), np.zeros(3)).reshape(-1, 3),
                   cnv, G, wdet, law, p)
        assert np.abs(Q).max() < 1e-8 * PHI * WIDTH * HEIGHT
