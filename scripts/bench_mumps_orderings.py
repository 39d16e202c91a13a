#!/usr/bin/env python
"""MUMPS orderings (and other ICNTL/CNTL settings) on the tangent of the pressurized tire
(examples/tire_large.toml at full pressure), side by side in one process, on 1 or N ranks:
the first factorization (analysis + numeric), a numeric refactorization, one solve (wall, and
the mean process CPU time per rank), MUMPS's ordering (INFOG(7)), flops (RINFOG(3)), factor
entries (INFOG(29)) and the relative residual. What chose `solvers.MUMPS_OPTIONS`.

    python scripts/bench_mumps_orderings.py [--divisions 200 50]
    mpirun -n 2 python scripts/bench_mumps_orderings.py --sets '[["pord",{"7":4}],["amf",{"7":2}]]'

``--sets``: JSON list of [name, {icntl: value, "c<k>": cntl value, "pc": "lu" | "cholesky"}].
One JSON line per set. ``--symmetric``: the tire under gravity (no follower pressure), whose
tangent is symmetric: LU against MUMPS's LDLᵀ (``"pc": "cholesky"``) on the same matrix, e.g.

    python scripts/bench_mumps_orderings.py --symmetric --sets '[["lu",{"7":2}],["ldlt",{"7":2,"pc":"cholesky"}]]'

"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_SETS = [["auto (PORD here)", {}], ["amd", {"7": 0}], ["amf", {"7": 2}],
                ["qamd", {"7": 6}], ["pord", {"7": 4}]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--divisions", type=int, nargs=2, default=[200, 50])
    ap.add_argument("--sets", default=json.dumps(DEFAULT_SETS))
    ap.add_argument("--partition", choices=("blocks", "graph"), default="blocks",
                    help="the scene's [parallel] partition (graph: PT-Scotch)")
    ap.add_argument("--symmetric", action="store_true",
                    help="the tire under gravity instead of the follower pressure: a symmetric "
                         "tangent (K), for sets with \"pc\": \"cholesky\"")
    args, petsc_args = ap.parse_known_args()
    import sys

    import petsc4py
    petsc4py.init([sys.argv[0]] + petsc_args)
    from petsc4py import PETSc

    from ancf_petsc.integrators.solvers import factor_without_pivoting
    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    comm = PETSc.COMM_WORLD
    mpi = comm.tompi4py()
    a, b = args.divisions
    over = [f"bodies.tire.divisions=[{a},{b}]", f"parallel.partition={args.partition}"]
    if args.symmetric:
        over += ["loads=[]", "gravity={g=[0.0, 0.0, -9.81]}"]
    m = build_model(load_scene(ROOT / "examples" / "tire_large.toml", over), comm)
    x, _ = m.initial_state()
    J = m.create_mat()
    m.jacobian(1.0, x, None, 0.0, 0.0, J)
    rhs, y = m.create_vec(), m.create_vec()
    rhs.set(1.0)

    def clock():
        mpi.Barrier()
        return time.perf_counter(), time.process_time()

    for name, settings in json.loads(args.sets):
        ksp = PETSc.KSP().create(comm)
        ksp.setOperators(J)
        ksp.setType("preonly")
        pc = ksp.getPC()
        pc.setType(settings.pop("pc", "lu"))
        pc.setFactorSolverType("mumps")
        if settings.pop("spd", False):                 # MUMPS's SYM = 1 (no pivoting)
            factor_without_pivoting(pc)
        else:
            pc.setFactorSetUpSolverType()
        F = pc.getFactorMatrix()
        F.setMumpsIcntl(14, 50)
        for k, v in settings.items():
            if k.startswith("c"):
                F.setMumpsCntl(int(k[1:]), float(v))
            else:
                F.setMumpsIcntl(int(k), int(v))
        w0, c0 = clock()
        ksp.setUp()
        w1, c1 = clock()
        m.jacobian(1.0, x, None, 0.0, 0.0, J)          # the same values, a new state
        w2, c2 = clock()
        ksp.setUp()                                    # numeric factorization only
        w3, c3 = clock()
        ksp.solve(rhs, y)
        w4, _ = clock()
        r = rhs.duplicate()
        J.mult(y, r)
        r.axpy(-1.0, rhs)
        out = {"name": name, "ranks": comm.getSize(), "pc": pc.getType(), "first_s": w1 - w0,
               "numeric_s": w3 - w2, "numeric_cpu_s": mpi.allreduce(c3 - c2) / comm.getSize(),
               "solve_s": w4 - w3, "ordering": int(F.getMumpsInfog(7)),
               "gflops": float(F.getMumpsRinfog(3)) / 1e9,
               "gflops_estimated": float(F.getMumpsRinfog(1)) / 1e9,
               "delayed_pivots": int(F.getMumpsInfog(13)),
               "rank_gflops": [g / 1e9 for g in mpi.allgather(float(F.getMumpsRinfo(3)))],
               "factor_entries": int(F.getMumpsInfog(29)),
               "residual": r.norm() / rhs.norm()}
        if comm.getRank() == 0:
            print(json.dumps(out), flush=True)
        ksp.destroy()
        r.destroy()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
