#!/usr/bin/env python
"""Resident memory per plate of the pressurized tire (examples/tire_large.toml) at each setup
stage, one rank: what issue 14's "≤ 60 KB per plate before factorization" is measured on.

    python scripts/memory_breakdown.py [--divisions AROUND ACROSS ...]

For each mesh (default 100 × 10, 200 × 50: 10³ and 10⁴ plates; 500 × 200 is 10⁵ and needs
~9 GB) the growth of the resident set size (``/proc/self/status`` VmRSS) per plate after
``build_model``, after a Jacobian matrix, after the state vectors and one residual, after
one Jacobian evaluation (the first touch of its value arrays) — together what a static run
holds before factorization, ``total`` — and after the mass matrix (assembled when first used:
what a dynamic run adds, ``total_dynamic``), with the CPU time of ``build_model`` and the
largest arrays the model holds, and the rank's mesh-description arrays
(``mesh_description_*``, per plate and per node of the whole mesh: they fall ~1/N on N ranks;
``mpirun -n 2`` prints rank 0's). The
JIT code is compiled on a small mesh first (not per plate). The last line is JSON {plates: {"stages_kb_per_plate": {...}, "total_kb_per_plate",
"total_dynamic_kb_per_plate", "build_model_cpu_s", "arrays_kb_per_plate": {...}}}.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "tire_large.toml"


def resident_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def arrays(obj, path, floor, out, depth=0, seen=None):
    """{path: bytes} of the numpy arrays above ``floor`` bytes reachable from ``obj``."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 3:
        return out
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        if obj.nbytes > floor:
            out[path] = obj.nbytes
    elif isinstance(obj, dict):
        for k, v in obj.items():
            arrays(v, f"{path}[{k!r}]", floor, out, depth + 1, seen)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            arrays(v, f"{path}[{i}]", floor, out, depth + 1, seen)
    elif hasattr(obj, "__dict__"):
        for k, v in vars(obj).items():
            arrays(v, f"{path}.{k}", floor, out, depth + 1, seen)
    return out


def mesh_description_bytes(model) -> dict:
    """{name: bytes} of the mesh-description arrays this rank holds: the reference and initial
    coordinates, equation numbers and owners of its local nodes and its element ids. The mesh
    description is distributed (docs/notes.md, *Distributed setup*): these are sized by the
    rank's share of the mesh, and the bodies hold no connectivity or node arrays (their
    meshes generate what is asked)."""
    part = model.dofmap.partition
    return {"e_ref_loc": model.e_ref_loc.nbytes, "v0_loc": model.v0_loc.nbytes,
            "partition.eq_loc": part.eq_loc.nbytes, "partition.owner_loc": part.owner_loc.nbytes,
            "partition.local_nodes": part.local_nodes.nbytes,
            "partition.elements": sum(e.nbytes for e in part.elements)}


def measure(around: int, across: int) -> dict:
    from petsc4py import PETSc

    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    plates = around * across
    scene = load_scene(SCENE, [f"bodies.tire.divisions=[{around},{across}]"])
    stages, r0 = {}, resident_kb()
    last = r0
    t = time.process_time()
    model = build_model(scene, PETSc.COMM_WORLD)
    cpu = time.process_time() - t

    def stage(name):
        nonlocal last
        now = resident_kb()
        stages[name] = (now - last) / plates
        last = now

    stage("build_model")
    J = model.create_mat()
    stage("jacobian_matrix")
    x, v = model.initial_state()
    f = model.create_vec()
    model.residual(0.5, x, None, f)
    stage("vectors_and_residual")
    model.jacobian(0.5, x, None, 0.0, 0.0, J)
    stage("jacobian_values")
    static = (last - r0) / plates
    model.mass.mat
    stage("mass_matrix")
    held = arrays(model, "model", 512 * plates, {})
    desc = mesh_description_bytes(model)
    for o in (x, v, f, J):
        o.destroy()
    return {"free_coordinates": model.dofmap.n_global, "stages_kb_per_plate": stages,
            "total_kb_per_plate": static, "total_dynamic_kb_per_plate": (last - r0) / plates,
            "build_model_cpu_s": cpu,
            "mesh_description_kb_per_plate": sum(desc.values()) / plates / 1024,
            "mesh_description_bytes_per_node": sum(desc.values()) / model.dofmap.n_nodes,
            "mesh_description_kb_per_plate_by_array": {k: b / plates / 1024
                                                       for k, b in desc.items()},
            "arrays_kb_per_plate": {k: b / plates / 1024 for k, b in held.items()}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--divisions", type=int, nargs=2, action="append", metavar=("AROUND", "ACROSS"))
    args = ap.parse_args()
    meshes = args.divisions or [[100, 10], [200, 50]]
    from petsc4py import PETSc

    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.builder import build_model

    warm = build_model(load_scene(SCENE, ["bodies.tire.divisions=[24,4]"]), PETSc.COMM_WORLD)
    x, v = warm.initial_state()
    f, J = warm.create_vec(), warm.create_mat()
    warm.residual(0.5, x, None, f)
    warm.jacobian(0.5, x, None, 0.0, 0.0, J)
    out = {}
    rank0 = PETSc.COMM_WORLD.getRank() == 0
    for around, across in meshes:
        r = out[around * across] = measure(around, across)
        if not rank0:
            continue
        print(f"{around * across} plates ({r['free_coordinates']} free coordinates), "
              f"build_model {r['build_model_cpu_s']:.2f} s CPU")
        for k, kb in r["stages_kb_per_plate"].items():
            print(f"  {k:24s} {kb:7.1f} KB per plate")
        print(f"  {'total (static)':24s} {r['total_kb_per_plate']:7.1f} KB per plate")
        print(f"  {'total with M (dynamic)':24s} {r['total_dynamic_kb_per_plate']:7.1f} KB per plate; arrays: "
              + ", ".join(f"{k} {kb:.1f}" for k, kb in r["arrays_kb_per_plate"].items()))
        print(f"  {'mesh description, rank 0':24s} {r['mesh_description_kb_per_plate']:7.2f} KB per "
              f"plate of the whole mesh ({r['mesh_description_bytes_per_node']:.0f} B per node)")
    if rank0:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
