#!/usr/bin/env python
"""A/B timing of the kernels of this checkout against those of a reference checkout, in one
process, alternating A and B call by call so that a busy machine slows both alike.

The reference is a source tree from before the law table (issue 15: ``ancf_petsc/elements/
continuum*.py``, ``viscous*.py``; e.g. ``git worktree add --detach /tmp/ref 99de938``). Its
``ancf_petsc`` package is copied to a temporary directory as the package ``ancf_ref`` (its
imports are relative) and its kernels are called with its own law codes (2D: Hooke plane
stress 0, plane strain 1, hyperelastic = 3D code + 1; params [λ, μ]).

Cases: the headline rules of `bench_kernels.py` (beam3d 5x3x1, beam2d 5x3, plate 4x4x2) for
every elastic and damping law, force and tangent, plus the pressure load. For each case the
best of ``--rounds`` alternated calls per side; the ratio is A/B (< 1: this checkout faster).
Prints a table and, as the last line, JSON {case: {"a_us", "b_us", "ratio"}, "geomean": …}.

Usage: python scripts/bench_kernels_ab.py --ref /tmp/ref [--elements 4000] [--rounds 15]
"""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_kernels as bk  # noqa: E402
from ancf_petsc.kernels import elastic2d, elastic3d, viscous2d, viscous3d  # noqa: E402
from ancf_petsc.loads import pressure  # noqa: E402
from ancf_petsc.materials import laws  # noqa: E402
from ancf_petsc.materials.plane import plane_params  # noqa: E402


def load_reference(src: Path):
    """The reference tree's ancf_petsc as the package ``ancf_ref``: a copy in the temporary
    directory, kept (with its numba cache) for the next run on the same reference."""
    src = src.resolve()
    key = hashlib.sha1(str(src).encode()).hexdigest()[:10]
    tmp = Path(tempfile.gettempdir()) / f"ancf_ref_{key}"
    if not (tmp / "ancf_ref").exists():
        shutil.copytree(src / "ancf_petsc", tmp / "ancf_ref",
                        ignore=shutil.ignore_patterns("__pycache__"))
    sys.path.insert(0, str(tmp))
    mods = {m: importlib.import_module(f"ancf_ref.{m}") for m in
            ("elements.continuum", "elements.continuum2d", "elements.viscous",
             "elements.viscous2d", "loads.pressure")}
    return tmp, mods


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def ab(fa, fb, rounds):
    """Best times of fa and fb over `rounds` alternated calls (after one warm-up each)."""
    fa()
    fb()
    ta = tb = np.inf
    for _ in range(rounds):
        ta = min(ta, timed(fa))
        tb = min(tb, timed(fb))
    return ta, tb


def elastic_cases(prob, new, ref, codes):
    """(name, new call, ref call) for force and tangent of each (label, new code, new params,
    ref code, ref params)."""
    e_nv, cnv, G, wdet = prob
    ne, nq, na, d = G.shape
    Q, K = np.empty((ne, na, d)), np.empty((ne, d * na, d * na))
    for label, cn, pn, cr, pr in codes:
        for kind, out, fn in (("force", Q, "internal_forces"), ("tangent", K, "internal_tangents")):
            yield (f"{label}/{kind}",
                   lambda f=getattr(new, fn), c=cn, p=pn, o=out: f(e_nv, cnv, G, wdet, c, p, o),
                   lambda f=getattr(ref, fn), c=cr, p=pr, o=out: f(e_nv, cnv, G, wdet, c, p, o))


