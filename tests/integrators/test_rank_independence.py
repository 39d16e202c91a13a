"""Rank-independent adaptive runs (issue 13, item 4): the reductions that steer a run (error
norms, Newton and outer-loop convergence tests, stiffness detection) are reproducible
(:mod:`ancf_petsc.integrators.collectives`), so an adaptive constrained run takes the same
steps on 1 and 2 ranks. What remains are round-off differences of the states (PETSc's
serial LU against MUMPS, the ghost summation order of the residual), which the error
control feeds back into the step sizes at the round-off level of the states, not of t.

Under ``mpirun -n 2`` each test runs the scene on both ranks (COMM_WORLD) and on rank 0 alone
(COMM_SELF) in the same process and compares the step sequences; serially it is skipped."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example, world

SOFT = "materials.steel.young=2e6"
CASES = {     # name: (overrides, bound on max |t_1 - t_2| / t_end; measured in the comment)
    "tlismni_adams": ([SOFT, "integrator.t_end=0.02"], 1e-9),                    # 8.6e-11
    "ts_alpha_tol": ([SOFT, 'integrator={method="ts_alpha", t_end=0.05, tol=1e-5}'],
                     1e-13),                                                     # 3.6e-15
    # DE's error estimates at order k are k-th differences of the derivatives, which turn
    # the states' round-off (1e-13) into 1e-5 relative changes of the chosen step: the
    # same steps and orders, times 3.3e-6 t_end apart
    "explicit_adams": ([SOFT, 'integrator={method="explicit_adams", t_end=0.02, '
                              'dt=1e-5}'], 1e-5),
}


def steps(scene, comm):
    model = build_model(scene, comm)
    t, tip = [], []

    def observe(time, x, v=None):
        t.append(time)
        tip.append(model.probe_values(x)[0, :2].copy())

    stats = make_integrator(model, scene.data["integrator"]).run(observe)
    return np.array(t), np.array(tip), stats


@pytest.mark.skipif(world().size == 1, reason="compares 2 ranks with 1 rank")
@pytest.mark.parametrize("case", list(CASES))
def test_adaptive_steps_do_not_depend_on_the_rank_count(case):
    overrides, bound = CASES[case]
    scene = load_scene(example("planar_pendulum.toml"), overrides)
    t2, tip2, s2 = steps(scene, PETSc.COMM_WORLD)
    result = None
    if world().rank == 0:
        t1, tip1, s1 = steps(scene, PETSc.COMM_SELF)
        result = ((s1.steps_accepted, s1.steps_rejected, s1.outer_iterations,
                   s1.newton_iterations), len(t1) == len(t2) and
                  float(np.abs(t1 - t2).max() / t1[-1]),
                  len(t1) == len(t2) and float(np.abs(tip1 - tip2).max() / np.abs(tip1).max()))
    counts, dt, dtip = world().bcast(result)
    assert counts == (s2.steps_accepted, s2.steps_rejected, s2.outer_iterations,
                      s2.newton_iterations)
    assert dt is not False and dt <= bound
    assert dtip <= max(bound, 1e-9)                 # tip positions: 8e-13 (tlismni_adams)
