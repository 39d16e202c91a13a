"""Momentum accounting (``[output] momentum = true``, ancf_petsc.momentum): P = Σ_pos (M̄ė)_b
and L = Σ_a e_a × (M̄ė)_a are the momenta of the interpolated bodies (closed forms of rigid
motions, 3D, planar and rigid bodies); free bodies keep them, undamped and Navier–Stokes
damped (objective internal forces), on 1 and 2 ranks; a restart continues the series.
Collective-safe: every rank runs the same commands, the values are identical on every rank."""

import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.io.checkpoint import checkpoint_path
from ancf_petsc.momentum import SERIES, MomentumAccount
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import ROOT, example, run_example, world

# the §8.1 beam (1 x 0.1 x 0.1 m, 7800 kg/m^3) set free: m = 78 kg, principal axes x, y, z
# through the centre c = (0.5, 0, 0), I = m (b² + h², L² + h², L² + b²) / 12
M_BEAM = 78.0
I_BEAM = M_BEAM * np.array([0.02, 1.01, 1.01]) / 12.0
C_BEAM = np.array([0.5, 0.0, 0.0])
OMEGA, VEL = np.array([1.0, 2.0, 4.3]), np.array([1.0, 2.0, 3.0])
_W = "angular_velocity=[1.0, 2.0, 4.3], center=[0.5, 0.0, 0.0]"
FREE = ["constraints=[]", "loads=[]",
        # the rigid motion, and the last node faster by 5 m/s along z: the beam vibrates
        f'initial_velocities=[{{body="beam", velocity=[1.0, 2.0, 3.0], {_W}}}, '
        f'{{body="beam", node="last", velocity=[1.0, 2.0, 8.0], {_W}}}]']
DAMPED = ["materials.steel.damping=navier_stokes", "materials.steel.viscosity=1e8"]


def account(scene, sets, comm=None):
    model = build_model(load_scene(example(scene), sets), comm or PETSc.COMM_WORLD)
    x, v = model.initial_state()
    return model, MomentumAccount(model), x, v


def momenta(capsys, shared_tmp, sets, name="m.h5", extra=()):
    out = run_example(capsys, "cantilever_dynamic.toml", shared_tmp / name,
                      ["output.momentum=true", *sets], extra)
    with h5py.File(out) as f:
        assert set(f["momentum"]) == set(SERIES)
        for k, (unit, _) in SERIES.items():
            assert f["momentum"][k].attrs["unit"] == unit
        assert f["momentum/linear"].attrs["total_mass"] == pytest.approx(M_BEAM, rel=1e-13)
        t = f["time"][:]
        P, L = f["momentum/linear"][:], f["momentum/angular"][:]
    assert P.shape == L.shape == (len(t), 3)
    return t, P, L


def test_rigid_motion_of_a_3d_beam_has_the_closed_form_momenta():
    """Translation v plus rotation ω about the centre: P = m v, L = I ω + m c × v (ω on the
    principal axes), to round-off; the mass is m = cᵀ M̄ c."""
    sets = ["constraints=[]", "loads=[]", f'initial_velocities=[{{body="beam", '
            f'velocity=[1.0, 2.0, 3.0], {_W}}}]']
    _, acc, x, v = account("cantilever_dynamic.toml", sets)
    got = acc(0.0, x, v)
    assert acc.total_mass == pytest.approx(M_BEAM, rel=1e-14)
    np.testing.assert_allclose(got["linear"], M_BEAM * VEL, rtol=1e-14)
    L = I_BEAM * OMEGA + M_BEAM * np.cross(C_BEAM, VEL)
    np.testing.assert_allclose(got["angular"], L, rtol=0, atol=1e-13 * np.abs(L).max())
    zero = acc(0.0, x, None)                                  # a static state: at rest
    assert not zero["linear"].any() and not zero["angular"].any()


