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


def cross_section_fractions(model, shapes: np.ndarray, x_full: np.ndarray) -> np.ndarray:
    """Cross-section share of ∫|δε|² dV0 of each mode (serial, on the whole mesh)."""
    dm = model.dofmap
    eq = dm.partition.eq
    free = eq >= 0
    num = np.zeros(shapes.shape[1])
    den = np.zeros(shapes.shape[1])
    kern = ELASTIC[dm.vdim]
    h = 1e-7
    for b in model.bodies:
        mesh = b.geometry["mesh"]
        sl = slice(0, len(b.conn))
        e0_el = b.element.element_vectors(b.nodes_e0, b.conn)
        G, wdet = b.element.reference_data(e0_el, *mesh.args(sl), rule=mesh.rule)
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
    eq = model.dofmap.partition.eq
    out = model.e_ref.copy()
    out[eq >= 0] = xa.getArray()[eq[eq >= 0]]
    return out


def modal_analysis(model, x: PETSc.Vec, n_modes: int = 10):
    """Frequencies, mass-normalized shapes, damping ratios and cross-section fractions.

    Returns a dict on rank 0 (None on the other ranks). Collective.
    """
    x_full = full_coordinates(model, x)
    v = x.duplicate()
    v.set(0.0)
    K, J1 = model.create_mat(), model.create_mat()
    model.jacobian(0.0, x, v, 0.0, 0.0, K)
    model.jacobian(0.0, x, v, 1.0, 0.0, J1)          # K + C
    Kd, J1d, Md = gather_dense(K), gather_dense(J1), gather_dense(model.mass.mat)
    for o in (K, J1, v):
        o.destroy()
    if Kd is None:
        return None
    import scipy.linalg

    Cd = J1d - Kd
    Ks = 0.5 * (Kd + Kd.T)
    n = Ks.shape[0]
    k = min(n_modes, n)
    w2, phi = scipy.linalg.eigh(Ks, Md, subset_by_index=[0, k - 1])
    omega = np.sqrt(np.clip(w2, 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, np.einsum("ik,ij,jk->k", phi, Cd, phi) / (2 * omega), 0.0)
    cross = cross_section_fractions(model, phi, x_full)
    return {"omega": omega, "frequency_hz": omega / (2 * np.pi), "damping_ratio": zeta,
            "cross_section_fraction": cross, "shapes": phi, "n_coordinates": n}
