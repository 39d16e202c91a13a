"""Energy accounting (``[output] energy = true``, ancf_petsc.energy): the strain energy of every
law is the potential of its internal forces; the balance total = T + U + D − W_ext − W_c − E(0)
measures what the integrator adds or removes (issue 11, §1). Collective-safe: every rank runs
the same commands; the values are identical on every rank."""

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.energy import QUANTITIES, EnergyAccount
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, run_example

SPIN = ["constraints=[]", "loads=[]", "materials.steel.damping=navier_stokes",
        "materials.steel.viscosity=1e8",
        'initial_velocities=[{body="beam", velocity=[0.0, 0.0, 0.0], '
        'angular_velocity=[1.0, 2.0, 4.3], center=[0.5, 0.0, 0.0]}]']


def energies(capsys, shared_tmp, scene, *sets, name="e.h5"):
    out = run_example(capsys, scene, shared_tmp / name, ["output.energy=true", *sets])
    with h5py.File(out) as f:
        assert set(f["energy"]) == set(QUANTITIES)
        assert all(f["energy"][k].attrs["unit"] == "J" for k in QUANTITIES)
        e = {k: f["energy"][k][:] for k in QUANTITIES}
        t = f["time"][:]
    assert all(len(v) == len(t) for v in e.values())
    return t, e


def after(t, e, t0):
    """total − total(t0) for t ≥ t0."""
    i = int(np.searchsorted(t, t0 * (1 + 1e-9)))
    return e["total"][i:] - e["total"][i]


def test_undamped_cantilever_keeps_its_energy_after_the_ramp(capsys, shared_tmp):
    """§8.1, ρ∞ = 1, dt = 1e-4: after the ramp (t0 = 0.01 s) the residual stays within 1e-8 of
    the peak strain energy (measured 2.4e-9); the external work is that of the constant tip
    force, F Δz, once the ramp is over."""
    t, e = energies(capsys, shared_tmp, "cantilever_dynamic.toml", "integrator.t_end=0.03")
    assert e["kinetic"][0] == e["total"][0] == 0.0 and abs(e["strain"][0]) < 1e-18
    assert np.all(e["dissipated"] == 0.0) and np.all(e["constraint_work"] == 0.0)
    peak = e["strain"].max()
    assert peak > 100.0
    assert np.abs(after(t, e, 0.01)).max() < 1e-8 * peak
    i = int(np.searchsorted(t, 0.01 * (1 + 1e-9)))
    with h5py.File(shared_tmp / "e.h5") as f:
        z = f["probes/tip"][:, 2]
    # W_ext(t) − W_ext(t0) = F_z (z(t) − z(t0)) exactly for a constant force
    assert np.allclose(e["external_work"][i:] - e["external_work"][i],
                       -5.0e4 * (z[i:] - z[i]), rtol=0, atol=1e-9 * peak)


def test_navier_stokes_dissipation_equals_the_energy_drop(capsys, shared_tmp):
    """The damped cantilever set vibrating (1 m/s, no load): D(t) = E(0) − T(t) − U(t) to
    1e-6 of D (measured 5e-7), D never decreasing."""
    t, e = energies(capsys, shared_tmp, "cantilever_damped.toml", "integrator.t_end=0.05",
                    "integrator.dt=1e-4", "loads=[]",
                    'initial_velocities=[{body="beam", velocity=[0.0, 0.0, 1.0]}]')
    D = e["dissipated"]
    drop = e["kinetic"][0] + e["strain"][0] - e["kinetic"] - e["strain"]
    assert D[-1] > 0.2 * e["kinetic"][0]
    assert np.abs(D - drop).max() < 1e-6 * D[-1]
    assert np.all(np.diff(D) > -1e-9 * D[-1])