def test_rigid_motion_of_a_planar_bar_has_the_closed_form_momenta():
    """§8.4 bar (0.4 x 0.04 x 0.04 m) set free: P = m v, L_z = I_zz ω + m (c × v)_z."""
    m, L_bar, h = 7800.0 * 0.4 * 0.04 * 0.04, 0.4, 0.04
    sets = ["constraints=[]", 'initial_velocities=[{body="bar", velocity=[1.0, -2.0], '
            'angular_velocity=[0.0, 0.0, 3.0], center=[0.2, 0.0]}]']
    _, acc, x, v = account("planar_pendulum.toml", sets)
    got = acc(0.0, x, v)
    assert acc.columns == {"linear": ["x", "y"], "angular": ["z"]}
    np.testing.assert_allclose(got["linear"], [m, -2.0 * m], rtol=1e-14)
    Lz = m * (L_bar ** 2 + h ** 2) / 12.0 * 3.0 + m * (0.2 * -2.0 - 0.0 * 1.0)
    np.testing.assert_allclose(got["angular"], [Lz], rtol=1e-13)


def test_rigid_bodies_and_point_masses_count():
    """Reference nodes (the rigid slider crank's rod: m = 18 kg, I_c = 1.5 kg m², mass centre
    0.5 m from its origin at (0.15, 0)) carry P = m v_c and L = I_c ω + m (c × v_c); a point
    mass lumped on a node adds m v and r × m v."""
    sets = ['initial_velocities=[{body="rod", velocity=[1.0, 2.0], '
            'angular_velocity=[0.0, 0.0, 3.0], center=[0.65, 0.0]}]']
    _, acc, x, v = account("slider_crank_rigid.toml", sets)
    got = acc(0.0, x, v)
    assert acc.total_mass == pytest.approx(20.0, rel=1e-14)
    np.testing.assert_allclose(got["linear"], [18.0, 36.0], rtol=1e-14)
    np.testing.assert_allclose(got["angular"], [1.5 * 3.0 + 18.0 * 0.65 * 2.0], rtol=1e-14)

    lumped = ["constraints=[]", "loads=[]", 'point_masses=[{body="beam", node="last", '
              'mass=2.0}]', 'initial_velocities=[{body="beam", velocity=[1.0, 2.0, 3.0]}]']
    _, acc, x, v = account("cantilever_dynamic.toml", lumped)
    got = acc(0.0, x, v)
    assert acc.total_mass == pytest.approx(M_BEAM + 2.0, rel=1e-14)
    np.testing.assert_allclose(got["linear"], (M_BEAM + 2.0) * VEL, rtol=1e-14)
    L = M_BEAM * np.cross(C_BEAM, VEL) + 2.0 * np.cross([1.0, 0.0, 0.0], VEL)
    np.testing.assert_allclose(got["angular"], L, rtol=0, atol=1e-13 * np.abs(L).max())


def test_clamped_coordinates_take_part_with_zero_rates():
    """A clamped first node at rest, its neighbour moving: the same momenta as the free beam
    in the same state (the clamped node's coupling through M̄ counts: Σ_b M̄_ab ė_b ≠ 0)."""
    iv = 'initial_velocities=[{body="beam", node=1, velocity=[0.0, 1.0, 2.0], ' + _W + '}]'
    _, clamped, x, v = account("cantilever_dynamic.toml", ["loads=[]", iv])
    _, free, xf, vf = account("cantilever_dynamic.toml", ["loads=[]", "constraints=[]", iv])
    a, b = clamped(0.0, x, v), free(0.0, xf, vf)
    assert np.abs(b["angular"]).max() > 1.0
    for k in SERIES:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-14, atol=1e-14)


