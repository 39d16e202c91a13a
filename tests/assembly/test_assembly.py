"""The PETSc layer: assembled residual, tangent and mass over ranks (serial and mpirun -n 2)."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.scene import parse_scene
from ancf_petsc.scene.builder import build_model

SCENE = """
[scene]
name = "t"
[materials.m]
law = "hooke"
density = 7800.0
young = 2.0e11
poisson = 0.3
[bodies.beam]
element = "beam3d"
material = "m"
length = 1.0
width = 0.1
height = 0.05
elements = 5
quadrature = [4, 2, 2]
{clamp}
[integrator]
method = "static"
t_end = 1.0
dt = 1.0
"""
CLAMP = '[[constraints]]\ntype = "clamp"\nbody = "beam"\nnode = 0\n'


def model(clamp=True, extra=""):
    return build_model(parse_scene(SCENE.format(clamp=CLAMP if clamp else "") + extra), PETSc.COMM_WORLD)


def global_array(v):
    """The whole vector on every rank (for small test systems)."""
    sc, out = PETSc.Scatter.toAll(v)
    sc.scatter(v, out, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    return out.getArray().copy()


def deformed_state(m, seed=0, amp=1e-2):
    x, _ = m.initial_state()
    rng = np.random.default_rng(seed)
    d = amp * rng.standard_normal(x.getSize())      # same on every rank
    lo, hi = x.getOwnershipRange()
    x.setValues(np.arange(lo, hi, dtype=PETSc.IntType), x.getArray() + d[lo:hi])
    x.assemble()
    return x


def test_reference_state_has_zero_residual():
    m = model()
    x, _ = m.initial_state()
    f = m.create_vec()
    m.residual(0.0, x, None, f)
    assert f.norm() < 1e-13 * 1e9      # round-off relative to E A = 1e9 N


def test_assembled_tangent_matches_finite_differences():
    m = model()
    x = deformed_state(m)
    J = m.create_mat()
    m.jacobian(0.0, x, None, 0.0, 0.0, J)
    n = x.getSize()
    f0, f1, xp = m.create_vec(), m.create_vec(), x.duplicate()
    rng = np.random.default_rng(1)
    for _ in range(3):
        d = rng.standard_normal(n)
        dv = x.duplicate()
        lo, hi = x.getOwnershipRange()
        dv.setValues(np.arange(lo, hi, dtype=PETSc.IntType), d[lo:hi])
        dv.assemble()
        h = 1e-6
        x.copy(xp); xp.axpy(h, dv); m.residual(0.0, xp, None, f1)
        x.copy(xp); xp.axpy(-h, dv); m.residual(0.0, xp, None, f0)
        fd = (f1 - f0) / (2 * h)
        Jd = J.createVecLeft(); J.mult(dv, Jd)
        assert (fd - Jd).norm() / Jd.norm() < 1e-6


def test_mass_of_rigid_translation():
    """vᵀ M v = ρ A L |v|² for a rigid translation (no eliminated coordinates)."""
    m = model(clamp=False)
    v = m.create_vec()
    dm = m.dofmap
    vel = np.array([1.0, -2.0, 0.5])
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    comp = dm.global_ldofs % dm.dofs_per_node                      # position dofs are 0, 1, 2
    vals = np.where(comp < 3, vel[np.minimum(comp, 2)], 0.0)
    v.setValues(dm.eq_loc[owned].astype(PETSc.IntType), vals[owned])
    v.assemble()
    Mv = v.duplicate()
    m.mass.mat.mult(v, Mv)
    mass = 7800.0 * 0.1 * 0.05 * 1.0
    assert v.dot(Mv) == pytest.approx(mass * vel @ vel, rel=1e-12)


def test_one_and_two_rank_assembly_agree_with_serial_numbering():
    """The assembled residual, gathered by node, does not depend on the number of ranks."""
    m = model()
    x = deformed_state(m, seed=3)
    f = m.create_vec()
    m.residual(0.0, x, None, f)
    # map back to coordinate ids to compare with a serial evaluation in the same process
    full = global_array(f)
    eq = m.dofmap.global_eq()
    by_coord = np.zeros(eq.size)
    by_coord[eq >= 0] = full[eq[eq >= 0]]
    ser = build_model(parse_scene(SCENE.format(clamp=CLAMP)), PETSc.COMM_SELF)
    xs, _ = ser.initial_state()
    # same perturbation expressed in coordinate ids
    d_full = global_array(x) - global_array(m.initial_state()[0])
    d_coord = np.zeros(eq.size)
    d_coord[eq >= 0] = d_full[eq[eq >= 0]]
    eqs = ser.dofmap.global_eq()
    xs.setValues(eqs[eqs >= 0].astype(PETSc.IntType), xs.getArray() + d_coord[eqs >= 0][np.argsort(eqs[eqs >= 0])] * 0
                 + d_coord[eqs >= 0][np.argsort(np.argsort(eqs[eqs >= 0]))] * 0)
    xs.assemble()
    # simpler and exact: write x_serial[eqs] = x_ref + d by coordinate
    xs_arr = np.zeros(xs.getSize())
    xs_arr[eqs[eqs >= 0]] = ser.e_ref[eqs >= 0] + d_coord[eqs >= 0]
    xs.setArray(xs_arr)
    fs = xs.duplicate()
    ser.residual(0.0, xs, None, fs)
    ser_coord = np.zeros(eq.size)
    ser_coord[eqs >= 0] = fs.getArray()[eqs[eqs >= 0]]
    assert np.allclose(by_coord, ser_coord, rtol=1e-12, atol=1e-9 * np.abs(ser_coord).max())