def test_spinning_free_beam_dissipates_nothing(capsys, shared_tmp):
    """A free beam in rigid rotation (|ω| = 4.85 rad/s, μ = 1e8 Pa s, 0.3 s): what is dissipated
    is the energy of the small centrifugal vibration, 5e-6 of T (measured 3.8e-4 J of 73.9 J);
    a viscous force acting on the rotation would stop the body within milliseconds."""
    t, e = energies(capsys, shared_tmp, "cantilever_dynamic.toml", *SPIN,
                    "integrator.t_end=0.3", "integrator.dt=1e-3")
    T0 = e["kinetic"][0]
    assert T0 == pytest.approx(73.888, rel=1e-4)
    assert 0.0 <= e["dissipated"][-1] < 1e-5 * T0
    assert np.all(e["external_work"] == 0.0)
    # what ρ∞ = 1 leaves in the unresolved axial modes at dt = 1e-3 (U = 0.0177 J), 2.4e-4 T
    assert abs(e["total"][-1]) < 5e-4 * T0


def test_numerical_dissipation_is_negative_and_falls_with_dt(capsys, shared_tmp):
    """ρ∞ = 0.5 removes energy after the ramp (measured −2.2e-3 J at dt = 1e-4, −1.3e-4 J at
    5e-5); ρ∞ = 1 does not (|Δtotal| 3e-7 J)."""
    drift = {}
    for dt in (1e-4, 5e-5):
        t, e = energies(capsys, shared_tmp, "cantilever_dynamic.toml", "integrator.t_end=0.03",
                        "integrator.rho_infinity=0.5", f"integrator.dt={dt}")
        drift[dt] = after(t, e, 0.01)[-1]
    assert drift[1e-4] < 0.0 and drift[5e-5] < 0.0
    assert abs(drift[5e-5]) < 0.25 * abs(drift[1e-4])
    t, e = energies(capsys, shared_tmp, "cantilever_dynamic.toml", "integrator.t_end=0.03",
                    "integrator.dt=5e-5")
    assert abs(after(t, e, 0.01)[-1]) < 0.01 * abs(drift[5e-5])


def test_prescribed_base_motion_work_closes_the_balance(capsys, shared_tmp):
    """§8.2 moving base (undamped, isochoric neo-Hookean, k = 2e7 so that dt resolves the
    motion; the pendulum starts moving with the base, initial_velocity = "rigid"): the reaction
    of the driven coordinate does W_c = 0.0326 J in 0.1 s; with it the residual is 2.0e-6 J
    at dt = 1e-4 and falls as dt² (measured 2.0e-6, 4.9e-7 J)."""
    res = {}
    for dt in (1e-4, 5e-5):
        t, e = energies(capsys, shared_tmp, "pendulum_moving_base_undamped.toml",
                        "integrator.t_end=0.1", f"integrator.dt={dt}",
                        "materials.neo_hookean.form=isochoric", "materials.neo_hookean.k=2e7")
        assert e["constraint_work"][-1] == pytest.approx(0.03257, rel=0.01)
        assert e["external_work"][-1] == pytest.approx(1.2651, rel=1e-3)   # gravity
        res[dt] = abs(e["total"][-1])
    assert res[1e-4] < 1e-4 * e["constraint_work"][-1]
    assert res[5e-5] < 0.35 * res[1e-4]


LAWS_3D = [
    'materials.steel={law="hooke", density=7800.0, young=2e11, poisson=0.3}',
    'materials.steel={law="neo_hookean", form="paper", density=7800.0, phi=7.7e10, k=1.7e11}',
    'materials.steel={law="neo_hookean", density=7800.0, phi=7.7e10, k=1.7e11}',
    'materials.steel={law="mooney_rivlin", form="paper", density=7800.0, mu10=3e10, '
    'mu01=8e9, k=1.7e11}',
    'materials.steel={law="mooney_rivlin", density=7800.0, mu10=3e10, mu01=8e9, k=1.7e11}',
    'materials.steel={law="yeoh", density=7800.0, c10=3e10, c20=1e9, c30=1e8, k=1.7e11}',
]
LAWS_2D = [
    "bodies.bar.plane=stress",
    'materials.steel={law="neo_hookean", form="paper", density=7800.0, phi=7.7e10, k=1.7e11}',
    'materials.steel={law="mooney_rivlin", density=7800.0, mu10=3e10, mu01=8e9, k=1.7e11}',
]


