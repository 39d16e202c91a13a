"""The ``ancf-petsc`` command (DESIGN §6).

    ancf-petsc run SCENE.toml [--out FILE.h5] [--set key.path=value ...] [--restart CKPT.h5]
                              [PETSc options]
    mpirun -n N ancf-petsc run SCENE.toml ...
    ancf-petsc modes SCENE.toml [--modes N] [--at reference|static] [--out FILE.h5] [--set ...]
    ancf-petsc sweep SCENE.toml --vary KEY=V1,V2 [--vary ...] [--jobs N] [--ranks R]
                     [--index I] --out DIR      (a grid of runs, :mod:`.sweep`)

Arguments that start with a single dash and are not ours (``-log_view``,
``-ancf_snes_monitor``, ...) go to PETSc's options database; the integrators use the options
prefix ``ancf_``. Exit status: 0 success; 1 failed run; 2 bad input (the scene, its size, the
command line or the output path: nothing was computed and no result file was touched);
128 + N stopped by signal N (130 SIGINT, 143 SIGTERM). A failed or stopped run keeps its
partial result ``<out stem>.partial.h5`` (``complete = false``, ``reason``; :mod:`.io.stream`).
A run stopped by a signal, and one with ``[output] checkpoint_every``, leaves a checkpoint
``<out stem>.checkpoint.h5``; ``--restart`` continues from it (:mod:`.io.checkpoint`).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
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
    r.add_argument("--restart", metavar="CHECKPOINT.h5",
                   help="continue the run from this checkpoint (same scene; integrator.t_end "
                        "and [output] may differ); the result holds the whole history")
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
    from .sweep import add_parser
    add_parser(sub)
    return p


def _world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def _rank() -> int:
    return _world().rank


def _fail(msg: str, status: int) -> int:
    if _rank() == 0:
        print(f"ancf-petsc: error: {msg}", file=sys.stderr)
    return status


def _prepare(args, petsc_args, default_out, side_files=lambda out, scene: (), modal=False):
    """Validate the scene; start PETSc; check the scene's size (memory, index range) and the
    output path before any work.

    Returns (scene, out) or an exit status."""
    from .scene import SceneError, load_scene
    from .scene.estimate import check_memory

    try:
        scene = load_scene(args.scene, args.overrides)
    except FileNotFoundError:
        return _fail(f"scene file {args.scene!r} not found", 2)
    except SceneError as exc:
        return _fail(str(exc), 2)
    import petsc4py
    petsc4py.init([sys.argv[0]] + petsc_args)
    from petsc4py import PETSc

    problem = check_memory(scene, _world(), index_bits=8 * np.dtype(PETSc.IntType).itemsize,
                           modal=modal)
    if problem:
        return _fail(problem, 2)
    if scene.data["parallel"]["partition"] == "graph" and _world().size > 1:
        from .assembly.mesh_partition import partitioner_problem
        problem = partitioner_problem()
        if problem:
            return _fail(f"scene error at 'parallel.partition': {problem}", 2)
    out = args.out or default_out(scene)
    problem = _world().bcast(_check_out(out, side_files(out, scene), scene)
                             if _rank() == 0 else None)
    if problem:
        return _fail(f"cannot write results to {out!r}: {problem}", 2)
    return scene, out


def _check_out(out, side_files, scene):
    """Why the result file, its side files or (with fields) its XDMF files cannot be written."""
    from .io.fields import check_xdmf_path, xdmf_path
    from .io.results import check_output_path
    from .io.stream import partial_path

    problem = check_output_path(out, *side_files)
    if problem is None and scene.data["output"].get("fields"):
        for p in (xdmf_path(out), xdmf_path(partial_path(out))):
            problem = problem or check_xdmf_path(p)
    return problem


def run(args, petsc_args) -> int:
    """``ancf-petsc run``: results streamed to the partial file, moved onto ``--out`` when the
    run completes (:mod:`.io.stream`); a failed or interrupted run keeps its partial file."""
    from .io.checkpoint import checkpoint_path
    from .io.stream import partial_path

    prepared = _prepare(args, petsc_args, lambda s: s.data["output"]["file"],
                        lambda out, s: (partial_path(out), checkpoint_path(out, s.data["output"])))
    if isinstance(prepared, int):
        return prepared
    scene, out = prepared
    if scene.data["output"].get("fields") and all(
            b["element"] == "rigid" for b in scene.data["bodies"].values()):
        return _fail("scene error at 'output.fields': the scene has no ANCF body (fields are "
                     "the nodal positions and element measures of ANCF meshes)", 2)
    settings = scene.data["integrator"]
    if (settings["method"] == "ts_alpha" and settings.get("tol") is not None
            and settings.get("error_norm") == "petsc"
            and (args.restart or scene.data["output"]["checkpoint_every"])):
        what = "--restart" if args.restart else "scene error at 'output.checkpoint_every'"
        return _fail(f"{what}: integrator.error_norm = \"petsc\" cannot be checkpointed "
                     "(PETSc's TSAdapt keeps its error history inside PETSc); use the default "
                     "error_norm = \"positions\"", 2)
    restart = _read_restart(args.restart, scene) if args.restart else None
    if isinstance(restart, int):
        return restart
    if restart is not None:
        restart = _restart_output(restart, scene.data["output"])
        if isinstance(restart, str):
            return _fail(f"--restart: {restart}", 2)
    from petsc4py import PETSc

    from .integrators import make_integrator
    from .scene.builder import build_model

    comm = PETSc.COMM_WORLD
    model = build_model(scene, comm)
    _report_partition(model)
    integ = make_integrator(model, scene.data["integrator"])
    stream = _open_stream(args, out, scene, integ)
    if isinstance(stream, int):
        return stream
    try:
        return _integrate(args, scene, model, integ, stream, out, restart)
    except BaseException as exc:             # a bug: record it in the partial file, then raise
        if stream is not None:
            stream.abandon(f"internal error: {type(exc).__name__}: {exc}")
        raise


def _report_partition(model):
    """One line on rank 0 (standard error) saying what the element partition costs, when
    there is one (more than one rank)."""
    from .assembly.mesh_partition import partition_report

    rep = partition_report(model.dofmap)
    if _rank() == 0 and model.comm.getSize() > 1:
        print(f"ancf-petsc: partition {rep['partition']} ({rep['partitioner']}) over "
              f"{model.comm.getSize()} ranks: edge cut {rep['edge_cut']} of "
              f"{rep['dual_graph_edges']} dual-graph edges, ghost fraction max "
              f"{rep['ghost_fraction_max']:.4g}, total {rep['ghost_fraction_total']:.4g}",
              file=sys.stderr, flush=True)


def _read_restart(path, scene):
    """(state, series, attributes) of the checkpoint ``path`` on every rank, or exit status 2
    (missing, damaged, another scene, nothing left to integrate)."""
    from .io.checkpoint import CheckpointError, read_checkpoint

    got, problem = None, None
    if _rank() == 0:
        try:
            got = read_checkpoint(path, scene)
        except CheckpointError as exc:
            problem = f"--restart: {exc}"
    problem = _world().bcast(problem)
    if problem:
        return _fail(problem, 2)
    return _world().bcast(got)


def _restart_output(restart, output):
    """The checkpoint's (state, series, attributes) with the recorded series this run's output
    keeps (energies, momenta and field times only if it records them), or why the checkpoint
    cannot continue that output (it was written without it: the earlier rows are not in it)."""
    state, series, attrs = restart
    rec = state["recorder"]
    had = {"energy": "energy" in rec, "fields": "fields" in rec,
           "momentum": any(k.startswith("momentum/") for k in series)}
    offs = {"energy": "output.energy = false", "fields": "no output.fields",
            "momentum": "output.momentum = false"}
    for key, off in offs.items():
        if output.get(key) and not had[key]:
            return (f"the checkpoint was written without output.{key} (without {key} "
                    f"history before t = {attrs['t']:.6g} s): restart with {off}, or rerun "
                    "from t = 0")
    keep = {name: rows for name, rows in series.items()
            if not any(name.startswith(f"{key}/") and not output.get(key) for key in offs)}
    for key in ("energy", "fields"):
        if not output.get(key):
            rec.pop(key, None)
    return state, keep, attrs


def _open_stream(args, out, scene, integ):
    """The run's partial file (rank 0; None elsewhere) or exit status 2 on every rank."""
    from .io.stream import ResultStream

    stream, problem = None, None
    if _rank() == 0:
        try:
            stream = ResultStream(out, scene, step_log=lambda: getattr(integ, "step_log", None),
                                  command=args.command_line)
        except OSError as exc:
            problem = f"cannot create the partial result file beside {out!r}: {exc} " \
                      "(is another run writing it?)"
    problem = _world().bcast(problem)
    return _fail(problem, 2) if problem else stream


