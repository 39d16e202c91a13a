"""The paper's §8.2, §8.3 and §8.5 examples from their shipped scenes, short runs through
``ancf-petsc run`` / ``modes``:

- §8.2 pendulum with moving base (paper form of eq. 16): det J at the tip oscillates about
  1 − φ/k, and its peak-to-peak falls below the undamped twin's with Navier–Stokes damping;
  the base follows X0 sin ωt;
- §8.3 tire: the damped tire settles on the static radial growth of the same mesh (1 %);
- §8.5 flexible slider crank: the scene's initial velocities satisfy the velocity-level
  constraints, the slider follows the rigid-mechanism formula within 0.1 mm, the joints hold;
  ``modes`` gives the rod's pinned–pinned bending frequencies; the rigid slider crank
  (0 degrees of freedom) is refused with exit status 2.

Collective-safe: every rank issues the same calls. Under ``mpirun -n 2`` the time-stepping
tests run a few hundred steps only (the scenes' physics is checked serially; the parallel runs
check that the same scenes run distributed and give the same early values).
"""

import json
import math
import sys

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.assembly.constraint_set import ConstraintSet
from ancf_petsc.cli import main
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import ROOT, example, world

PENDULUM, PENDULUM_U = example("pendulum_moving_base.toml"), example("pendulum_moving_base_undamped.toml")
TIRE, TIRE_U = example("tire_pressurization.toml"), example("tire_pressurization_undamped.toml")
CRANK = example("slider_crank_flexible.toml")

# MUMPS's default workspace is too small for the tire's augmented system with the rim
# attachments (FACTOR_OUTMEMORY at t = 0); until the solvers size it themselves:
MUMPS_WORKSPACE = {f"ancf_{p}mat_mumps_icntl_14": "200" for p in ("", "tlismni_pos_",
                                                                  "tlismni_acc_")}


def run(capsys, *args):
    status = main(["run", *map(str, args), "--quiet"])
    lines = capsys.readouterr().out.strip().splitlines()
    world().Barrier()                     # rank 0 has written the result file
    summary = json.loads(lines[-1]) if status == 0 and world().rank == 0 else None
    return status, summary


def probes(path, *names):
    with h5py.File(path, "r") as f:
        return (f["time"][:],) + tuple(f[f"probes/{n}"][:] for n in names)


def _without(data, drop):
    """A scene's data without the keys that differ between twins."""
    data = json.loads(json.dumps(data))
    for path in drop:
        *head, last = path.split(".")
        d = data
        for k in head:
            d = d[k]
        d.pop(last)
    return data


@pytest.mark.parametrize("damped,undamped,materials", [
    (PENDULUM, PENDULUM_U, ("neo_hookean", "mooney_rivlin")), (TIRE, TIRE_U, ("rubber",))])
def test_twins_differ_only_in_the_viscosity(damped, undamped, materials):
    d, u = load_scene(damped).data, load_scene(undamped).data
    for m in materials:
        assert d["materials"][m]["viscosity"] > 0.0 and u["materials"][m]["viscosity"] == 0.0
    drop = ["scene.name", "scene.description", "output.file"] + [
        f"materials.{m}.viscosity" for m in materials]
    assert _without(d, drop) == _without(u, drop)


