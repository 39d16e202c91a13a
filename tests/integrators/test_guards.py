"""Guards (issue 13, item 3): an inverted element (det J <= 0 at a quadrature point) rejects
the step and, when no smaller step is allowed, stops the run naming the element and the
time; every method refuses to go beyond its step budget with a clear message."""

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


def run(capsys, scene, out, extra):
    status = main(["run", str(example(scene)), "--out", str(out), "--quiet", *extra])
    captured = capsys.readouterr()
    world().Barrier()
    return status, world().bcast(captured.err if world().rank == 0 else None)


def test_inverted_element_is_found_by_element_and_body():
    scene = load_scene(example("cantilever_static.toml"))
    model = build_model(scene, PETSc.COMM_WORLD)
    x, v = model.initial_state()
    assert model.inverted_element(x) is None                  # the reference: det J = 1
    # mirror the cross-section gradients of the last node: the last element turns inside out
    dm = model.dofmap
    last = model.bodies[0].global_node(model.bodies[0].n_nodes - 1)
    coords = last * dm.dofs_per_node + np.arange(3, dm.dofs_per_node)
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    mine = np.isin(dm.global_ldofs, coords) & owned
    x.setValues(dm.eq_loc[mine].astype(PETSc.IntType), -model.e_ref[dm.global_ldofs[mine]])
    x.assemble()
    body, element, det = model.inverted_element(x)
    assert (body, element) == ("beam", 9) and det < 0.0
    x.set(np.nan)
    assert np.isnan(model.inverted_element(x)[2])
    x.destroy(), v.destroy()


@pytest.mark.parametrize("integrator", [
    None,                                                               # ts_alpha, fixed dt
    'integrator={method="ts_alpha", t_end=0.002, tol=1e-4}',
    'integrator={method="tlismni_adams", t_end=0.002, dt=1e-5}',
    'integrator={method="tlismni_hht", t_end=0.002, dt=1e-5}',
    'integrator={method="explicit_adams", t_end=0.002, dt=1e-6}',
])
def test_a_crushed_beam_stops_with_the_inverted_element_named(shared_tmp, capsys, integrator):
    out = shared_tmp / "r.h5"
    extra = CRUSH + (["--set", integrator] if integrator else
                     ["--set", "integrator.t_end=0.002"])
    status, err = run(capsys, "cantilever_dynamic.toml", out, extra)
    assert status == 1 and not out.exists()
    with h5py.File(partial_path(str(out)), "r") as f:
        reason, t = f.attrs["reason"], f["time"][:]
        assert f.attrs["complete"] == False                    # noqa: E712
    assert "element 9 of body 'beam' inverted (det J = " in reason and "<= 0 at a quadrature " \
        "point) at t = " in reason
    assert 1.3e-4 < t[-1] < 1.5e-4                             # stopped where it happened
    if world().rank == 0:
        assert "Traceback" not in err and "inverted" in err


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
