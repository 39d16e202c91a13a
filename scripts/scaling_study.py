#!/usr/bin/env python
"""Scaling study of the pressurized tire (issue 14): examples/tire_large.toml over mesh sizes
and rank counts.

For each rank count R (``--ranks``, default 1 2) and size (``--quick``: 10³ and 10⁴ plates;
default also 10⁵) the script starts ``mpirun -n R`` on itself in worker mode, which builds
the model and measures, every figure the maximum over the ranks:

* ``setup_s``: build_model (mesh, dof map and matrix pattern, reference data, terms) plus
  one Jacobian matrix, after a 96-plate model has loaded the compiled kernels;
  ``setup_cpu_s`` its process CPU time, split into ``setup_user_s`` (the set-up's own work)
  and ``setup_sys_s`` (the kernel's, here almost all page faults: ``setup_page_faults``
  minor faults), ``setup_fresh_mb`` the resident memory it added (the
  largest rank), ``setup_touch_s`` the time to first touch as much fresh memory right after
  it (what the set-up pays the machine for its memory, apart from its own work; the largest
  rank; ``--setup-only`` stops there), and ``fresh_memory_ns_per_byte`` what touching memory
  the process never used costs on this machine (measured before the set-up: a VM whose host
  reclaims free memory charges ~10 ns per byte at first touch, which is then most of the
  set-up of 10⁵ plates);
* ``residual_s``, ``jacobian_s``: one residual, one tangent assembled into the matrix (best of
  ``--repeats`` after warm-up);
* the static solve of the scene (one load step, Newton): ``solve_s`` = mean time of one linear
  solve (PETSc events PCSetUp + KSPSolve per Newton iteration: factorization and solve, or
  GAMG set-up and GMRES), ``step_s`` = mean wall time of one Newton iteration (residual,
  tangent, linear solve), ``ksp_iterations`` = mean Krylov iterations per linear solve,
  ``static_s`` the whole static solve and ``newton_iterations`` its Newton iterations (with
  the iterative solver's Eisenstat–Walker tolerances more and cheaper ones than with a fixed
  tolerance);
* ``dynamic_step_s``: mean wall time of one ts_alpha step (``--dynamic-steps`` steps of
  dt = 1e-4 s from rest, the pressure ramped over 1 s);
* ``memory_mb_per_rank``: the peak resident memory of a rank (getrusage; the largest rank,
  ``memory_mb_by_rank`` every rank's), and
  ``memory_kb_per_plate``: the growth of the peak over the resident memory before
  build_model (the interpreter, PETSc, numba: ~200 MB a rank), summed over the ranks, per
  plate;
* the element partition (``--partition blocks|graph``, the scene's ``[parallel] partition``;
  default blocks): ``edge_cut`` (dual-graph edges between elements of different ranks),
  ``ghost_fraction`` (ghost / owned coordinates, the largest over the ranks) and
  ``ghost_fraction_total`` (summed over the ranks), all 0 on one rank.

``--rounds N`` runs every (size, rank count) N times, the rank counts interleaved (1 2 1 2
...), and keeps for each the run with the fastest Newton step (with ``--setup-only``: set-up):
on a machine whose speed drifts from run to run, each rank count's best against the other's,
measured side by side; ``step_s_rounds`` (``setup_s_rounds``) records every round.

The solver is the package's default by size unless ``--solver direct|iterative`` (which
passes ``-ancf_pc_type lu`` or ``-ancf_ksp_type gmres``). Writes PNG plots into ``--out-dir``
(time per plate vs plates; whole-step speedup vs ranks) and the full record as JSON there;
the last line of standard output is JSON {"plates", "ranks", "partition", "setup_s",
"residual_s", "jacobian_s", "solve_s", "step_s", "memory_mb_per_rank", "ksp_iterations",
"edge_cut", "ghost_fraction", ...}, each
per-figure entry mapping a rank count (a string) to a list over ``plates`` (null where a
run failed).

    python scripts/scaling_study.py --quick                # 10^3, 10^4 plates on 1 and 2 ranks
    python scripts/scaling_study.py --ranks 1 2 4          # 10^3 ... 10^5
    python scripts/scaling_study.py --quick --ranks 2 --partition graph    # PT-Scotch
    python scripts/scaling_study.py --ranks 1 --setup-only     # set-up per plate, 10^3 ... 10^5

Further arguments are PETSc options for every run (e.g. ``-ancf_mat_mumps_icntl_7 0``).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

from _mpirun import run_worker   # scripts/_mpirun.py (this script's directory is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "tire_large.toml"
DIVISIONS = {96: (24, 4), 1000: (100, 10), 10000: (200, 50), 100000: (500, 200),
             200000: (1000, 200)}
FIGURES = ("setup_s", "setup_cpu_s", "setup_user_s", "setup_sys_s", "setup_page_faults",
           "setup_fresh_mb", "setup_touch_s", "fresh_memory_ns_per_byte", "residual_s",
           "jacobian_s", "solve_s", "step_s", "static_s", "newton_iterations",
           "dynamic_step_s", "memory_mb_per_rank", "memory_mb_by_rank", "memory_kb_per_plate",
           "ksp_iterations", "free_coordinates", "edge_cut", "ghost_fraction",
           "ghost_fraction_total")


# ------------------------------------------------------------------ worker (under mpirun)
def worker(args) -> dict:
    import resource

    from petsc4py import PETSc

    from ancf_petsc.integrators import make_integrator
    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    PETSc.Log.begin()
    comm = PETSc.COMM_WORLD
    mpi = comm.tompi4py()
    n, m = args.divisions
    over = [f"bodies.tire.divisions=[{n},{m}]", f"parallel.partition={args.partition}"]
    scene = load_scene(SCENE, over)

    def tmax(t):
        return mpi.allreduce(t, op=_max())

    small = build_model(load_scene(SCENE, ["bodies.tire.divisions=[24,4]"]), comm)
    sx, _ = small.initial_state()                  # load the compiled kernels, not per plate
    sf, sJ = small.create_vec(), small.create_mat()
    small.residual(0.5, sx, None, sf)
    small.jacobian(0.5, sx, None, 0.0, 0.0, sJ)
    for o in (sx, sf, sJ):
        o.destroy()
    del small
    fresh_ns = _fresh_memory_ns_per_byte()
    base_kb = _resident_kb()                       # the interpreter, PETSc, numba, ...
    mpi.Barrier()
    t0, u0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    model = build_model(scene, comm)
    J = model.create_mat()
    setup = tmax(time.perf_counter() - t0)
    u1 = resource.getrusage(resource.RUSAGE_SELF)
    user, system = u1.ru_utime - u0.ru_utime, u1.ru_stime - u0.ru_stime
    fresh_kb = _resident_kb() - base_kb
    setup_figures = {
        "setup_s": setup, "setup_cpu_s": tmax(user + system),
        "setup_user_s": tmax(user),                     # the set-up's own work ...
        "setup_sys_s": tmax(system),                    # ... and the kernel's: page faults
        "setup_page_faults": mpi.allreduce(u1.ru_minflt - u0.ru_minflt, op=_max()),
        "setup_fresh_mb": mpi.allreduce(fresh_kb, op=_max()) / 1024,
        "setup_touch_s": tmax(_touch_fresh(fresh_kb * 1024)),
        "fresh_memory_ns_per_byte": fresh_ns}
    if args.setup_only:
        return {"plates": n * m, "ranks": comm.getSize(), **setup_figures}
    x, v = model.initial_state()
    f = model.create_vec()
    model.residual(0.5, x, None, f)                 # warm-up (JIT)
    model.jacobian(0.5, x, None, 0.0, 0.0, J)

    def best(fn):
        out = float("inf")
        for _ in range(args.repeats):
            mpi.Barrier()
            t = time.perf_counter()
            fn()
            out = min(out, tmax(time.perf_counter() - t))
        return out

    residual = best(lambda: model.residual(0.5, x, None, f))
    jacobian = best(lambda: model.jacobian(0.5, x, None, 0.0, 0.0, J))
    for o in (x, v, f, J):
        o.destroy()

    events = [PETSc.Log.Event(e) for e in ("PCSetUp", "KSPSolve")]
    before = [e.getPerfInfo()["time"] for e in events]
    settings = dict(scene.data["integrator"])
    integ = make_integrator(model, settings)
    mpi.Barrier()
    t = time.perf_counter()
    stats = integ.run(None)
    static_wall = tmax(time.perf_counter() - t)
    newton = max(1, stats.newton_iterations)
    lin = sum(tmax(e.getPerfInfo()["time"] - b) for e, b in zip(events, before))
    ksp_its = integ.ksp_iterations / newton

    dyn = None
    if args.dynamic_steps > 0:
        dset = {"method": "ts_alpha", "t_end": args.dynamic_steps * 1e-4, "dt": 1e-4,
                "rho_infinity": 0.9}
        dscene = load_scene(SCENE, over + [f"integrator={_toml(dset)}"])
        dinteg = make_integrator(model, dscene.data["integrator"])
        mpi.Barrier()
        t = time.perf_counter()
        dstats = dinteg.run(None)
        dyn = tmax(time.perf_counter() - t) / max(1, dstats.steps_accepted)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    peaks = mpi.allgather(peak_kb)
    grown = sum(mpi.allgather(peak_kb - base_kb))
    quality = model.dofmap.partition_quality
    return {"plates": n * m, "ranks": comm.getSize(), "free_coordinates": model.dofmap.n_global,
            "partition": args.partition, "partitioner": model.dofmap.partitioner,
            "edge_cut": quality.edge_cut, "ghost_fraction": quality.ghost_fraction_max,
            "ghost_fraction_total": quality.ghost_fraction_total,
            **setup_figures, "residual_s": residual, "jacobian_s": jacobian,
            "solve_s": lin / newton, "step_s": static_wall / newton, "static_s": static_wall,
            "newton_iterations": stats.newton_iterations, "ksp_iterations": ksp_its,
            "linear_solver": getattr(integ, "linear_solver", None),
            "dynamic_step_s": dyn, "memory_mb_per_rank": max(peaks) / 1024.0,
            "memory_mb_by_rank": [k / 1024.0 for k in peaks],
            "memory_kb_per_plate": grown / (n * m)}


def _fill_s(a) -> float:
    """Seconds to write every element of ``a``."""
    t = time.perf_counter()
    a.fill(1.0)
    return time.perf_counter() - t


def _fresh_memory_ns_per_byte(mb: int = 64) -> float:
    """The cost of touching memory the process has not used before, per byte, less that of
    touching it again: on a VM whose free memory the host reclaims (this one: ~10 ns per
    byte, ~45 µs per 4 KB page) it dominates the set-up of large models."""
    import numpy as np
    a = np.empty(mb << 17)                        # doubles, not yet touched
    first, again = _fill_s(a), _fill_s(a)
    return max(0.0, first - again) / a.nbytes * 1e9


def _touch_fresh(nbytes: float) -> float:
    """Seconds to allocate and first touch ``nbytes`` of memory the process does not hold:
    what the set-up's own fresh memory costs at that moment, apart from its work."""
    import numpy as np
    return _fill_s(np.empty(max(1, int(nbytes) // 8)))


def _resident_kb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024.0


def _toml(d: dict) -> str:
    return "{" + ", ".join(f"{k}={json.dumps(v)}" for k, v in d.items()) + "}"


def _max():
    from mpi4py import MPI
    return MPI.MAX


# ------------------------------------------------------------------ driver
def run_one(plates, ranks, args) -> dict | None:
    n, m = DIVISIONS[plates]
    worker_args = ["--divisions", str(n), str(m), "--repeats", str(args.repeats),
                   "--dynamic-steps", str(args.dynamic_steps), "--partition", args.partition]
    worker_args += ["--setup-only"] if args.setup_only else []
    solver = {"direct": ["-ancf_pc_type", "lu"], "iterative": ["-ancf_ksp_type", "gmres"]}
    worker_args += solver.get(args.solver, []) + args.petsc_args   # e.g. -ancf_partition_*
    t = time.perf_counter()
    out = run_worker(__file__, ranks, worker_args, args.timeout,
                     f"{plates} plates on {ranks} ranks")
    if out is not None:
        out["wall_s"] = time.perf_counter() - t
    return out


def _report(x: dict | None, plates: int, args) -> None:
    """One worker run's figures, on standard error."""
    if x and args.setup_only:
        print(f"  setup {x['setup_s']:.2f} s ({x['setup_s'] / plates * 1e3:.3f} ms/plate; user "
              f"{x['setup_user_s'] / plates * 1e3:.3f} ms/plate, system "
              f"{x['setup_sys_s']:.2f} s, {x['setup_page_faults']} page faults), of which "
              f"touching its {x['setup_fresh_mb']:.0f} MB of fresh memory "
              f"{x['setup_touch_s']:.2f} s", file=sys.stderr, flush=True)
    elif x:
        print(f"  setup {x['setup_s']:.2f} s, residual {x['residual_s'] * 1e3:.1f} ms, "
              f"jacobian {x['jacobian_s'] * 1e3:.1f} ms, solve {x['solve_s']:.2f} s "
              f"({x['linear_solver']}, {x['ksp_iterations']:.1f} its), step "
              f"{x['step_s']:.2f} s, {x['memory_mb_per_rank']:.0f} MB/rank, "
              f"{x['memory_kb_per_plate']:.0f} KB/plate, {x['partitioner']} "
              f"partition: edge cut {x['edge_cut']}, ghost fraction "
              f"{x['ghost_fraction']:.4f} (max), {x['ghost_fraction_total']:.4f} "
              "(total)", file=sys.stderr, flush=True)


def plots(record, out_dir: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plates, ranks = record["plates"], record["ranks"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    for key, style in (("setup_s", "o-"), ("residual_s", "s-"), ("jacobian_s", "^-"),
                       ("solve_s", "v-"), ("step_s", "D-")):
        for r in ranks:
            ys = record[key][str(r)]
            pts = [(p, y / p * 1e6) for p, y in zip(plates, ys) if y is not None]
            if pts:
                ax.loglog(*zip(*pts), style, label=f"{key[:-2]} ({r} rank{'s' if r > 1 else ''})",
                          alpha=1.0 if r == ranks[0] else 0.6)
    ax.set_xlabel("plates")
    ax.set_ylabel("time per plate [µs]")
    ax.set_title("pressurized tire: cost per plate")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    base = str(ranks[0])
    for i, p in enumerate(plates):
        pts = [(r, record["step_s"][base][i] / record["step_s"][str(r)][i]) for r in ranks
               if record["step_s"][str(r)][i] and record["step_s"][base][i]]
        if pts:
            ax.plot(*zip(*pts), "o-", label=f"{p} plates, Newton step")
    ax.plot(ranks, [r / ranks[0] for r in ranks], "k--", label="ideal")
    ax.set_xlabel("ranks")
    ax.set_ylabel(f"speedup over {base} rank")
    ax.set_title("whole Newton step")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = out_dir / "scaling_study.png"
    fig.savefig(path, dpi=120)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10^3 and 10^4 plates only")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--plates", type=int, nargs="+", choices=sorted(DIVISIONS))
    ap.add_argument("--solver", choices=("default", "direct", "iterative"), default="default")
    ap.add_argument("--partition", choices=("blocks", "graph"), default="blocks",
                    help="element partition ([parallel] partition; graph: PT-Scotch unless "
                         "-ancf_partition_mat_partitioning_type says otherwise)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="best of N residuals and Jacobians in each run")
    ap.add_argument("--rounds", type=int, default=1,
                    help="run each (plates, ranks) N times, the rank counts interleaved, and "
                         "keep each one's run with the fastest Newton step (set-up with "
                         "--setup-only); every round's figure is recorded")
    ap.add_argument("--dynamic-steps", type=int, default=2)
    ap.add_argument("--setup-only", action="store_true",
                    help="measure the set-up only (no residual, Jacobian or solves)")
    ap.add_argument("--timeout", type=float, default=3600.0)
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "scaling"))
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--divisions", type=int, nargs=2, help=argparse.SUPPRESS)
    args, petsc_args = ap.parse_known_args()
    args.petsc_args = petsc_args                         # PETSc options, passed to the workers
    if args.worker:
        import petsc4py
        petsc4py.init([sys.argv[0]] + petsc_args)
        out = worker(args)
        from mpi4py import MPI
        if MPI.COMM_WORLD.rank == 0:
            print(json.dumps(out), flush=True)
        return 0
    if args.rounds < 1 or args.repeats < 1:
        ap.error("--rounds and --repeats must be at least 1")
    plates = args.plates or ([1000, 10000] if args.quick else [1000, 10000, 100000])
    out_dir = pathlib.Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    key = "setup_s" if args.setup_only else "step_s"     # what picks the best round
    runs, rounds = {}, {}
    for p in plates:
        for k in range(args.rounds):                  # the rank counts interleaved: 1 2 1 2 ...
            for r in args.ranks:
                print(f"{p} plates on {r} rank{'s' if r > 1 else ''}"
                      + (f" (round {k + 1} of {args.rounds})" if args.rounds > 1 else "") + " ...",
                      file=sys.stderr, flush=True)
                x = run_one(p, r, args)
                rounds.setdefault((p, r), []).append(x)
                _report(x, p, args)
        for r in args.ranks:
            done = rounds[(p, r)]
            runs[(p, r)] = None if None in done else min(done, key=lambda x: x[key])
    record = {"plates": plates, "ranks": args.ranks, "solver": args.solver,
              "partition": args.partition}
    for fig in FIGURES:
        record[fig] = {str(r): [None if runs[(p, r)] is None else runs[(p, r)].get(fig)
                                for p in plates] for r in args.ranks}
    record["linear_solver"] = {str(r): [None if runs[(p, r)] is None else
                                        runs[(p, r)].get("linear_solver") for p in plates]
                               for r in args.ranks}
    record["rounds"] = args.rounds
    record[key + "_rounds"] = {str(r): [[None if x is None else x[key] for x in rounds[(p, r)]]
                                        for p in plates] for r in args.ranks}
    record["plot"] = str(plots(record, out_dir))
    (out_dir / "scaling_study.json").write_text(json.dumps(record, indent=1))
    print(json.dumps(record))
    return 0 if all(runs.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