def test_scenes_hold_the_paper_data():
    p = load_scene(PENDULUM).data
    bar = p["bodies"]["pendulum"]
    assert (bar["element"], bar["elements"], bar["length"], bar["width"], bar["height"]) == \
        ("beam3d", 4, 1.0, 0.02, 0.02)
    mr, nh = p["materials"]["mooney_rivlin"], p["materials"]["neo_hookean"]
    assert (mr["mu10"], mr["mu01"], mr["k"], mr["density"], mr["viscosity"], mr["form"]) == \
        (0.8e6, 0.2e6, 1e9, 7200.0, 10.0, "paper")
    assert (nh["phi"], nh["k"], nh["form"]) == (2 * (0.8e6 + 0.2e6), 1e9, "paper")
    base = p["constraints"][0]
    assert (base["type"], base["amplitude"], base["omega"]) == ("prescribed", -0.02, 2 * math.pi)
    t = load_scene(TIRE).data
    tire, rubber = t["bodies"]["tire"], t["materials"]["rubber"]
    assert tire["divisions"][0] * tire["divisions"][1] == 24
    assert (tire["section_width"], tire["outer_diameter"], tire["rim_diameter"]) == \
        (0.279, 1.054, 0.5715)
    assert (rubber["density"], rubber["young"], rubber["poisson"], rubber["viscosity"]) == \
        (1500.0, 2e8, 0.0, 1000.0)
    assert t["loads"][0]["p"] == pytest.approx(90 * 6894.757, rel=1e-6)
    assert "gravity" not in t and t["bodies"]["rim"]["element"] == "rigid"
    c = load_scene(CRANK).data
    rod = c["bodies"]["rod"]
    assert (rod["element"], rod["elements"], rod["length"], rod["height"]) == \
        ("beam2d", 8, 1.0, 0.05)
    assert (c["materials"]["steel"]["young"], c["materials"]["steel"]["density"]) == (2e8, 7200.0)
    assert c["bodies"]["crank"]["inertia"] == 0.015 and c["bodies"]["slider"]["mass"] == 1.0
    assert c["constraints"][1]["omega"] == pytest.approx(math.pi)


# ------------------------------------------------------------------ §8.2
SERIAL = world().size == 1
PENDULUM_T = 0.03 if SERIAL else 0.003   # det J oscillates at 14.6 kHz; dt = 1e-5 (the scene's)


def test_pendulum_det_J_mean_and_damping(shared_tmp, capsys):
    """Paper form (eq. 16): S = φ I at C = I, so det J settles about 1 − φ/k = 0.998 and
    oscillates about it (Fig. 14); the Navier–Stokes twin damps that oscillation."""
    ptp = {}
    for name, scene in (("damped", PENDULUM), ("undamped", PENDULUM_U))[: 2 if SERIAL else 1]:
        out = shared_tmp / f"{name}.h5"
        status, summary = run(capsys, scene, "--out", out, "--set",
                              f"integrator.t_end={PENDULUM_T}")
        assert status == 0
        if summary is not None:
            assert ("damping:pendulum:navier_stokes" in summary["terms"]) == (name == "damped")
        t, det, ry, tip, base = probes(out, "det_J", "r_y", "tip", "base")
        assert det.shape == (len(t), 1) and t[-1] == pytest.approx(PENDULUM_T)
        late = t > PENDULUM_T / 3
        assert det[late, 0].mean() == pytest.approx(1 - 2e6 / 1e9, abs=2e-5 if SERIAL else 1e-4)
        assert abs(ry[late, 0].mean() - 1.0) < 2e-3
        ptp[name] = np.ptp(det[t > 2 * PENDULUM_T / 3, 0])
        np.testing.assert_allclose(base[:, 0], -0.02 * np.sin(2 * np.pi * t), atol=1e-10)
        np.testing.assert_allclose(base[:, 1:], 0.0, atol=1e-14)
        assert tip[-1, 2] < 0.0                                    # falling under gravity
    if SERIAL:
        assert ptp["undamped"] > 2e-3                              # 4.2e-3 measured
        assert ptp["damped"] < 0.6 * ptp["undamped"]