def _gradient_check(scene, sets):
    model = build_model(load_scene(example(scene), ["constraints=[]", "loads=[]"] + sets),
                        PETSc.COMM_WORLD)
    internal = [t for t in model.terms if t.name.startswith("internal")]
    x, _ = model.initial_state()
    rng = np.random.default_rng(7)
    for v in (x, ):                                    # a deformed state: 1 % perturbation
        d = v.duplicate()
        d.setArray(rng.uniform(-1e-2, 1e-2, d.getLocalSize()))
        v.axpy(1.0, d)
    p = x.duplicate()
    p.setArray(rng.uniform(-1.0, 1.0, p.getLocalSize()))
    f = x.duplicate()
    model.term_residual(0.0, x, None, internal, f)
    def central(h):
        U = []
        for s in (h, -h):
            y = x.copy()
            y.axpy(s, p)
            U.append(model.strain_energy(y))
        return (U[0] - U[1]) / (2 * h)

    h = 1e-6                                    # Richardson: O(h⁴) truncation
    fd = (4 * central(h / 2) - central(h)) / 3
    assert model.strain_energy(x) == pytest.approx(model.strain_energy(x, internal), rel=1e-15)
    return fd, f.dot(p)


@pytest.mark.parametrize("law", LAWS_3D)
def test_strain_energy_is_the_potential_of_the_internal_forces_3d(law):
    """dU/dε along a random direction at a deformed state = Q_intᵀ p, every law and form."""
    fd, exact = _gradient_check("cantilever_dynamic.toml", [law])
    assert fd == pytest.approx(exact, rel=1e-7)


@pytest.mark.parametrize("law", LAWS_2D)
def test_strain_energy_is_the_potential_of_the_internal_forces_2d(law):
    sets = [law] if law.startswith("bodies") else [law, "bodies.bar.plane=strain"]
    fd, exact = _gradient_check("planar_pendulum.toml", sets)
    assert fd == pytest.approx(exact, rel=1e-7)


def test_energy_account_on_a_static_run_and_a_missing_energy():
    """The static solver (no velocities) gives zero kinetic energy; a term without a strain
    energy is refused by name before any step."""
    scene = load_scene(example("cantilever_static.toml"), [])
    model = build_model(scene, PETSc.COMM_WORLD)
    acc = EnergyAccount(model)
    x, _ = model.initial_state()
    row = acc(0.0, x, None)
    assert row["kinetic"] == 0.0 and row["total"] == 0.0
    acc.destroy()

    class NoEnergy:
        name, kind, needs_velocity = "internal:odd", "internal", False

    model.terms = list(model.terms) + [NoEnergy()]
    with pytest.raises(ValueError, match="internal:odd"):
        EnergyAccount(model)


def test_crank_driver_work_closes_the_balance_through_dead_centre(capsys, shared_tmp):
    """§8.5 flexible slider crank from dead centre (0.05 s): the crank driver's work is what
    the mechanism gains (the slider accelerates from rest), W_c = ΔT + ΔU; the reaction
    multipliers are those of the current configuration (C_q updated at every state: with the
    start's C_q the balance was off by 0.22 J in 0.1 s, hard_cases.py)."""
    t, e = energies(capsys, shared_tmp, "slider_crank_flexible.toml", "integrator.t_end=0.05")
    gain = e["kinetic"][-1] - e["kinetic"][0] + e["strain"][-1] - e["strain"][0]
    assert e["constraint_work"][-1] > 0.05
    assert e["constraint_work"][-1] == pytest.approx(gain, rel=1e-5)
    assert np.abs(e["total"]).max() < 1e-6 * e["constraint_work"][-1]


# A restart carries the energy account: tests/io/test_checkpoint.py
# (test_a_restart_continues_the_energy_account and the refusal of a checkpoint without it).
