"""The ``ancf-petsc`` command (DESIGN §6).

    ancf-petsc run SCENE.toml [--out FILE.h5] [--set key.path=value ...] [PETSc options]
    mpirun -n N ancf-petsc run SCENE.toml ...
    ancf-petsc modes SCENE.toml [--modes N] [--at reference|static] [--out FILE.h5] [--set ...]

Arguments that start with a single dash and are not ours (``-log_view``,
``-ancf_snes_monitor``, ...) go to PETSc's options database; the integrators use the options
prefix ``ancf_``. Exit status: 0 success, 1 failed run, 2 bad input (nothing was computed and
no result file was touched).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ancf-petsc", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene file")
    r.add_argument("scene", help="scene file (TOML), see docs/scene.md")
    r.add_argument("--out", help="result file (HDF5); default: the scene's output.file")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene value, e.g. --set integrator.dt=1e-4 (repeatable)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    m = sub.add_parser("modes", help="natural frequencies, mode shapes and modal damping")
    m.add_argument("scene", help="scene file (TOML)")
    m.add_argument("--modes", type=int, default=12, help="number of lowest modes (default 12)")
    m.add_argument("--at", choices=("reference", "static"), default="reference",
                   help="linearize at the reference configuration or at the static "
                        "equilibrium under the scene's loads at t_end")
    m.add_argument("--out", help="result file (HDF5); default: <output.file stem>_modes.h5")
    m.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    m.add_argument("--no-table", dest="quiet_table", action="store_true",
                   help="print only the JSON summary")
    return p


def _rank() -> int:
    from mpi4py import MPI
    return MPI.COMM_WORLD.rank


def _fail(msg: str, status: int) -> int:
    if _rank() == 0:
        print(f"ancf-petsc: error: {msg}", file=sys.stderr)
    return status


def _prepare(args, petsc_args, default_out):
    """Validate the scene and the output path before any work; then start PETSc.

    Returns (scene, out) or an exit status."""
    from .io.results import check_output_path
    from .scene import SceneError, load_scene

    try:
        scene = load_scene(args.scene, args.overrides)
    except FileNotFoundError:
        return _fail(f"scene file {args.scene!r} not found", 2)
    except SceneError as exc:
        return _fail(str(exc), 2)
    out = args.out or default_out(scene)
    problem = check_output_path(out)
    if problem:
        return _fail(f"cannot write results to {out!r}: {problem}", 2)
    import petsc4py
    petsc4py.init([sys.argv[0]] + petsc_args)
    return scene, out


def run(args, petsc_args) -> int:
    prepared = _prepare(args, petsc_args, lambda s: s.data["output"]["file"])
    if isinstance(prepared, int):
        return prepared
    scene, out = prepared
    from petsc4py import PETSc

    from .integrators import IntegrationError, make_integrator
    from .io.progress import Progress
    from .io.results import ProbeRecorder, write_results
    from .scene.builder import build_model

    comm = PETSc.COMM_WORLD
    model = build_model(scene, comm)
    settings = scene.data["integrator"]
    integ = make_integrator(model, settings)
    progress = Progress(settings["t_end"], f"{scene.name} ({settings['method']})", comm.getRank(),
                        enabled=not args.quiet)
    rec = ProbeRecorder(model, scene.data["output"]["every"], progress)
    try:
        stats = integ.run(rec)
    except IntegrationError as exc:
        progress.close()
        return _fail(str(exc), 1)
    progress.close()
    rec.finish()
    summary = stats.summary()
    summary.update(scene=scene.name, output=out, terms=model.term_names)
    if comm.getRank() == 0:
        t, probes = rec.arrays()
        meta = {p.name: {"columns": list(p.columns), "quantity": p.quantity, "node": p.node,
                         "unit": p.unit}
                for p in model.probes}
        write_results(out, t, probes, meta, summary, scene,
                      {"integrator_parameters": json.dumps(getattr(integ, "parameters", {}))},
                      getattr(integ, "step_log", None))
        print(json.dumps(summary), flush=True)
    return 0


def modes(args, petsc_args) -> int:
    import os

    if args.modes < 1:
        return _fail(f"--modes must be >= 1 (got {args.modes})", 2)
    prepared = _prepare(args, petsc_args,
                        lambda s: os.path.splitext(s.data["output"]["file"])[0] + "_modes.h5")
    if isinstance(prepared, int):
        return prepared
    scene, out = prepared
    import time

    from petsc4py import PETSc

    from .integrators import IntegrationError, make_integrator
    from .io.results import write_hdf5
    from .modal import NoModes, modal_analysis
    from .scene.builder import build_model

    t0 = time.perf_counter()
    comm = PETSc.COMM_WORLD
    model = build_model(scene, comm)
    x, _ = model.initial_state()
    if args.at == "static":
        settings = dict(scene.data["integrator"], method="static")
        settings.pop("rho_infinity", None)
        keep = {}
        try:
            make_integrator(model, settings).run(lambda t, X, V=None: keep.update(x=X.copy()))
        except IntegrationError as exc:
            return _fail(str(exc), 1)
        x = keep["x"]
    try:
        res = modal_analysis(model, x, args.modes)
    except NoModes as exc:
        return _fail(f"modes: {exc}", 2)
    if comm.getRank() == 0:
        summary = {"scene": scene.name, "at": args.at, "ranks": comm.getSize(),
                   "n_coordinates": res["n_coordinates"], "output": out,
                   "frequency_hz": [float(f) for f in res["frequency_hz"]],
                   "damping_ratio": [float(z) for z in res["damping_ratio"]],
                   "cross_section_fraction": [float(c) for c in res["cross_section_fraction"]],
                   "wall_time_s": time.perf_counter() - t0}
        if not args.quiet_table:
            print(f"{'mode':>4} {'f [Hz]':>14} {'zeta':>10} {'cross-section':>14}")
            for k, (f, z, c) in enumerate(zip(res["frequency_hz"], res["damping_ratio"],
                                              res["cross_section_fraction"])):
                print(f"{k + 1:>4} {f:>14.6g} {z:>10.3g} {c:>14.3f}")
        ds = {f"modes/{k}": (np.asarray(res[k]), {}) for k in
              ("omega", "frequency_hz", "damping_ratio", "cross_section_fraction", "shapes")}
        write_hdf5(out, ds, summary, scene)
        print(json.dumps(summary), flush=True)
    return 0


def main(argv=None) -> int:
    """Entry point. An unexpected error on any rank aborts all ranks (no silent hang)."""
    try:
        return _main(argv)
    except Exception:
        from mpi4py import MPI
        if MPI.COMM_WORLD.size > 1:
            import traceback
            traceback.print_exc()
            sys.stderr.flush()
            MPI.COMM_WORLD.Abort(1)
        raise


def _main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args, rest = _parser().parse_known_args(argv)
    bad = [a for a in rest if a.startswith("--")]
    if bad or (rest and not rest[0].startswith("-")):
        _parser().error(f"unrecognized arguments: {' '.join(bad or rest[:1])}")
    petsc_args = rest   # single-dash options (and their values) for PETSc
    if args.command == "run":
        return run(args, petsc_args)
    return modes(args, petsc_args)


if __name__ == "__main__":
    sys.exit(main())