def _integrate(args, scene, model, integ, stream, out, restart=None) -> int:
    """Run the integrator with the recorder as observer (continuing from ``restart``, a
    checkpoint read by :func:`_read_restart`); close the result file."""
    import time

    from .integrators import IntegrationError
    from .io.checkpoint import Checkpoints, checkpoint_path
    from .io.interrupt import StopRequests, find_interruption
    from .io.progress import Progress
    from .io.recorder import ProbeRecorder

    comm = model.comm
    settings = scene.data["integrator"]
    progress = Progress(settings["t_end"], f"{scene.name} ({settings['method']})", _rank(),
                        enabled=not args.quiet)
    t0 = time.perf_counter()
    stats, reason, status = None, "", 0
    with StopRequests(_world(), on_signal=stream.mark if stream is not None else None) as stop:
        output = scene.data["output"]
        fields = output.get("fields")
        if fields:
            from .io.fields import FieldRecorder
            fields = FieldRecorder(model, fields["every"], stream, stop)
        energy = momentum = None
        if output["energy"]:
            from .energy import EnergyAccount
            energy = EnergyAccount(model)
        if output["momentum"]:
            from .momentum import MomentumAccount
            momentum = MomentumAccount(model)
        rec = ProbeRecorder(model, output["every"], progress, stream, stop, memory=False,
                            fields=fields or None, energy=energy, momentum=momentum)
        t_start = 0.0
        if restart is not None:
            state, series, attrs = restart
            t_start = float(attrs["t"])
            integ.restore_state(state["integrator"])
            rec.restore_state(state["recorder"])
            caveat = integ.restart_caveat()
            if caveat and _rank() == 0:
                print(f"ancf-petsc: note: --restart: {caveat}", file=sys.stderr)
            if stream is not None:
                stream.preload(series)
        rec.checkpoints = ckpt = Checkpoints(checkpoint_path(out, output),
                                             output["checkpoint_every"], integ, rec, stream,
                                             scene, _world(), t_start)
        try:
            stats = integ.run(rec)
        except Exception as exc:
            stopped = find_interruption(exc)
            if stopped is None and not isinstance(exc, IntegrationError):
                raise
            reason, status = (stopped.reason, stopped.status) if stopped else (str(exc), 1)
            if stopped and rec.t_last is not None:
                reason += f" at t = {rec.t_last:.6g} s"
    progress.close()
    rec.finish()
    if stats is not None:
        summary = dict(stats.summary(), complete=True)
    else:
        summary = {"method": settings["method"], "ranks": comm.getSize(), "complete": False,
                   "reason": reason, "wall_time_s": time.perf_counter() - t0,
                   "steps_accepted": rec.steps_accepted, "t_final": rec.t_last}
    from .assembly.mesh_partition import partition_report
    summary.update(scene=scene.name, terms=model.term_names, **partition_report(model.dofmap))
    if restart is not None:
        summary.update(restarted_from=os.path.abspath(args.restart), restart_t=t_start,
                       restart_exact=integ.restart_caveat() is None)
    if ckpt.written:
        summary.update(checkpoint=ckpt.path, checkpoint_t=ckpt.t_last)
    return _close(stream, summary, integ, rec, status)


