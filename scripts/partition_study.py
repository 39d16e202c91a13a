#!/usr/bin/env python
"""Element partitions of the pressurized tire (examples/tire_large.toml) side by side: for each
rank count (``--ranks``, default 2) and partition (``--partition``, default blocks graph) the
script starts ``mpirun -n R`` on itself in worker mode, which builds the model and one
preallocated Jacobian and reports

* ``setup_s``: build_model + create_mat (max over the ranks), ``partition_s``: the
  ``ANCF_Partition`` event (dual graph, MatPartitioning, numbering, report; max over the ranks);
* ``edge_cut`` / ``dual_graph_edges``, ``ghost_fraction_max``, ``ghost_fraction_total`` and the
  per-rank ``ghost`` and ``owned`` free coordinates (assembly.partition.PartitionQuality).

The runs alternate (blocks, graph, blocks, graph with ``--repeats 2``) so that a change of the
machine's load hits both. Last line of standard output: JSON {"plates", "runs": [...]}.

    python scripts/partition_study.py --plates 10000 --ranks 2 4 --repeats 2
    python scripts/partition_study.py -ancf_partition_mat_partitioning_type parmetis
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from _mpirun import run_worker   # scripts/_mpirun.py (this script's directory is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "tire_large.toml"
DIVISIONS = {96: (24, 4), 1000: (100, 10), 10000: (200, 50), 100000: (500, 200)}


def worker(args) -> dict:
    from mpi4py import MPI
    from petsc4py import PETSc

    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    PETSc.Log.begin()
    comm = PETSc.COMM_WORLD
    mpi = comm.tompi4py()
    n, m = DIVISIONS[args.plates]
    scene = load_scene(SCENE, [f"bodies.tire.divisions=[{n},{m}]",
                               f"parallel.partition={args.partition[0]}"])
    mpi.Barrier()
    t = time.perf_counter()
    model = build_model(scene, comm)
    J = model.create_mat()
    setup = mpi.allreduce(time.perf_counter() - t, op=MPI.MAX)
    part = mpi.allreduce(PETSc.Log.Event("ANCF_Partition").getPerfInfo()["time"], op=MPI.MAX)
    J.destroy()
    dm = model.dofmap
    q = dm.partition_quality
    return {"ranks": comm.getSize(), "partition": args.partition[0],
            "partitioner": dm.partitioner, "setup_s": setup, "partition_s": part,
            "edge_cut": q.edge_cut, "dual_graph_edges": q.edges,
            "ghost_fraction_max": q.ghost_fraction_max,
            "ghost_fraction_total": q.ghost_fraction_total,
            "ghost": q.ghost.tolist(), "owned": q.owned.tolist()}


def run_one(ranks, partition, args) -> dict | None:
    return run_worker(__file__, ranks, ["--plates", str(args.plates), "--partition", partition]
                      + args.petsc_args, args.timeout, f"{partition} on {ranks} ranks")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plates", type=int, default=10000, choices=sorted(DIVISIONS))
    ap.add_argument("--ranks", type=int, nargs="+", default=[2])
    ap.add_argument("--partition", nargs="+", choices=("blocks", "graph"),
                    default=["blocks", "graph"])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args, petsc_args = ap.parse_known_args()
    args.petsc_args = petsc_args
    if args.worker:
        import petsc4py
        petsc4py.init([sys.argv[0]] + petsc_args)
        out = worker(args)
        from mpi4py import MPI
        if MPI.COMM_WORLD.rank == 0:
            print(json.dumps(out), flush=True)
        return 0
    runs = []
    for r in args.ranks:
        for _ in range(args.repeats):
            for p in args.partition:
                x = run_one(r, p, args)
                runs.append(x)
                if x:
                    print(f"{r} ranks, {p} ({x['partitioner']}): edge cut {x['edge_cut']} of "
                          f"{x['dual_graph_edges']}, ghost fraction {x['ghost_fraction_max']:.4f}"
                          f" max, {x['ghost_fraction_total']:.4f} total; setup "
                          f"{x['setup_s']:.2f} s, partition {x['partition_s']:.3f} s",
                          file=sys.stderr, flush=True)
    print(json.dumps({"plates": args.plates, "runs": runs}))
    return 0 if all(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
