"""Newton solves of a symmetric tangent (elastic forces and constant loads, no constraint
equations) factor it by MUMPS's LDLᵀ (``pc_type cholesky``): the same solution as LU, the
choice recorded, LU back with ``pc_type = "lu"`` (the scene's petsc_options, or
``-ancf_pc_type lu``); damping, a follower pressure or joints
keep LU."""

import json

import h5py
import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, run_example

BEAM = ["bodies.beam.elements=300"]         # 3612 unknowns: MUMPS (above SMALL_DIRECT) serially


def model(name, *over):
    return build_model(load_scene(example(name), list(over)), PETSc.COMM_WORLD)


@pytest.mark.parametrize("name, over, symmetric", [
    ("cantilever_static.toml", [], True),                        # Hooke, a point force
    ("cantilever_damped.toml", [], False),                       # Navier-Stokes damping
    ("tire_large.toml", ["bodies.tire.divisions=[24,4]"], False),  # follower pressure
    ("tire_large.toml", ["bodies.tire.divisions=[24,4]", "loads=[]",
                         "gravity={g=[0.0, 0.0, -9.81]}"], True),
])
def test_which_tangents_are_symmetric(name, over, symmetric):
    m = model(name, *over)
    assert m.symmetric_tangent is symmetric
    if symmetric:                  # and the assembled tangent is
        x, v = m.initial_state()
        x.array[:] += 1e-3 * np.sin(np.arange(x.getLocalSize()) + x.getOwnershipRange()[0])
        J = m.create_mat()
        m.jacobian(0.0, x, v, 0.3, 2.0, J)
        assert J.isSymmetric(1e-10 * J.norm(PETSc.NormType.INFINITY))


def test_a_pendulum_with_joints_is_not_symmetric():
    assert model("planar_pendulum.toml").symmetric_tangent is False


def run_static(capsys, tmp, extra=()):
    out = run_example(capsys, "cantilever_static.toml", tmp / "r.h5", BEAM + list(extra))
    with h5py.File(out, "r") as f:
        return f["probes/tip"][()], json.loads(f.attrs["integrator_parameters"])


def test_static_newton_factors_by_ldlt_and_agrees_with_lu(shared_tmp, capsys):
    tip, params = run_static(capsys, shared_tmp)
    tip_lu, params_lu = run_static(capsys, shared_tmp, ['integrator.petsc_options={pc_type="lu"}'])
    assert params["factorization"] == "cholesky" and params_lu["factorization"] == "lu"
    assert np.abs(tip - tip_lu).max() <= 1e-10 * np.abs(tip_lu).max()


def test_ts_alpha_factors_by_ldlt_without_damping_and_preconditions_gmres_with_it():
    """Without damping the tangent is symmetric (LDLᵀ); with it, nearly symmetric: GMRES on
    the LDLᵀ of its upper triangle (solvers.NearlySymmetric)."""
    for name, expected in (("cantilever_static.toml", "cholesky"),
                           ("cantilever_damped.toml", "cholesky+gmres")):
        sc = load_scene(example(name), BEAM + [
            'integrator={method="ts_alpha", t_end=2e-5, dt=1e-5, rho_infinity=0.9}'])
        m = build_model(sc, PETSc.COMM_WORLD)
        integ = make_integrator(m, sc.data["integrator"])
        integ.run(None)
        assert integ.factorization == expected


def test_a_switch_to_lu_is_recorded_in_the_parameters(monkeypatch):
    """A nearly symmetric run whose LDLᵀ fails (here: MUMPS held to 1 MB, ICNTL(23), on the
    LDLᵀ's factor alone) finishes by LU and records the switch as ``factorization_switch``;
    a run without one records none."""
    from ancf_petsc.integrators import solvers
    sc = load_scene(example("cantilever_damped.toml"), BEAM + [
        'integrator={method="ts_alpha", t_end=2e-5, dt=1e-5, rho_infinity=0.9}'])
    m = build_model(sc, PETSc.COMM_WORLD)
    integ = make_integrator(m, sc.data["integrator"])
    integ.run(None)
    assert "factorization_switch" not in integ.parameters
    original = solvers.factor_without_pivoting

    def starved(pc):
        original(pc)
        pc.getFactorMatrix().setMumpsIcntl(23, 1)

    monkeypatch.setattr(solvers, "factor_without_pivoting", starved)
    integ = make_integrator(m, sc.data["integrator"])
    stats = integ.run(None)
    assert stats.steps_accepted == 2 and integ.factorization == "cholesky+gmres"
    assert integ.parameters["factorization_switch"] == {
        "from": "cholesky+gmres", "to": "lu", "reason": "DIVERGED_PCSETUP_FAILED",
        "gmres_iterations": 0, "linear_solve": 1}