def _close(stream, summary, integ, rec, status) -> int:
    """Rank 0 closes the result file and reports; every rank returns rank 0's status."""
    if _rank() == 0:
        complete = summary["complete"]
        summary["output"] = stream.out if complete else stream.path
        attrs = {"integrator_parameters": json.dumps(getattr(integ, "parameters", {}))}
        from .io.results import summary_attributes
        attrs.update(summary_attributes(summary))
        try:
            path = stream.close(complete, summary.get("reason", ""), attrs)
            if rec.fields is not None:
                from .io.fields import write_xdmf
                summary["xdmf"] = write_xdmf(path)
        except OSError as exc:
            status = _fail(f"could not finish the result file {stream.path!r}: {exc}", 1)
            complete = False
        else:
            if not complete:
                _fail(summary["reason"], status)
                span = "" if rec.t_last is None else f", t = {rec.t_first:g} ... {rec.t_last:g} s"
                before = ("left unchanged" if os.path.exists(stream.out) else "not written")
                print(f"ancf-petsc: partial results ({rec.recorded} rows{span}) kept in "
                      f"{path} (complete = false); {stream.out} {before}", file=sys.stderr)
                if summary.get("checkpoint"):
                    print(f"ancf-petsc: checkpoint at t = {summary['checkpoint_t']:.6g} s in "
                          f"{summary['checkpoint']}: continue with --restart "
                          f"{summary['checkpoint']}", file=sys.stderr)
        print(json.dumps(summary), flush=True)
    return _world().bcast(status)