# ------------------------------------------------------------------ §8.3
def static_growth(tmp, capsys) -> float:
    """Crown radial growth of the bead-clamped static copy of the tire scene, written by
    scripts/tire_convergence.py (the fixed rim with the beads attached = clamped beads)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from tire_convergence import static_scene
    finally:
        sys.path.pop(0)
    scene = tmp / "static.toml"
    if world().rank == 0:
        scene.write_text(static_scene(TIRE, 12, 2, 4))
    world().Barrier()
    status, _ = run(capsys, scene, "--out", tmp / "static.h5")
    assert status == 0
    t, node1 = probes(tmp / "static.h5", "node1")
    assert t[-1] == 1.0
    return float(node1[-1, 0])


def test_damped_tire_settles_on_the_static_growth(shared_tmp, capsys):
    static = static_growth(shared_tmp, capsys)
    assert static == pytest.approx(0.01936, rel=1e-3)             # 19.4 mm at 24 plates
    opts = PETSc.Options()
    for k, v in MUMPS_WORKSPACE.items():
        opts.setValue(k, v)
    t_end = 0.1 if SERIAL else 0.005
    try:
        out = shared_tmp / "tire.h5"
        status, summary = run(capsys, TIRE, "--out", out, "--set", f"integrator.t_end={t_end}")
    finally:
        for k in MUMPS_WORKSPACE:
            opts.delValue(k)
    assert status == 0
    t, node1, opposite = probes(out, "node1", "crown_opposite")
    assert t[-1] == pytest.approx(t_end)
    np.testing.assert_allclose(opposite, node1, atol=1e-9)        # axisymmetric inflation
    assert np.all(np.diff(node1[t <= 0.002, 0]) > 0)              # inflating
    if not SERIAL:
        return
    last = t >= 0.09
    assert np.abs(node1[last, 0] - static).max() < 0.01 * static  # 0.76 % measured
    early = (t >= 0.02) & (t < 0.03)
    assert np.abs(node1[early, 0] - static).max() > 0.01 * static  # it did vibrate


# ------------------------------------------------------------------ §8.5
def test_slider_crank_initial_velocities_are_consistent():
    model = build_model(load_scene(CRANK), PETSc.COMM_WORLD)
    cs = ConstraintSet(model, model.constraints)
    q, v = model.initial_state()
    qs = cs.evaluate(0.0, q)
    res = cs.create_row_vec()
    cs.Cq.mult(v, res)
    res.axpy(1.0, cs.C_t(0.0, q, qs=qs))
    assert res.norm(PETSc.NormType.INFINITY) < 1e-10             # C_q q' + C_t = 0
    assert cs.C(0.0, q).norm(PETSc.NormType.INFINITY) < 1e-14
    cs.destroy()


def test_slider_follows_the_rigid_mechanism(shared_tmp, capsys):
    out = shared_tmp / "crank.h5"
    status, summary = run(capsys, CRANK, "--out", out, "--set",
                          f'integrator={{method="ts_alpha", t_end={0.2 if SERIAL else 0.02}, '
                          'dt=1e-4}')
    assert status == 0
    t, slider, pin, mid = probes(out, "slider", "crank_pin", "midpoint")
    a, L, theta = 0.15, 1.0, np.pi * t
    x = a * np.cos(theta) + np.sqrt(L**2 - (a * np.sin(theta))**2)
    assert np.abs(slider[:, 0] - x).max() < 1e-4                  # 6.5e-5 m measured
    np.testing.assert_allclose(slider[:, 1], 0.0, atol=1e-12)     # on its line
    np.testing.assert_allclose(pin, a * np.stack([np.cos(theta), np.sin(theta)], 1), atol=1e-9)
    assert np.abs(mid[:, 0]).max() < 2e-3 and np.abs(mid[0]).max() < 1e-15


def test_modes_of_the_slider_crank_are_the_rods(shared_tmp, capsys):
    """Crank driven (fixed at t = 0), slider on its line: transversely the rod is pinned–
    pinned, f_n = n² π/(2 L²) √(EI/ρA) (3.78 Hz); with ν = 0 the planar element does not
    lock and matches it."""
    out = shared_tmp / "modes.h5"
    status = main(["modes", str(CRANK), "--out", str(out), "--modes", "6", "--no-table",
                   "--set", "materials.steel.poisson=0.0"])
    lines = capsys.readouterr().out.strip().splitlines()
    world().Barrier()
    assert status == 0
    with h5py.File(out, "r") as f:
        freq = f["modes/frequency_hz"][:]
        shapes = f["modes/shapes"][:]
    ei, rho_a = 2e8 * 0.05**4 / 12, 7200 * 0.05**2
    f1 = np.pi / 2 * np.sqrt(ei / rho_a)
    assert freq[0] == pytest.approx(f1, rel=0.01)
    assert freq[1] == pytest.approx(4 * f1, rel=0.02)
    assert shapes.shape[1] == 6
    if world().rank == 0:
        summary = json.loads(lines[-1])
        assert summary["n_coordinates"] == 66


def test_modes_refuse_a_mechanism_without_degrees_of_freedom(shared_tmp, capsys):
    out = shared_tmp / "rigid_modes.h5"
    status = main(["modes", str(example("slider_crank_rigid.toml")), "--out", str(out)])
    err = capsys.readouterr().err
    world().Barrier()
    assert status == 2 and not out.exists()
    if world().rank == 0:
        assert "no degree of freedom" in err
