"""Navier–Stokes damping through the whole stack (paper §5.2, §8.1): the rod verification
against the mass–spring–damper, the damped cantilever settling, objectivity of the assembled
viscous force for a spinning body, and modal damping ratios."""

import json

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, run_example, world

E, NU, A, L, MU, M = 5.0e6, 0.3, 1e-4, 0.1, 192.3, 1.0


def run(capsys, scene, out, *sets):
    with h5py.File(run_example(capsys, scene, out, sets)) as f:
        return f["time"][:], {k: f["probes"][k][:] for k in f["probes"]}


def test_rod_verification_matches_mass_spring_damper(shared_tmp, capsys):
    """§5.2: frequency within 1%, amplitude envelope within 5% at each of ten periods of the
    analytical m x'' + c x' + k x = 0 with k = EA/L and c = EAγ/L (γ = 1e-4 s)."""
    t, probes = run(capsys, "rod_verification.toml", shared_tmp / "rod.h5")
    x = probes["mass"][:, 0] - L
    k, c = E * A / L, E * A * 1e-4 / L
    wn = np.sqrt(k / M)
    zeta = c / (2 * np.sqrt(k * M))
    wd = wn * np.sqrt(1 - zeta**2)
    exact = 0.01 / wd * np.exp(-zeta * wn * t) * np.sin(wd * t)
    # frequency from upward zero crossings
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    period = np.diff(tc).mean()
    assert 2 * np.pi / period == pytest.approx(wd, rel=0.01)
    T = 2 * np.pi / wd
    assert t[-1] >= 10 * T
    peaks = []
    for n in range(10):
        window = (t >= n * T) & (t < (n + 1) * T)
        peaks.append(x[window].max())
        assert x[window].max() == pytest.approx(exact[window].max(), rel=0.05)
    # The equivalent damping the simulation shows: from the logarithmic decrement. Navier–Stokes
    # (λ = 0) dissipates 2μ (D_xx² + D_yy² + D_zz²) per volume; the lateral rates are −ν ε̇
    # (free contraction), so c_eq = 2 μ A (1 + 2ν²) / L = 0.454 N s/m, not E A γ / L = 0.5.
    c_eq = 2 * M * np.log(peaks[0] / peaks[9]) / 9 / T
    assert c_eq == pytest.approx(2 * MU * A * (1 + 2 * NU**2) / L, rel=0.02)


def test_damped_cantilever_settles_and_undamped_does_not(shared_tmp, capsys):
    static = 5.0e4 / (3 * 2.0e11 * 0.1**4 / 12)
    t, p = run(capsys, "cantilever_damped.toml", shared_tmp / "damped.h5")
    z = -p["tip"][:, 2]
    late = t > t[-1] - 0.1
    assert z[late].mean() == pytest.approx(static, rel=0.01)
    assert z[late].max() - z[late].min() < 0.03 * static
    t, p = run(capsys, "cantilever_dynamic.toml", shared_tmp / "undamped.h5",
               "integrator.t_end=1.0", "integrator.dt=1e-3")
    z = -p["tip"][:, 2]
    late = t > t[-1] - 0.1
    assert z[late].max() - z[late].min() > 0.5 * static


def test_spinning_damped_beam_has_no_viscous_force_and_keeps_energy():
    """A free beam in rigid rotation (|ω| = 4.85 rad/s about a skew axis, 0.3 s) with strong damping:
    the assembled viscous force vanishes, and the kinetic energy is kept."""
    overrides = ["constraints=[]", "loads=[]", "materials.steel.damping=navier_stokes",
                 "materials.steel.viscosity=1e8",
                 'initial_velocities=[{body="beam", velocity=[0.0, 0.0, 0.0], '
                 'angular_velocity=[1.0, 2.0, 4.3], center=[0.5, 0.0, 0.0]}]',
                 "integrator.t_end=0.3", "integrator.dt=1e-3"]
    scene = load_scene(example("cantilever_dynamic.toml"), overrides)
    model = build_model(scene, PETSc.COMM_WORLD)
    assert "damping:beam:navier_stokes" in model.term_names
    x, v = model.initial_state()
    damping = next(t for t in model.terms if t.name.startswith("damping"))
    others = [t for t in model.terms if t is not damping]
    f_all, f_el = model.create_vec(), model.create_vec()
    model.residual(0.0, x, v, f_all)
    model.terms = others
    model.residual(0.0, x, v, f_el)
    model.terms = others + [damping]
    qv = (f_all - f_el).norm()
    assert qv < 1e-12 * 1e8 * 0.01            # round-off relative to μ A (1/s)
    energies = []
    make_integrator(model, scene.data["integrator"]).run(
        lambda t, X, V=None: energies.append(model.kinetic_energy(V)))
    e = np.asarray(energies)
    # Starting undeformed, the spinning beam stretches (centrifugal strain ~1e-7) and the
    # damping removes the energy of that small vibration: measured ΔT/T = −5.8e-6. A viscous
    # force that were not objective would act on the rotation itself (stresses ~ μ ω = 5e8 Pa)
    # and stop the body within milliseconds.
    assert abs(e[-1] / e[0] - 1) < 2e-5


def test_modal_damping_ratios_of_navier_stokes(shared_tmp, capsys):
    """Bending modes of the damped cantilever: ζ ≈ ω μ / E (ν = 0: the axial viscous stress is
    2 μ ε̇ = E (2μ/E) ε̇), growing with frequency, so high-frequency modes are damped most."""
    out = shared_tmp / "modes.h5"
    assert main(["modes", str(example("cantilever_damped.toml")), "--out", str(out),
                 "--modes", "60", "--no-table"]) == 0
    capsys.readouterr()
    world().Barrier()
    with h5py.File(out) as f:
        w, zeta = f["modes/omega"][:], f["modes/damping_ratio"][:]
        cross = f["modes/cross_section_fraction"][:]
    assert zeta[0] == pytest.approx(w[0] * 1e6 / 2e11, rel=0.05)
    assert zeta[2] == pytest.approx(w[2] * 1e6 / 2e11, rel=0.05)
    assert np.all(zeta[1:] >= zeta[0] * 0.999)
    assert zeta[-1] > 20 * zeta[0]
