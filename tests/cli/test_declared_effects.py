"""Only declared effects are computed: the model lists its force terms, and an undeclared
term is neither built nor evaluated (checked by the term list and call counts)."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.loads import gravity as gravity_module
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example


def evaluate(model, n=3):
    x, v = model.initial_state()
    f = model.create_vec()
    for _ in range(n):
        model.residual(0.5, x, v, f)
    return f


def test_term_list_of_the_cantilever():
    m = build_model(load_scene(example("cantilever_static.toml")), PETSc.COMM_WORLD)
    assert m.term_names == ["internal:beam:hooke", "point_force:0"]
    evaluate(m, 3)
    assert all(t.calls == 3 for t in m.terms)


def test_gravity_is_built_and_evaluated_only_when_declared(monkeypatch):
    built = []
    real = gravity_module.Gravity.__init__

    def counting_init(self, *a, **k):
        built.append(1)
        real(self, *a, **k)

    monkeypatch.setattr(gravity_module.Gravity, "__init__", counting_init)
    plain = build_model(load_scene(example("cantilever_static.toml")), PETSc.COMM_WORLD)
    assert built == [] and not any("gravity" in n for n in plain.term_names)
    heavy = build_model(load_scene(example("cantilever_static.toml"), ["gravity.g=[0, 0, -9.81]"]),
                        PETSc.COMM_WORLD)
    assert built == [1] and "gravity" in heavy.term_names
    evaluate(heavy, 2)
    assert {t.name: t.calls for t in heavy.terms}["gravity"] == 2


def test_scene_without_load_has_no_load_term():
    m = build_model(load_scene(example("cantilever_static.toml"), ["loads=[]"]), PETSc.COMM_WORLD)
    assert m.term_names == ["internal:beam:hooke"]
    f = evaluate(m, 1)
    assert f.norm() < 1e-13 * 2e11 * 0.01      # round-off relative to E A


def test_total_gravity_force_is_mg():
    m = build_model(load_scene(example("cantilever_static.toml"), ["gravity.g=[0, 0, -9.81]", "loads=[]",
                                                                   "constraints=[]"]), PETSc.COMM_WORLD)
    x, _ = m.initial_state()
    f = m.create_vec()
    m.residual(0.0, x, None, f)            # R = −Q_g at the stress-free reference
    dm = m.dofmap
    comp = dm.global_ldofs % dm.dofs_per_node
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    z_rows = dm.eq_loc[owned & (comp == 2)] - dm.rstart
    fz = -f.getArray()[z_rows].sum()
    total = PETSc.COMM_WORLD.tompi4py().allreduce(fz)
    assert abs(total - (-9.81 * 7800 * 0.01 * 1.0)) < 1e-9 * 7800


def test_zero_viscosity_builds_no_damping_term():
    m = build_model(load_scene(example("cantilever_damped.toml"), ["materials.steel.viscosity=0.0"]),
                    PETSc.COMM_WORLD)
    assert not any(n.startswith("damping") for n in m.term_names) and not m.needs_velocity
    d = build_model(load_scene(example("cantilever_damped.toml")), PETSc.COMM_WORLD)
    assert "damping:beam:navier_stokes" in d.term_names and d.needs_velocity


def test_generalized_force_on_a_gradient_coordinate():
    """A load on r_x of the tip acts on exactly those three coordinates."""
    m = build_model(load_scene(example("cantilever_static.toml"), ['loads.0.vector="r_x"']),
                    PETSc.COMM_WORLD)
    x, _ = m.initial_state()
    f = m.create_vec()
    m.residual(5.0, x, None, f)        # ramp complete: full force, no elastic force at reference
    dm = m.dofmap
    owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
    vals = np.zeros(dm.n_nodes * dm.dofs_per_node)
    vals[dm.global_ldofs[owned]] = f.getArray()[dm.eq_loc[owned] - dm.rstart]
    vals = PETSc.COMM_WORLD.tompi4py().allreduce(vals)
    tip = 10 * dm.dofs_per_node
    nz = np.flatnonzero(np.abs(vals) > 1e-3)        # above the round-off of Q_int (E A = 2e9 N)
    assert list(nz) == [tip + 3 + 2] and vals[tip + 5] == pytest.approx(5.0e4)