def test_distributed_momenta_equal_the_serial_ones():
    """The same deformed, moving state on COMM_WORLD (1 or 2 ranks) and on COMM_SELF (every
    rank alone): the same momenta to round-off (the sums are ordered differently)."""
    models = []
    for comm in (PETSc.COMM_WORLD, PETSc.COMM_SELF):
        model = build_model(load_scene(example("cantilever_dynamic.toml"), FREE), comm)
        n = model.e_ref.size
        r = np.random.default_rng(3)
        model.e_ref = model.e_ref + r.uniform(-1e-2, 1e-2, n)
        model.v0 = model.v0 + r.uniform(-1.0, 1.0, n)
        model.e_fixed_loc = model.e_ref[model.dofmap.global_ldofs].copy()
        models.append(model)
    got = []
    for model in models:
        x, v = model.initial_state()
        got.append(MomentumAccount(model)(0.0, x, v))
    for k in SERIES:
        np.testing.assert_allclose(got[0][k], got[1][k], rtol=1e-13,
                                   atol=1e-13 * np.abs(got[1][k]).max())
    mine = np.concatenate([got[0]["linear"], got[0]["angular"]])
    assert all(np.array_equal(mine, o) for o in world().allgather(mine))   # same on every rank


def test_a_free_undamped_beam_keeps_its_momenta(capsys, shared_tmp):
    """Free flight, spinning and vibrating (U up to 24 J), TS alpha with ρ∞ = 1 (the implicit
    midpoint rule on (e, ė), which keeps bilinear invariants) for 0.05 s: P and L are kept to
    the Newton tolerance (measured: |ΔP|/|P| 8e-13, |ΔL|/|L| 9e-11 with the default
    newton_rtol = 1e-10; 3e-13 with 1e-12); P(0) = m v + ∫ρ N_last dV Δv, with ∫ρ N_last dV
    = 3.9 kg, half the last element's mass (the cubic's integral)."""
    t, P, L = momenta(capsys, shared_tmp, FREE + ["integrator.t_end=0.05"])
    assert len(t) == 501
    np.testing.assert_allclose(P[0], M_BEAM * VEL + [0.0, 0.0, 3.9 * 5.0], rtol=1e-14)
    assert np.abs(P - P[0]).max() < 1e-11 * np.abs(P[0]).max()
    assert np.abs(L - L[0]).max() < 1e-9 * np.linalg.norm(L[0])
    t, P, L = momenta(capsys, shared_tmp, FREE + ["integrator.t_end=0.05",
                                                   "integrator.newton_rtol=1e-12",
                                                   "integrator.newton_atol=1e-14"], "tight.h5")
    assert np.abs(L - L[0]).max() < 3e-12 * np.linalg.norm(L[0])


def test_a_navier_stokes_damped_free_beam_keeps_its_angular_momentum(capsys, shared_tmp):
    """μ = 1e8 Pa s damps the vibration (26.5 J of 696 J dissipated in 0.05 s) but not the
    momenta: the damping forces are internal and objective (Σ e_a × Q_d,a = 0). Measured:
    |ΔL|/|L| 6e-9 (newton_rtol 1e-10), |ΔP|/|P| 9e-13."""
    out = shared_tmp / "damped.h5"
    t, P, L = momenta(capsys, shared_tmp, FREE + DAMPED + ["integrator.t_end=0.05"],
                      "damped.h5", extra=("--set", "output.energy=true"))
    with h5py.File(out) as f:
        D, T0 = f["energy/dissipated"][-1], f["energy/kinetic"][0]
    assert D > 0.03 * T0
    assert np.abs(P - P[0]).max() < 1e-11 * np.abs(P[0]).max()
    assert np.abs(L - L[0]).max() < 5e-8 * np.linalg.norm(L[0])


