"""Guards (issue 13, item 3): an inverted element (det J <= 0 at a quadrature point) or a
principal stretch outside the law's ``stretch_range`` rejects the step and, when no smaller
step is allowed, stops the run naming the element and the time; every method refuses to go
beyond its step budget with a clear message."""

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.cli import main
from ancf_petsc.integrators import make_integrator
from ancf_petsc.io.stream import partial_path
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, world

CRUSH = ["--set", "loads.0.force=[-1e12, 0, 0]"]     # pushes the tip through the clamp
ANY_STRETCH = ["--set", "materials.steel.stretch_range=[0, inf]"]   # det J > 0 only


def run(capsys, scene, out, extra):
    status = main(["run", str(example(scene)), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    world().Barrier()
    return status, world().bcast(captured.err if world().rank == 0 else None)


def test_inverted_element_is_found_by_element_and_body():
    scene = load_scene(example("cantilever_static.toml"))
    model = build_model(scene, PETSc.COMM_WORLD)
    x, v = model.initial_state()
    assert model.inadmissible_element(x) is None              # the reference: det J = 1
    # mirror the cross-section gradients of the last node: the last element turns inside out
    dm = model.dofmap
    last = model.bodies[0].global_node(model.bodies[0].n_nodes - 1)
    coords = last * dm.dofs_per_node + np.arange(3, dm.dofs_per_node)
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    mine = np.isin(dm.global_ldofs, coords) & owned
    x.setValues(dm.eq_loc[mine].astype(PETSc.IntType), -model.e_ref[dm.global_ldofs[mine]])
    x.assemble()
    body, element, kind, det, _ = model.inadmissible_element(x)
    assert (body, element, kind) == ("beam", 9, "inverted") and det < 0.0
    x.set(np.nan)
    assert np.isnan(model.inadmissible_element(x)[3])
    x.destroy(), v.destroy()


@pytest.mark.parametrize("integrator", [
    None,                                                               # ts_alpha, fixed dt
    'integrator={method="ts_alpha", t_end=0.002, tol=1e-4}',
    'integrator={method="tlismni_adams", t_end=0.002, dt=1e-5}',
    'integrator={method="tlismni_hht", t_end=0.002, dt=1e-5}',
    'integrator={method="explicit_adams", t_end=0.002, dt=1e-6}',
])
@pytest.mark.parametrize("widened", [True, False])
def test_a_crushed_beam_stops_with_the_element_named(shared_tmp, capsys, integrator, widened):
    """The axial crush: with the default range of Hooke, every method stops when the last
    element is compressed past λ = 1/√3; with any stretch allowed, when it inverts."""
    out = shared_tmp / "r.h5"
    extra = CRUSH + (["--set", integrator] if integrator else
                     ["--set", "integrator.t_end=0.002"]) + (ANY_STRETCH if widened else [])
    status, err = run(capsys, "cantilever_dynamic.toml", out, extra)
    assert status == 1 and not out.exists()
    with h5py.File(partial_path(str(out)), "r") as f:
        reason, t = f.attrs["reason"], f["time"][:]
        assert f.attrs["complete"] == False                    # noqa: E712
    if widened:
        assert "element 9 of body 'beam' inverted (det J = " in reason and "<= 0 at a " \
            "quadrature point) at t = " in reason
        assert 1.3e-4 < t[-1] < 1.5e-4                         # stopped where it happened
    else:
        assert "element 9 of body 'beam' compressed beyond the range of law 'hooke' " \
            "(principal stretch" in reason
        assert t[-1] < 1.5e-4                                  # not after the inversion
    if world().rank == 0:
        assert "Traceback" not in err and "element 9 of body 'beam'" in err


ABSURD = ["--set", "loads.0.force=[0, 0, -5e12]"]   # the tip load: 2500 x EA


def test_the_absurd_tip_load_stops_statically_at_the_range_of_hooke(shared_tmp, capsys):
    """5e12 N bends the §8.1 beam until the compressed side near the clamp passes the
    uniaxial limit point of St. Venant–Kirchhoff (λ = 1/√3) at about 1 % of the load; det J
    stays > 0 (without the range the run 'completes' with the tip 17 m below the clamp)."""
    out = shared_tmp / "r.h5"
    status, err = run(capsys, "cantilever_static.toml", out, ABSURD)
    assert status == 1 and not out.exists()
    with h5py.File(partial_path(str(out)), "r") as f:
        reason, t = f.attrs["reason"], f["time"][:]
        assert f.attrs["complete"] == False                    # noqa: E712
    assert ("element 0 of body 'beam' compressed beyond the range of law 'hooke' (principal "
            "stretch 0.57") in reason and "< 0.57735 = materials.steel.stretch_range[0]" in reason
    assert t[-1] < 0.02                                        # of the load factor 1
    if world().rank == 0:
        assert "Traceback" not in err and "stretch_range" in err


def test_a_widened_stretch_range_lets_the_absurd_load_run(shared_tmp, capsys):
    out = shared_tmp / "r.h5"
    status, _ = run(capsys, "cantilever_static.toml", out,
                    ABSURD + ["--set", "materials.steel.stretch_range=[0, 1e9]"])
    assert status == 0
    with h5py.File(out, "r") as f:
        assert f["probes/tip"][-1, 2] < -16.0                   # 17-fold stretched, det J > 0


@pytest.mark.parametrize("extra, says", [
    ([], "element 9 of body 'beam' stretched beyond the range of law 'hooke' (principal "
         "stretch"),
    (ANY_STRETCH, "element 0 of body 'beam' inverted (det J = "),
])
def test_the_absurd_tip_load_stops_the_dynamic_beam(shared_tmp, capsys, extra, says):
    """Dynamically the 5e12 N load first overstretches the loaded end and, with any stretch
    allowed, inverts the clamped element within 0.5 ms."""
    out = shared_tmp / "r.h5"
    status, _ = run(capsys, "cantilever_dynamic.toml", out,
                    ABSURD + ["--set", "integrator.t_end=0.002"] + extra)
    assert status == 1
    with h5py.File(partial_path(str(out)), "r") as f:
        assert says in f.attrs["reason"]


@pytest.mark.parametrize("value, says", [
    ("[1.2, 2.0]", "must be [lo, hi] with 0 <= lo < 1 < hi"),
    ("[0.0, 0.9]", "must be [lo, hi] with 0 <= lo < 1 < hi"),
    ("[0.5]", "array of 2 floats (the second may be inf)"),
    ("[-inf, 2.0]", "must be finite"),
])
def test_a_bad_stretch_range_is_refused_before_any_work(shared_tmp, capsys, value, says):
    out = shared_tmp / "r.h5"
    status, err = run(capsys, "cantilever_static.toml", out,
                      ["--set", f"materials.steel.stretch_range={value}"])
    assert status == 2 and not out.exists()
    if world().rank == 0:
        assert "materials.steel.stretch_range" in err and says in err, err


@pytest.mark.parametrize("scene, table", [
    ("cantilever_static.toml", None),
    ("cantilever_dynamic.toml", None),
    ("slider_crank_rigid.toml", None),
    ("planar_pendulum.toml", None),
    ("planar_pendulum.toml", '{method="explicit_adams", t_end=0.05, dt=1e-5, max_steps=3}'),
    ("planar_pendulum.toml", '{method="tlismni_hht", t_end=0.05, dt=1.5e-4, max_steps=3}'),
    ("planar_pendulum.toml", '{method="ts_alpha", t_end=0.05, tol=1e-5, max_steps=3}'),
])
def test_every_method_keeps_its_step_budget(shared_tmp, capsys, scene, table):
    extra = ["--set", "materials.steel.young=2e6"] if scene == "planar_pendulum.toml" else []
    extra += ["--set", f"integrator={table}"] if table else ["--set", "integrator.max_steps=3"]
    status, err = run(capsys, scene, shared_tmp / "r.h5", extra)
    assert status == 1
    if world().rank == 0:
        assert "step budget max_steps = 3 exhausted" in err and "Traceback" not in err


def test_the_check_does_not_fire_on_a_sound_run():
    scene = load_scene(example("cantilever_dynamic.toml"), ["integrator.t_end=0.002"])
    model = build_model(scene, PETSc.COMM_WORLD)
    assert make_integrator(model, scene.data["integrator"]).run().steps_accepted == 20