def viscous_cases(prob, new, ref, family):
    e_nv, cnv, G, wdet = prob
    ne, nq, na, d = G.shape
    ed = bk.rates(e_nv)
    Q = np.empty((ne, na, d))
    K1, K2 = np.empty((ne, d * na, d * na)), np.empty((ne, d * na, d * na))
    for name, (code, params) in bk.VISCOUS_LAWS.items():
        yield (f"{family}/{name}/force",
               lambda c=code, p=params: new.viscous_forces(e_nv, ed, cnv, G, wdet, c, p, Q),
               lambda c=code, p=params: ref.viscous_forces(e_nv, ed, cnv, G, wdet, c, p, Q))
        yield (f"{family}/{name}/tangent",
               lambda c=code, p=params: new.viscous_tangents(e_nv, ed, cnv, G, wdet, c, p, K1, K2),
               lambda c=code, p=params: ref.viscous_tangents(e_nv, ed, cnv, G, wdet, c, p, K1, K2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", type=Path, required=True, help="reference source tree")
    ap.add_argument("--elements", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args(argv)
    tmp, R = load_reference(args.ref)
    lame3 = np.array(bk.lame(*bk.STEEL))
    hyper = [(name, code, params) for name, (code, params) in bk.HYPERELASTIC_LAWS.items()]
    cases = []
    p3 = bk.beam3d_problem(args.elements, bk.BEAM3D_HEADLINE)
    codes3 = [("beam3d/hooke", laws.HOOKE, lame3, 0, lame3)] + [
        (f"beam3d/{n}", c, p, c, p) for n, c, p in hyper]
    cases += elastic_cases(p3, elastic3d, R["elements.continuum"], codes3)
    cases += viscous_cases(p3, viscous3d, R["elements.viscous"], "beam3d")
    p2 = bk.beam2d_problem(args.elements, bk.BEAM2D_HEADLINE)
    codes2 = [("beam2d/hooke", laws.HOOKE, plane_params(lame3, "stress"), 0, lame3),
              ("beam2d/hooke_plane_strain", laws.HOOKE, plane_params(lame3, "strain"), 1, lame3)]
    codes2 += [(f"beam2d/{n}", c, p, c + 1, p) for n, c, p in hyper]
    cases += elastic_cases(p2, elastic2d, R["elements.continuum2d"], codes2)
    cases += viscous_cases(p2, viscous2d, R["elements.viscous2d"], "beam2d")
    mesh = bk.tire_mesh(args.elements)
    pp = bk.plate_problem(mesh, bk.PLATE_HEADLINE)
    codes_p = [("plate/hooke", laws.HOOKE, lame3, 0, lame3)] + [
        (f"plate/{n}", c, p, c, p) for n, c, p in hyper]
    cases += elastic_cases(pp, elastic3d, R["elements.continuum"], codes_p)
    cases += viscous_cases(pp, viscous3d, R["elements.viscous"], "plate")
    nodes, conn, sizes, t = mesh
    e_nv = bk.perturbed(nodes, 3, 1e-3 * min(sizes.min(), t))
    cnv = bk.plate.node_vector_connectivity(conn)
    S, dSu, dSv, w = pressure.face_data(sizes, t, "inner", bk.PRESSURE_RULE)
    ne, na = cnv.shape
    Qp, Kp = np.empty((ne, na, 3)), np.empty((ne, 3 * na, 3 * na))
    rp = R["loads.pressure"]
    cases += [("plate/pressure/force",
               lambda: pressure.pressure_forces(e_nv, cnv, S, dSu, dSv, w, 2e5, 1.0, Qp),
               lambda: rp.pressure_forces(e_nv, cnv, S, dSu, dSv, w, 2e5, 1.0, Qp)),
              ("plate/pressure/tangent",
               lambda: pressure.pressure_tangents(e_nv, cnv, S, dSu, dSv, w, 2e5, 1.0, Kp),
               lambda: rp.pressure_tangents(e_nv, cnv, S, dSu, dSv, w, 2e5, 1.0, Kp))]
    out = {}
    print(f"{'case':42s} {'A µs/el':>10s} {'B µs/el':>10s} {'A/B':>7s}")
    for name, fa, fb in cases:
        ta, tb = ab(fa, fb, args.rounds)
        n = args.elements if not name.startswith("plate") else len(pp[1])
        out[name] = {"a_us": 1e6 * ta / n, "b_us": 1e6 * tb / n, "ratio": ta / tb}
        print(f"{name:42s} {out[name]['a_us']:10.3f} {out[name]['b_us']:10.3f} "
              f"{out[name]['ratio']:7.3f}", flush=True)
    out["geomean"] = statistics.geometric_mean(v["ratio"] for v in out.values())
    print(f"geometric mean of A/B over {len(cases)} cases: {out['geomean']:.3f} "
          f"(reference copy: {tmp})")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