def test_the_damping_and_elastic_forces_exert_no_moment():
    """Σ_a e_a × Q_a = 0 and Σ_pos Q_b = 0 for the Hooke and Navier–Stokes forces at a
    random deformed, moving state (why the free runs keep L and P)."""
    model = build_model(load_scene(example("cantilever_dynamic.toml"), FREE + DAMPED),
                        PETSc.COMM_SELF)
    x, v = model.initial_state()
    rng = np.random.default_rng(1)
    x.setArray(x.getArray() + rng.uniform(-1e-2, 1e-2, x.getLocalSize()))
    v.setArray(rng.uniform(-1.0, 1.0, v.getLocalSize()))
    dm = model.dofmap
    e = dm.gather(x, model.e_fixed_loc, np.zeros(dm.n_local_dofs)).reshape(-1, 3)
    for term in model.terms:
        f = x.duplicate()
        model.term_residual(0.0, x, v, [term], f)
        q = np.zeros(dm.n_local_dofs)                 # in node-vector order, like e
        q[dm.free_ldofs] = f.getArray()[dm.free_lf]
        q = q.reshape(-1, 3)
        scale = np.abs(q).max()
        assert scale > 1e6, term.name
        assert np.abs(np.cross(e, q).sum(axis=0)).max() < 1e-14 * scale, term.name
        assert np.abs(q[::4].sum(axis=0)).max() < 1e-14 * scale, term.name


def test_momentum_continues_through_a_restart(capsys, shared_tmp):
    """A run restarted from its checkpoint gives the uninterrupted run's momenta (nothing to
    carry: they are a function of the state); a checkpoint without momentum is refused for a
    run that records it (exit 2, the rows before it would have none), and a run without
    momentum drops the checkpoint's momentum rows."""
    base = FREE + ["integrator.t_end=0.01", "output.every=3"]
    full, cont = shared_tmp / "full.h5", shared_tmp / "cont.h5"
    t, P, L = momenta(capsys, shared_tmp, base + ["output.checkpoint_every=0.006"], "full.h5")
    ckpt = checkpoint_path(str(full), {})
    t2, P2, L2 = momenta(capsys, shared_tmp, base, "cont.h5", extra=("--restart", ckpt))
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_allclose(P2, P, rtol=1e-12)
    np.testing.assert_allclose(L2, L, rtol=0, atol=1e-12 * np.abs(L).max())
    with h5py.File(cont) as f:
        assert f.attrs["complete"] and "restart_t" in f.attrs

    args = ["run", str(example("cantilever_dynamic.toml")), "--quiet"]
    for s in base:
        args += ["--set", s]
    bare = shared_tmp / "bare.h5"
    assert main(args + ["--out", str(bare), "--set", "output.checkpoint_every=0.006"]) == 0
    capsys.readouterr()
    never = shared_tmp / "never.h5"
    status = main(args + ["--out", str(never), "--set", "output.momentum=true", "--restart",
                          checkpoint_path(str(bare), {})])
    err = capsys.readouterr().err
    assert status == 2 and not never.exists()
    if world().rank == 0:
        assert "output.momentum" in err and "without momentum" in err
    dropped = shared_tmp / "dropped.h5"
    assert main(args + ["--out", str(dropped), "--restart", ckpt]) == 0
    capsys.readouterr()
    world().Barrier()
    with h5py.File(dropped) as f:
        assert "momentum" not in f and f.attrs["complete"] and len(f["time"]) == len(t)


@pytest.mark.skipif(world().size > 1, reason="spawns its own mpirun -n 2")
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_two_ranks_record_the_momenta_of_one(tmp_path, capsys):
    """The damped free run on 1 rank and under mpirun -n 2 (another LU: MUMPS): the same
    momentum histories to 1e-10."""
    sets = FREE + DAMPED + ["integrator.t_end=0.01"]
    one = tmp_path / "one.h5"
    momenta(capsys, tmp_path, sets, "one.h5")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    env.update(PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    cmd = ["mpirun", "-n", "2", sys.executable, "-m", "ancf_petsc", "run",
           str(example("cantilever_dynamic.toml")), "--out", str(tmp_path / "two.h5"),
           "--quiet", "--set", "output.momentum=true"]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    with h5py.File(one) as a, h5py.File(tmp_path / "two.h5") as b:
        assert b.attrs["ranks"] == 2
        for k in SERIES:
            x, y = a["momentum"][k][:], b["momentum"][k][:]
            assert x.shape == y.shape
            assert np.abs(x - y).max() < 1e-10 * np.abs(x).max(), k