def modes(args, petsc_args) -> int:
    if args.modes < 1:
        return _fail(f"--modes must be >= 1 (got {args.modes})", 2)
    prepared = _prepare(args, petsc_args,
                        lambda s: os.path.splitext(s.data["output"]["file"])[0] + "_modes.h5",
                        modal=True)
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
    _report_partition(model)
    x, _ = model.initial_state()
    if args.at == "static":
        from .scene.schema import INTEGRATOR
        common = {f.key for f in INTEGRATOR.fields}
        settings = {k: v for k, v in scene.data["integrator"].items() if k in common}
        settings["method"] = "static"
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
        from .assembly.mesh_partition import partition_report
        summary.update(partition_report(model.dofmap))
        if not args.quiet_table:
            print(f"{'mode':>4} {'f [Hz]':>14} {'zeta':>10} {'cross-section':>14}")
            for k, (f, z, c) in enumerate(zip(res["frequency_hz"], res["damping_ratio"],
                                              res["cross_section_fraction"])):
                print(f"{k + 1:>4} {f:>14.6g} {z:>10.3g} {c:>14.3f}")
        ds = {f"modes/{k}": (np.asarray(res[k]), {}) for k in
              ("omega", "frequency_hz", "damping_ratio", "cross_section_fraction", "shapes")}
        write_hdf5(out, ds, summary, scene, command=args.command_line)
        print(json.dumps(summary), flush=True)
    return 0


def main(argv=None) -> int:
    """Entry point. An unexpected error on any rank aborts all ranks (no silent hang); Ctrl-C
    outside a run (a run stops cleanly, :mod:`.io.interrupt`) exits 130 without a traceback."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("\nancf-petsc: interrupted (SIGINT)", file=sys.stderr)
        return 130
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
    args.command_line = shlex.join(["ancf-petsc"] + argv)
    bad = [a for a in rest if a.startswith("--")]
    if bad or (rest and not rest[0].startswith("-")):
        _parser().error(f"unrecognized arguments: {' '.join(bad or rest[:1])}")
    petsc_args = rest   # single-dash options (and their values) for PETSc
    if args.command == "run":
        return run(args, petsc_args)
    if args.command == "sweep":              # a parent of runs: no PETSc, no MPI here
        from .sweep import run_sweep
        return run_sweep(args, petsc_args)
    return modes(args, petsc_args)


if __name__ == "__main__":
    sys.exit(main())
