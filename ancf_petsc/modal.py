"""Modal analysis of the linearized model: which (high-frequency) ANCF modes exist, and how
strongly the scene's damping acts on each (the paper's title question).

At a configuration e* (the reference, or a static equilibrium) with zero velocity the
constraint-eliminated equations linearize to M δë + C δė + K δe = 0 with K = ∂R/∂e,
C = ∂R/∂ė (the viscous tangent; zero without damping) and the constant M. The undamped
problem K φ = ω² M φ is solved densely on rank 0 (scipy ``eigh``; meant for the beam and
plate models of the paper, a few thousand coordinates), and each mass-normalized mode gets

- the modal damping ratio ζ = φᵀ C φ / (2 ω) (exact for classically damped systems, the
  first-order estimate otherwise), and
- its *cross-section fraction*: the share of the mode's squared linearized Green–Lagrange
  strain (integrated over the volume) in the cross-section components — ε_yy, ε_zz, ε_yz of
  3D beams, ε_yy of planar beams, ε_zz of plates. It is near 0 for bending, axial and torsion
  modes and near 1 for the coupled cross-section deformation modes that the continuum
  ANCF elements add at high frequency (paper §1, §8).

Constrained models (joints, rigid bodies: C(q, t) = 0 besides the eliminated clamps) have the
constrained modes: with the columns of N an orthonormal basis of the null space of C_q at e*
(dense SVD on rank 0), δe = N δp, and the stiffness includes the geometric term of the
constraint reactions, K + ∂(C_qᵀλ)/∂q with λ the least-squares solution of C_qᵀλ = −R(e*)
(zero at a load-free configuration; at an equilibrium it is exact); so Nᵀ K N ψ = ω² Nᵀ M N ψ,
φ = N ψ, and the damping ratios use Nᵀ C N. Zero frequencies are the mechanism's rigid
degrees of freedom (a driven mechanism has none).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .kernels import ELASTIC


def gather_dense(A: PETSc.Mat) -> np.ndarray | None:
    """The whole matrix as a dense array on rank 0 (None elsewhere)."""
    comm = A.getComm().tompi4py()
    ai, aj, av = A.getValuesCSR()
    lo, hi = A.getOwnershipRange()
    parts = comm.gather((lo, hi, ai, aj, av), root=0)
    if comm.rank != 0:
        return None
    n = A.getSize()[0]
    out = np.zeros((n, n))
    for lo, hi, ai, aj, av in parts:
        rows = np.repeat(np.arange(lo, hi), np.diff(ai))
        out[rows, aj] = av
    return out


CROSS_SECTION = {"beam3d": (1, 2, 5), "beam2d": (1,), "plate": (2,)}
"""Voigt indices of the cross-section strain components per element family."""


def cross_section_fractions(model, shapes: np.ndarray, x_full: np.ndarray,
                            eq: np.ndarray) -> np.ndarray:
    """Cross-section share of ∫|δε|² dV0 of each mode (serial, on the whole mesh; ``eq``:
    :meth:`~ancf_petsc.assembly.dofmap.DofMap.global_eq`)."""
    dm = model.dofmap
    free = eq >= 0
    num = np.zeros(shapes.shape[1])
    den = np.zeros(shapes.shape[1])
    kern = ELASTIC[dm.vdim]
    h = 1e-7
    for b in model.bodies:
        if b.rigid:                                   # no strain in a rigid body
            continue
        mesh = b.mesh
        sl = slice(0, len(b.conn))
        e0_el = b.element.element_vectors(b.nodes_e0, b.conn)
        G, wdet = b.element.reference_data(e0_el, rule=mesh.rule, **mesh.geometry(sl))
        conn_nv = b.element.node_vector_connectivity(b.conn)
        cs = list(CROSS_SECTION[b.element.NAME])
        lo = b.node_offset * dm.dofs_per_node
        hi = lo + b.n_nodes * dm.dofs_per_node
        for k in range(shapes.shape[1]):
            phi = np.zeros(eq.size)
            phi[free] = shapes[eq[free], k]
            ep = (x_full + h * phi)[lo:hi].reshape(-1, dm.vdim)
            em = (x_full - h * phi)[lo:hi].reshape(-1, dm.vdim)
            de = (kern.strain_at_points(ep, conn_nv, G) - kern.strain_at_points(em, conn_nv, G)) / (2 * h)
            sq = de**2
            sq[..., dm.vdim:] *= 2.0                       # shear components count twice in ε:ε
            num[k] += np.einsum("eq,eq->", wdet, sq[..., cs].sum(axis=-1))
            den[k] += np.einsum("eq,eq->", wdet, sq.sum(axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


def full_coordinates(model, x: PETSc.Vec) -> np.ndarray:
    """All coordinates (fixed ones at their prescribed values) on every rank."""
    sc, xa = PETSc.Scatter.toAll(x)
    sc.scatter(x, xa, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    eq = model.dofmap.global_eq()
    out = model.e_ref.copy()
    out[eq >= 0] = xa.getArray()[eq[eq >= 0]]
    return out


class NoModes(ValueError):
    """The model has no degree of freedom (raised on every rank)."""


def constraint_basis(model, x: PETSc.Vec):
    """(N, H) on rank 0 (None elsewhere): N (n, n − rank C_q) an orthonormal basis of the null
    space of C_q at ``x`` (t = 0), H = ∂(C_qᵀλ)/∂q (n, n) with λ from C_qᵀλ = −R(x) in the
    least-squares sense, by central differences of C_q (exact for the affine and bilinear
    joints of the library: C_q is then affine in q). Collective."""
    from .assembly.constraint_set import ConstraintSet

    cs = ConstraintSet(model, model.constraints)
    comm = model.comm.tompi4py()
    R = x.duplicate()
    v = x.duplicate()
    v.set(0.0)
    model.residual(0.0, x, v, R)
    sc, Ra = PETSc.Scatter.toZero(R)
    sc.scatter(R, Ra, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    cs.evaluate(0.0, x)
    Cq = cs.gather_cq_dense()
    lam = None
    if comm.rank == 0:
        import scipy.linalg

        lam = np.linalg.lstsq(Cq.T, -Ra.getArray(), rcond=None)[0]
        N = scipy.linalg.null_space(Cq, rcond=1e-10)
    lam = comm.bcast(lam)
    n = x.getSize()
    if comm.bcast(N.shape[1] if comm.rank == 0 else None) == 0:
        cs.destroy()
        raise NoModes("the constraints leave the scene no degree of freedom: there are no "
                      "modes (a fully driven mechanism of rigid bodies)")
    H = np.zeros((n, n)) if comm.rank == 0 else None
    if np.any(lam != 0.0):
        h = 1e-6 * max(1.0, x.norm(PETSc.NormType.INFINITY))
        lo, hi = x.getOwnershipRange()
        xp = x.duplicate()
        for j in range(n):
            cols = []
            for sign in (1.0, -1.0):
                x.copy(xp)
                if lo <= j < hi:
                    xp.setValue(j, sign * h, addv=PETSc.InsertMode.ADD_VALUES)
                xp.assemble()
                cs.evaluate(0.0, xp)
                d = cs.gather_cq_dense()
                cols.append(None if d is None else d.T @ lam)
            if H is not None:
                H[:, j] = (cols[0] - cols[1]) / (2 * h)
        xp.destroy()
    for o in (R, v, Ra, sc):
        o.destroy()
    cs.destroy()
    return (N, H) if comm.rank == 0 else (None, None)


def modal_analysis(model, x: PETSc.Vec, n_modes: int = 10):
    """Frequencies, mass-normalized shapes, damping ratios and cross-section fractions.

    Returns a dict on rank 0 (None on the other ranks). Collective.
    """
    if x.getSize() == 0:
        raise NoModes("every coordinate is clamped: there are no modes")
    x_full = full_coordinates(model, x)
    eq = model.dofmap.global_eq()
    v = x.duplicate()
    v.set(0.0)
    K, J1 = model.create_mat(), model.create_mat()
    model.jacobian(0.0, x, v, 0.0, 0.0, K)
    model.jacobian(0.0, x, v, 1.0, 0.0, J1)          # K + C
    N, H = constraint_basis(model, x) if model.constraints else (None, None)
    Kd, J1d, Md = gather_dense(K), gather_dense(J1), gather_dense(model.mass.mat)
    for o in (K, J1, v):
        o.destroy()
    if Kd is None:
        return None
    import scipy.linalg

    Cd = J1d - Kd
    if H is not None:
        Kd = Kd + H
    Ks = 0.5 * (Kd + Kd.T)
    n = Ks.shape[0]
    if N is not None:                                 # constrained modes: δe = N δp
        Ks, Md = N.T @ Ks @ N, N.T @ Md @ N
        Ks, Md = 0.5 * (Ks + Ks.T), 0.5 * (Md + Md.T)
    k = min(n_modes, Ks.shape[0])
    w2, psi = scipy.linalg.eigh(Ks, Md, subset_by_index=[0, k - 1])
    phi = psi if N is None else N @ psi
    omega = np.sqrt(np.clip(w2, 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, np.einsum("ik,ij,jk->k", phi, Cd, phi) / (2 * omega), 0.0)
    cross = cross_section_fractions(model, phi, x_full, eq)
    return {"omega": omega, "frequency_hz": omega / (2 * np.pi), "damping_ratio": zeta,
            "cross_section_fraction": cross, "shapes": phi, "n_coordinates": n,
            "n_dof": Ks.shape[0], "n_constraints": 0 if N is None else n - N.shape[1]}
