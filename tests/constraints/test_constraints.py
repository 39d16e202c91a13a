"""Constraint families: derivatives (C_q, C_t, Q_c of eq. 17) against finite differences,
exact satisfaction at constructed admissible configurations, and the rigid slider crank (§8.5)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ancf_petsc.constraints import (JOINTS, CrankDriver, Orthonormality, Pin, PrescribedMotion,
                                    Prismatic, Revolute3D, RigidAttachment, Slider, Spherical)
from ancf_petsc.constraints.base import (AffineConstraint, BilinearConstraint, ConstraintStack,
                                         orthonormal_complement)
from ancf_petsc.constraints.reference_node import node_coordinates, planar_rotation


def rotation(rng, d):
    if d == 2:
        return planar_rotation(rng.uniform(-np.pi, np.pi))
    return Rotation.random(random_state=rng).as_matrix()


def node(r, G):
    """Node coordinates [r, g₁, g₂, (g₃)] from position r and gradient columns G."""
    return np.concatenate([np.asarray(r, float), np.asarray(G, float).T.ravel()])


def stretched(rng, d):
    """An ANCF-like (non-orthonormal) gradient matrix: rotation × stretch/shear."""
    return rotation(rng, d) @ (np.eye(d) + 0.15 * rng.normal(size=(d, d)))


# ---------------------------------------------------------------------- cases
# Each case: (constraint, admissible(t) -> qs satisfying C(qs, t) = 0).

def case_pin(rng, d):
    u, p = rng.normal(size=d), rng.normal(size=d)
    c = Pin(2, p, d, u=u)

    def adm(t):
        G = stretched(rng, d)
        return node(p - G @ u, G)
    return c, adm


def case_pin_plain(rng, d):
    p = rng.normal(size=d)
    return Pin(0, p, d), lambda t: node(p, stretched(rng, d))


def case_spherical(rng, d):
    ui, uj = rng.normal(size=d), rng.normal(size=d)
    c = Spherical(4, 1, d, u_i=ui, u_j=uj)

    def adm(t):
        Gi, Gj, ri = stretched(rng, d), stretched(rng, d), rng.normal(size=d)
        return np.concatenate([node(ri, Gi), node(ri + Gi @ ui - Gj @ uj, Gj)])
    return c, adm


def case_prescribed(rng, d):
    comp = [0, 1]
    off, amp, w, ph, v = rng.normal(size=2), rng.normal(size=2), 3.0, rng.normal(size=2), 0.4
    c = PrescribedMotion(7, comp, d, offset=off, amplitude=amp, omega=w, phase=ph, velocity=v)

    def adm(t):
        q = rng.normal(size=d * (d + 1))
        q[comp] = off + v * t + amp * np.sin(w * t + ph)
        return q
    return c, adm


def case_crank(rng, d):
    w, th0 = 2.3, rng.uniform(-np.pi, np.pi)
    if d == 2:
        c = CrankDriver(1, w, 2, theta0=th0)
    else:
        c = CrankDriver(1, w, 3, theta0=th0, axis=rng.normal(size=3),
                        reference=rng.normal(size=3))

    def adm(t):
        G = stretched(rng, d)
        G[:, 0] = 1.3 * c.direction(t)
        return node(rng.normal(size=d), G)
    return c, adm


def case_slider(rng, d, prismatic=False):
    p0, u, ub = rng.normal(size=d), rng.normal(size=d), rng.normal(size=d)
    F = rotation(rng, d)
    if prismatic:
        c = Prismatic(6, p0, u, d, u=ub, orientation=F)
    else:
        c = Slider(6, p0, u, d, u=ub)

    def adm(t):
        # prismatic: gradients along F up to stretch (a₁ ∥ f₁, a₂ ∈ span(f₁, f₂))
        G = F @ np.triu(np.eye(d) + 0.2 * rng.normal(size=(d, d))) if prismatic \
            else stretched(rng, d)
        x = p0 + rng.normal() * u
        return node(x - G @ ub, G)
    return c, adm


def case_prismatic(rng, d):
    return case_slider(rng, d, prismatic=True)


def case_attachment(rng, d):
    ub, Gb = rng.normal(size=d), rng.normal(size=(d, d))
    c = RigidAttachment(9, 2, ub, d, G_bar=Gb)

    def adm(t):
        R, r = rotation(rng, d), rng.normal(size=d)
        return np.concatenate([node_coordinates(r, R), node(r + R @ ub, R @ Gb)])
    return c, adm


def case_orthonormality(rng, d):
    c = Orthonormality(0, d)
    return c, lambda t: node_coordinates(rng.normal(size=d), rotation(rng, d))


def case_revolute_ground(rng, d):
    ab = rng.normal(size=3)
    ab /= np.linalg.norm(ab)
    R0, p, ui = rotation(rng, 3), rng.normal(size=3), rng.normal(size=3)
    k = R0 @ ab
    c = Revolute3D(3, point=p, axis=ab, ground_axis=2.0 * k, u_i=ui)

    def adm(t):
        G = Rotation.from_rotvec(rng.normal() * k).as_matrix() @ R0 * 1.2   # spin + stretch
        return node(p - G @ ui, G)
    return c, adm


def case_revolute_nodes(rng, d):
    ai, aj = rng.normal(size=3), rng.normal(size=3)
    ai, aj = ai / np.linalg.norm(ai), aj / np.linalg.norm(aj)
    ui, uj = rng.normal(size=3), rng.normal(size=3)
    c = Revolute3D(0, 5, axis=ai, axis_j=aj, u_i=ui, u_j=uj)

    def adm(t):
        Ri, ri = rotation(rng, 3), rng.normal(size=3)
        k = Ri @ ai
        # R_j maps ā_j to k: align, then spin about k
        Rj = Rotation.align_vectors([k], [aj])[0].as_matrix()
        Rj = Rotation.from_rotvec(rng.normal() * k).as_matrix() @ Rj
        # node j: ANCF-like, stretched along ā_j and uniformly in ā_j⊥ (keeps A_j b̄ ⟂ k)
        Bb = orthonormal_complement(aj)
        Gj = Rj @ (0.9 * np.outer(aj, aj) + 1.1 * (Bb.T @ Bb))
        Gi = Ri * 1.05
        return np.concatenate([node(ri, Gi), node(ri + Gi @ ui - Gj @ uj, Gj)])
    return c, adm


CASES_BOTH = [case_pin, case_pin_plain, case_spherical, case_prescribed, case_crank, case_slider, case_prismatic, case_attachment,
              case_orthonormality]
CASES_3D = [case_revolute_ground, case_revolute_nodes]
PARAMS = ([pytest.param(f, d, id=f"{f.__name__[5:]}-{d}d") for f in CASES_BOTH for d in (2, 3)]
          + [pytest.param(f, 3, id=f"{f.__name__[5:]}-3d") for f in CASES_3D])


# ---------------------------------------------------------------------- checks
def rel(a, b, scale=0.0):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), scale, 1e-300)


def fd_jacobian(c, q, t, h=1e-6):
    J = np.empty((c.n_eq, q.size))
    for k in range(q.size):
        e = np.zeros(q.size)
        e[k] = h
        J[:, k] = (c.C(q + e, t) - c.C(q - e, t)) / (2 * h)
    return J


@pytest.mark.parametrize("factory,d", PARAMS)
def test_shapes_and_layout(factory, d):
    c, adm = factory(np.random.default_rng(0), d)
    q = adm(0.3)
    assert c.dim == d and c.n_sub == len(c.nodes) * d * (d + 1) == q.size
    assert c.C(q, 0.3).shape == (c.n_eq,)
    assert c.C_q(q, 0.3).shape == (c.n_eq, c.n_sub)
    assert c.C_t(q, 0.3).shape == (c.n_eq,)
    assert c.Q_c(q, q, 0.3).shape == (c.n_eq,)
    idx = c.coordinates(d * (d + 1))
    dpn = d * (d + 1)
    assert np.array_equal(idx, np.concatenate([n * dpn + np.arange(dpn) for n in c.nodes]))
    with pytest.raises(ValueError):
        c.coordinates(dpn + d)


@pytest.mark.parametrize("factory,d", PARAMS)
def test_admissible_configuration_satisfies_C(factory, d):
    rng = np.random.default_rng(1)
    c, adm = factory(rng, d)
    for t in (0.0, 0.37, 1.9):
        q = adm(t)
        assert np.max(np.abs(c.C(q, t))) < 1e-12 * max(1.0, np.abs(q).max())
    # and a generic configuration does not (each family constrains something)
    assert np.max(np.abs(c.C(rng.normal(size=c.n_sub), 0.37))) > 1e-3


@pytest.mark.parametrize("factory,d", PARAMS)
def test_jacobian_and_time_derivative_fd(factory, d):
    rng = np.random.default_rng(2)
    c, _ = factory(rng, d)
    for t in (0.0, 0.81):
        q = rng.normal(size=c.n_sub)
        Cq = c.C_q(q, t)
        assert rel(Cq, fd_jacobian(c, q, t)) < 1e-6
        h = 1e-6
        Ct_fd = (c.C(q, t + h) - c.C(q, t - h)) / (2 * h)
        assert rel(c.C_t(q, t), Ct_fd, scale=np.linalg.norm(Cq)) < 1e-6


def constraint_hessians(c):
    """ts_alpha's dispatch on the constraint shape before `Constraint.hessians` (kept here as
    the reference the method must reproduce)."""
    if isinstance(c, ConstraintStack):
        out, o = [], 0
        for p in c.parts:
            out += [(o + r, H) for r, H in constraint_hessians(p)]
            o += p.n_eq
        return out
    if isinstance(c, BilinearConstraint):
        H = np.einsum("kdi,kdj->kij", c.P, c.R)
        H = H + H.transpose(0, 2, 1)
        return [(r, H[r]) for r in range(c.n_eq)]
    assert isinstance(c, AffineConstraint)
    return []


@pytest.mark.parametrize("factory,d", PARAMS)
def test_hessians_fd_and_as_ts_alpha_had_them(factory, d):
    """hessians(): the rows with a second derivative, each ∂²C_row/∂qs² = ∂(C_q row)/∂qs by
    central differences (rows not listed: zero); the same numbers as ts_alpha's
    `constraint_hessians` (the dispatch it replaces)."""
    rng = np.random.default_rng(8)
    c, _ = factory(rng, d)
    H = dict(c.hessians())
    assert all(0 <= r < c.n_eq and M.shape == (c.n_sub, c.n_sub) for r, M in H.items())
    old = constraint_hessians(c)
    assert [r for r, _ in old] == sorted(H) and all(np.array_equal(M, H[r]) for r, M in old)
    q, h = rng.normal(size=c.n_sub), 1e-6
    fd = np.empty((c.n_eq, c.n_sub, c.n_sub))
    for k in range(c.n_sub):
        e = np.zeros(c.n_sub)
        e[k] = h
        fd[:, :, k] = (c.C_q(q + e, 0.3) - c.C_q(q - e, 0.3)) / (2 * h)
    for r in range(c.n_eq):
        assert np.abs(fd[r] - H.get(r, 0.0)).max() < 1e-7 * max(1.0, np.abs(fd[r]).max())


@pytest.mark.parametrize("factory,d", PARAMS)
def test_Qc_second_time_derivative(factory, d):
    """C_q q̈ − Q_c(q, q̇, t) = d²C/dt² along a smooth trajectory (eq. 17)."""
    rng = np.random.default_rng(3)
    c, _ = factory(rng, d)
    for t0 in (0.0, 0.55, 1.7):
        q0, v, a, j = (rng.normal(size=c.n_sub) for _ in range(4))
        traj = lambda s: q0 + v * s + 0.5 * a * s**2 + j * s**3 / 6.0
        f = lambda s: c.C(traj(s), t0 + s)
        h = 1e-3
        d2 = (-f(2 * h) + 16 * f(h) - 30 * f(0.0) + 16 * f(-h) - f(-2 * h)) / (12 * h * h)
        lhs = c.C_q(q0, t0) @ a - c.Q_c(q0, v, t0)
        scale = np.linalg.norm(c.C_q(q0, t0) @ a) + np.linalg.norm(c.Q_c(q0, v, t0))
        assert rel(lhs, d2, scale=scale) < 1e-6
        # velocity level along the same trajectory: dC/dt = C_q q̇ + C_t
        d1 = (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)
        assert rel(c.C_q(q0, t0) @ v + c.C_t(q0, t0), d1, scale=scale) < 1e-6


def test_registry_and_equation_counts():
    assert {"pin", "revolute", "spherical", "crank", "slider", "prismatic", "prescribed",
            "attachment"} <= set(JOINTS)
    rng = np.random.default_rng(4)
    counts = {(f.__name__[5:], d): f(rng, d)[0].n_eq for f in CASES_BOTH for d in (2, 3)}
    assert counts[("pin", 2)] == 2 and counts[("pin", 3)] == 3
    assert counts[("slider", 2)] == 1 and counts[("slider", 3)] == 2
    assert counts[("prismatic", 2)] == 2 and counts[("prismatic", 3)] == 5
    assert counts[("attachment", 2)] == 6 and counts[("attachment", 3)] == 12
    assert counts[("orthonormality", 2)] == 3 and counts[("orthonormality", 3)] == 6
    assert counts[("crank", 2)] == counts[("crank", 3)] == 1
    assert case_revolute_nodes(rng, 3)[0].n_eq == case_revolute_ground(rng, 3)[0].n_eq == 5


def test_revolute_rows_independent_at_rigid_configuration():
    """Position + axis rows of a node-to-node revolute joint between two reference nodes are
    independent (rank 5) and, with both orthonormalities, leave exactly one relative rotation."""
    rng = np.random.default_rng(5)
    c = Revolute3D(0, 1)
    R = rotation(rng, 3)
    q = np.concatenate([node_coordinates(np.zeros(3), R),
                        node_coordinates(np.zeros(3), R @ Rotation.from_rotvec([0, 0, .7]).as_matrix())])
    assert np.max(np.abs(c.C(q))) < 1e-14
    J = np.vstack([c.C_q(q),
                   np.hstack([Orthonormality(0, 3).C_q(q[:12]), np.zeros((6, 12))]),
                   np.hstack([np.zeros((6, 12)), Orthonormality(1, 3).C_q(q[12:])])])
    assert np.linalg.matrix_rank(c.C_q(q)) == 5
    assert np.linalg.matrix_rank(J) == 17     # 24 coordinates − 17 = 6 rigid + 1 joint dof
    s = np.linalg.svd(c.C_q(q), compute_uv=False)
    assert s.min() > 0.9                      # well conditioned


def test_crank_single_row_is_well_conditioned():
    """The crank row is a unit vector orthogonal to the normalization row of a₁ at the solution,
    and independent of all orthonormality rows (the driven body keeps one healthy row set)."""
    c = CrankDriver(0, np.pi, 2, theta0=0.3)
    q = node_coordinates([0.1, 0.2], planar_rotation(0.3 + np.pi * 0.4))
    assert abs(c.C(q, 0.4)[0]) < 1e-14
    row = c.C_q(q, 0.4)[0]
    assert np.isclose(np.linalg.norm(row), 1.0)
    On = Orthonormality(0, 2).C_q(q)
    assert abs(On[0] @ row) < 1e-14
    sv = np.linalg.svd(np.vstack([On, row]), compute_uv=False)
    assert sv.min() > 0.5


def test_prescribed_moving_base_of_section_8_2():
    """X = X₀ + A sin ωt with A = −0.02 m, ω = 2π rad/s (the §8.2 pendulum base)."""
    c = PrescribedMotion(0, 0, 3, offset=0.0, amplitude=-0.02, omega=2 * np.pi)
    for t in (0.1, 0.25, 0.6):
        x, xd, xdd = c.trajectory(t)
        assert np.isclose(x[0], -0.02 * np.sin(2 * np.pi * t))
        q = np.zeros(12)
        assert np.isclose(c.C_t(q, t)[0], -xd[0])
        assert np.isclose(c.Q_c(q, q, t)[0], 0.02 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t))


def test_attachment_from_configuration():
    rng = np.random.default_rng(6)
    for d in (2, 3):
        qr = node_coordinates(rng.normal(size=d), rotation(rng, d))
        qn = node(rng.normal(size=d), stretched(rng, d))
        c = RigidAttachment.from_configuration(4, 8, qr, qn, d)
        q = np.concatenate([qr, qn])
        assert np.max(np.abs(c.C(q))) < 1e-12
        # moves rigidly with the body
        R2, r2 = rotation(rng, d), rng.normal(size=d)
        A = qr[d:].reshape(d, d).T
        Gn = qn[d:].reshape(d, d).T
        q2 = np.concatenate([node_coordinates(r2, R2),
                             node(r2 + R2 @ c.u_bar, R2 @ np.linalg.solve(A, Gn))])
        assert np.max(np.abs(c.C(q2))) < 1e-12


def test_bad_input():
    with pytest.raises(ValueError):
        Spherical(1, 1, 3)
    with pytest.raises(ValueError):
        Pin(0, [0.0, 0.0], 3)
    with pytest.raises(ValueError):
        CrankDriver(0, 1.0, 3)                     # 3D needs an axis
    with pytest.raises(ValueError):
        Revolute3D(0)                              # ground needs point and axis
    with pytest.raises(ValueError):
        Pin(0, [0.0, 0.0], 2).C(np.zeros(5))


# ---------------------------------------------------------------------- §8.5 slider crank
A_CRANK, L_ROD, OMEGA = 0.15, 1.0, np.pi


def slider_crank():
    """Rigid planar slider crank on three reference nodes (6 coordinates each):
    node 0 crank (origin at the ground pivot), node 1 rod (origin at the crank pin),
    node 2 slider block (origin at the slider pin).

    equations                                         count
      crank:  pin to ground O, orthonormality, driver   2 + 3 + 1
      rod:    orthonormality, revolute to crank pin     3 + 2
      slider: orthonormality, revolute to rod tip,      3 + 2
              prismatic on the x axis                   1 + 1
    → 18 coordinates, 18 equations, 0 degrees of freedom (kinematically driven).
    """
    d = 2
    return [Pin(0, [0.0, 0.0], d), Orthonormality(0, d), CrankDriver(0, OMEGA, d, theta0=0.0),
            Orthonormality(1, d), Spherical(0, 1, d, u_i=[A_CRANK, 0.0]),
            Orthonormality(2, d), Spherical(1, 2, d, u_i=[L_ROD, 0.0]),
            Prismatic(2, [0.0, 0.0], [1.0, 0.0], d)]


def assemble(cons, q, t, qdot=None):
    n_eq = sum(c.n_eq for c in cons)
    C, Cq, Ct, Qc = np.empty(n_eq), np.zeros((n_eq, q.size)), np.empty(n_eq), np.empty(n_eq)
    row = 0
    for c in cons:
        idx = c.coordinates(6)
        sl = slice(row, row + c.n_eq)
        C[sl], Ct[sl] = c.C(q[idx], t), c.C_t(q[idx], t)
        Cq[sl, idx] = c.C_q(q[idx], t)
        if qdot is not None:
            Qc[sl] = c.Q_c(q[idx], qdot[idx], t)
        row += c.n_eq
    return C, Cq, Ct, Qc


def x_exact(theta):
    s, c = np.sin(theta), np.cos(theta)
    D = np.sqrt(L_ROD**2 - A_CRANK**2 * s**2)
    x = A_CRANK * c + D
    x1 = -A_CRANK * s - A_CRANK**2 * s * c / D
    x2 = (-A_CRANK * c - A_CRANK**2 * (c * c - s * s) / D
          - A_CRANK**4 * s * s * c * c / D**3)
    return x, OMEGA * x1, OMEGA**2 * x2


def test_rigid_slider_crank_kinematics():
    cons = slider_crank()
    n_q, n_eq = 18, sum(c.n_eq for c in cons)
    assert n_eq == n_q                                   # 0 dof: kinematically driven
    eye = np.eye(2)
    # initial configuration: rod horizontal (θ = 0)
    q = np.concatenate([node_coordinates([0, 0], eye), node_coordinates([A_CRANK, 0], eye),
                        node_coordinates([A_CRANK + L_ROD, 0], eye)])
    assert np.max(np.abs(assemble(cons, q, 0.0)[0])) < 1e-15
    checked = 0
    for t in np.linspace(0.0, 2.0, 41):                   # one crank revolution, Δθ = π/20
        for _ in range(20):                               # Newton (eq. 18 with all dependent)
            C, Cq, _, _ = assemble(cons, q, t)
            dq = np.linalg.solve(Cq, -C)
            q += dq
            if np.linalg.norm(dq) < 1e-14:
                break
        C, Cq, Ct, _ = assemble(cons, q, t)
        assert np.max(np.abs(C)) < 1e-13
        assert np.linalg.matrix_rank(Cq) == n_q
        qdot = np.linalg.solve(Cq, -Ct)                   # eq. 19
        Qc = assemble(cons, q, t, qdot)[3]
        qddot = np.linalg.solve(Cq, Qc)                   # eq. 17 (constraint rows)
        x, xd, xdd = x_exact(OMEGA * t)
        assert abs(q[12] - x) < 1e-10 and abs(q[13]) < 1e-12
        assert abs(qdot[12] - xd) < 1e-10
        assert abs(qddot[12] - xdd) < 1e-9
        # the crank pin is at a(cos θ, sin θ) and the rod frame points at the slider
        th = OMEGA * t
        assert np.allclose(q[6:8], A_CRANK * np.array([np.cos(th), np.sin(th)]), atol=1e-12)
        a1 = q[8:10]
        assert np.allclose(q[6:8] + L_ROD * a1, q[12:14], atol=1e-12)
        checked += 1
    assert checked == 41
