#!/usr/bin/env python
"""What one step of the time loop costs against its own physics (issue 10, "a lean time loop").

On a scene (default: examples/planar_pendulum.toml, the §8.4 pendulum: 8 beam2d elements and
a pin, at E = 2e11 Pa), after JIT warm-up, best of several repeats (serial; process CPU time,
so that other jobs on the machine do not count):

* ``residual_us``: one model residual R(q, q̇, t) through PETSc (gather, kernels, assembly);
* ``inner_loop_us``: one TLISMNI inner-loop evaluation (eqs. 18, 19, 17: a consistent
  q, q̇, q̈, λ from a guess), the evaluation every TLISMNI method makes per iterate;
* ``ts_alpha_step_us``: the marginal CPU time of a Newton iteration in a real fixed-step
  ts_alpha run: (CPU over 2 t_end − CPU over t_end) / (their difference in Newton
  iterations), so the one-time set-up cancels (``--t-end``, ``--dt``), i.e. the cost of one Newton step inside TS/SNES;
* ``ts_alpha_floor_us``: the in-process floor of that Newton step: the same run's residuals,
  Jacobians and factorizations per Newton iteration, each timed by calling the physics and
  algebra directly: one model residual (as above), one tangent (the model's COO values
  written into the augmented index-3 matrix and assembled), one LU factorization and solve
  of that matrix with the run's solver. Everything else in a Newton step (TS/SNES
  bookkeeping, the callbacks' glue, constraint terms) is the overhead the target bounds.

The last line is JSON {"scene", "young", "coordinates", "constraints", "residual_us",
"inner_loop_us", "inner_over_residual", "ts_alpha_step_us", "ts_alpha_floor_us",
"step_over_floor", "solver"}. Targets (issue 10): inner_over_residual ≤ 3, step_over_floor ≤ 2.

    python scripts/bench_step.py [--scene FILE] [--young E] [--calls N] [--repeats R]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


CLOCK = time.process_time
"""CPU time of this process: on a shared machine a process that is descheduled does not
count the time others take (the benchmark is serial, single-threaded)."""


def best_us(fn, calls, repeats):
    best = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        for _ in range(calls):
            fn()
        best = min(best, (CLOCK() - t0) / calls)
    return best * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "examples" / "planar_pendulum.toml"))
    ap.add_argument("--young", type=float, default=2e11, help="materials.*.young (Pa)")
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=0.05)
    ap.add_argument("--dt", type=float, default=1e-4)
    args = ap.parse_args()

    import numpy as np
    from petsc4py import PETSc

    from ancf_petsc.integrators import make_integrator
    from ancf_petsc.integrators.alpha2 import alpha_parameters
    from ancf_petsc.integrators.index3 import Index3Equations
    from ancf_petsc.integrators.solvers import DirectSolver
    from ancf_petsc.integrators.tlismni_core import TLISMNICore
    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    scene0 = load_scene(args.scene)
    mats = list(scene0.data["materials"])
    sets = [f"materials.{m}.young={args.young}" for m in mats]
    sets.append(f'integrator={{method="ts_alpha", t_end={args.t_end}, dt={args.dt}}}')
    scene = load_scene(args.scene, sets)
    comm = PETSc.COMM_WORLD
    model = build_model(scene, comm)
    model.warm_up()
    q, v = model.initial_state()
    f = model.create_vec()

    # ---------------------------------------------------------------- residual, inner loop
    residual_us = best_us(lambda: model.residual(0.0, q, v, f), args.calls, args.repeats)
    core = TLISMNICore(model, model.constraints)

    def inner():
        core.release(core.consistent_state(0.0, q, v))

    inner()
    inner_us = best_us(inner, args.calls, args.repeats)

    # ---------------------------------------------------------------- a real ts_alpha run
    def best_run(t_end):
        """(stats, CPU s) of the fastest of several ts_alpha runs over t_end."""
        integ_data = dict(scene.data["integrator"], t_end=t_end)
        best = None
        for _ in range(max(1, args.repeats // 2)):
            integ = make_integrator(model, integ_data)
            t0 = CLOCK()
            stats = integ.run()
            cpu = CLOCK() - t0
            if best is None or cpu < best[1]:
                best = stats, cpu
        return best

    # the marginal cost: runs over t_end and 2 t_end, so that the set-up (consistent start,
    # TS and solver creation, first symbolic factorization) cancels
    (st1, cpu1), (st, cpu2) = best_run(args.t_end), best_run(2 * args.t_end)
    newton_marginal = st.newton_iterations - st1.newton_iterations
    run_cpu_s = cpu2 - cpu1
    per_newton = {"residuals": (st.force_evaluations - st1.force_evaluations) / newton_marginal,
                  "jacobians": (st.jacobian_evaluations - st1.jacobian_evaluations)
                  / newton_marginal}

    # ---------------------------------------------------------------- the floor's pieces
    if not model.constraints:
        raise SystemExit("bench_step.py: the floor is measured on a constrained scene")
    eqs = Index3Equations(model)
    eqs.params = alpha_parameters(1.0)
    st0 = core.consistent_state(0.0, q, v)
    U, V = eqs.initial(st0, args.dt)
    A, F = eqs.create_vec(), eqs.create_vec()
    P = eqs.create_mat()
    eqs._stage = (0.0, args.dt, U.getArray(readonly=True).copy())
    t_stage = eqs.params["alpha_f"] * args.dt

    eqs.jacobian(None, t_stage, U, V, A, 1.0, 1.0, P, P)          # the full pattern once
    vals, sl = eqs.vals.copy(), eqs.sl["model"]

    def function():
        model.residual(0.0, q, v, f)

    def jacobian():
        vals[sl] = model.jacobian_values(0.0, q, v, 1.0, 1.0)
        P.setValuesCOO(vals)                                        # assembles

    solver = DirectSolver(P, "bench_floor_", eqs.shape[1])
    x = U.duplicate()
    eqs.function(None, t_stage, U, V, A, F)

    def factor_solve():
        P.stateIncrease()          # a new matrix state: the solver refactors
        solver.solve(F, x)

    fn_us = best_us(function, args.calls, args.repeats)
    jac_us = best_us(jacobian, args.calls // 2, args.repeats)
    lu_us = best_us(factor_solve, args.calls // 2, args.repeats)
    floor = per_newton["residuals"] * fn_us + per_newton["jacobians"] * (jac_us + lu_us)
    step_us = run_cpu_s / newton_marginal * 1e6
    out = {"scene": args.scene, "young": args.young, "coordinates": core.n,
           "constraints": core.m, "residual_us": residual_us, "inner_loop_us": inner_us,
           "inner_over_residual": inner_us / residual_us,
           "ts_alpha_step_us": step_us, "ts_alpha_floor_us": floor,
           "step_over_floor": step_us / floor, "solver": solver.solver_type,
           "floor_parts_us": {"function": fn_us, "jacobian": jac_us, "factor_solve": lu_us},
           "per_newton": per_newton, "newton_per_step": st.newton_iterations / st.steps_accepted}
    print(f"residual {residual_us:.1f} us, inner loop {inner_us:.1f} us "
          f"({inner_us / residual_us:.2f}x); ts_alpha Newton step {step_us:.1f} us, floor "
          f"{floor:.1f} us ({step_us / floor:.2f}x; function {fn_us:.1f}, jacobian {jac_us:.1f}, "
          f"LU {lu_us:.1f} us, {solver.solver_type})")
    print(json.dumps(out))
    core.release(st0)
    for o in (q, v, f, U, V, A, F, P, x, solver):
        o.destroy()
    core.destroy()
    eqs.destroy()


if __name__ == "__main__":
    main()
