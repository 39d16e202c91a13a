"""Batch sweeps: ``ancf-petsc sweep`` runs a grid of scene variants, each point its own process.

    ancf-petsc sweep SCENE --vary KEY=V1,V2,... [--vary ...] [--set KEY=VALUE ...]
                     [--jobs N] [--ranks R] [--index I] [--quiet] --out DIR [PETSc options]

The grid is the product of the ``--vary`` lists, in the order given (the last one varies
fastest); point ``i`` is the scene with the ``--set`` overrides, then its ``--vary`` values.
A value list splits at the commas outside brackets, braces and quotes, so TOML arrays and
inline tables are values (``--vary 'integrator={method="ts_alpha", dt=1e-4},{...}'``).
Every point is validated before anything runs (a bad key or value: exit 2, nothing written).

Point ``i`` is ``ancf-petsc run SCENE --set ... --out DIR/points/p<i>.h5 --quiet`` in its own
process (under ``mpirun -n R`` with ``--ranks R``; the launcher is ``$ANCF_MPIRUN``, default
``mpirun``), ``--jobs N`` of them at a time; its JSON summary line and status go to
``DIR/points/p<i>.json``, its standard output and error to ``DIR/points/p<i>.out`` and ``.log``. A point whose result
is complete (JSON with ``complete`` true, the same varied values, and the result file present)
is skipped, so a rerun resumes an interrupted or partly failed sweep (a changed grid reruns
the points whose values changed). ``--index I`` runs point I only (one task of a
scheduler's job array: ``--index $SLURM_ARRAY_TASK_ID``).

At the end ``DIR/summary.json`` (``{"scene", "vary", "set", "points": [...]}``) and
``DIR/summary.csv`` hold one row per point of the grid: index, the varied values, ``status``
(complete / failed / pending) and the run's summary (lists and tables as JSON). They are
written through a temporary file and renamed, so the job array's tasks may all write them.
The last line of standard output is the sweep's own JSON summary. Exit status: 0 every
selected point complete, 1 some failed, 2 bad input.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass

__all__ = ["split_values", "grid", "Point", "run_sweep", "add_parser"]

SUMMARY_KEYS = ("method", "ranks", "wall_time_s", "cpu_time_s", "steps_accepted",
                "steps_rejected",
                "force_evaluations", "jacobian_evaluations", "newton_iterations",
                "outer_iterations", "factorizations", "t_final", "step_size_min",
                "step_size_max", "complete", "reason", "output")
"""Columns of the run summary in summary.csv (after index, the varied keys and status)."""


def split_values(text: str) -> list[str]:
    """Split a value list at the commas outside [], {} and quotes: 'a,[1,2],{x=1, y=2}' ->
    ['a', '[1,2]', '{x=1, y=2}']. Raises ValueError on unbalanced brackets or quotes."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
            if depth < 0:
                raise ValueError(f"unbalanced brackets in {text!r}")
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    if quote or depth:
        raise ValueError(f"unbalanced brackets or quotes in {text!r}")
    out.append("".join(cur).strip())
    if any(not v for v in out):
        raise ValueError(f"empty value in {text!r}")
    return out


def parse_vary(spec: str) -> tuple[str, list[str]]:
    """'key.path=v1,v2' -> ('key.path', ['v1', 'v2'])."""
    key, sep, values = spec.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--vary {spec!r}: expected KEY=V1,V2,...")
    return key.strip(), split_values(values)


@dataclass(frozen=True)
class Point:
    """One grid point: its index, the varied {key: value} and its files under the sweep dir."""

    index: int
    values: dict
    root: str

    @property
    def name(self) -> str:
        return f"p{self.index:04d}"

    def path(self, ext: str) -> str:
        return os.path.join(self.root, "points", f"{self.name}.{ext}")

    def overrides(self) -> list[str]:
        return [f"{k}={v}" for k, v in self.values.items()]

    def record(self) -> dict | None:
        """The point's stored JSON record, or None."""
        try:
            with open(self.path("json")) as f:
                return json.load(f)
        except (OSError, ValueError):
            return None

    def complete(self) -> bool:
        """A stored complete result of this very point (same values: a changed grid reruns)."""
        rec = self.record()
        return bool(rec and rec.get("status") == "complete" and rec.get("values") == self.values
                    and os.path.exists(self.path("h5")))


def grid(vary: list[tuple[str, list[str]]], root: str) -> list[Point]:
    """The product of the value lists (last fastest) as points."""
    keys = [k for k, _ in vary]
    return [Point(i, dict(zip(keys, combo)), root)
            for i, combo in enumerate(itertools.product(*[v for _, v in vary]))]


def _command(scene: str, sets: list[str], point: Point, ranks: int, petsc: list[str]) -> list:
    cmd = [sys.executable, "-m", "ancf_petsc", "run", scene, "--out", point.path("h5"),
           "--quiet"]
    for s in list(sets) + point.overrides():
        cmd += ["--set", s]
    cmd += list(petsc)
    if ranks > 1:
        cmd = shlex.split(os.environ.get("ANCF_MPIRUN", "mpirun")) + ["-n", str(ranks)] + cmd
    return cmd


_LAUNCHER_VARS = ("PMIX_", "OMPI_COMM_WORLD_", "OMPI_MCA_orte_", "OMPI_MCA_ess", "OMPI_MCA_pmix",
                  "OMPI_FILE_LOCATION", "OMPI_UNIVERSE_SIZE", "OMPI_NUM_APP_CTX",
                  "OMPI_FIRST_RANKS", "OMPI_APP_CTX_NUM_PROCS", "OMPI_COMMAND",
                  "OMPI_MCA_initial_wdir", "OMPI_MCA_shmem_RUNTIME_QUERY_hint",
                  "OMPI_MCA_mpi_oversubscribe")


def child_environment() -> dict:
    """This process's environment without the variables an MPI launcher sets for its job (a
    sweep started under mpirun or srun must not make its points join that job)."""
    return {k: v for k, v in os.environ.items() if not k.startswith(_LAUNCHER_VARS)}


def _finish(point: Point, proc, started: float) -> dict:
    """Store the point's record from its finished process."""
    try:
        with open(point.path("out")) as f:
            out = f.read()
    except OSError:
        out = ""
    lines = [ln for ln in out.splitlines() if ln.strip().startswith("{")]
    summary = {}
    if lines:
        try:
            summary = json.loads(lines[-1])
        except ValueError:
            summary = {}
    ok = proc.returncode == 0 and summary.get("complete") is True
    rec = {"index": point.index, "values": point.values,
           "status": "complete" if ok else "failed", "exit_status": proc.returncode,
           "elapsed_s": time.monotonic() - started, "summary": summary}
    if not ok and "reason" not in summary:
        rec["reason"] = _tail(point.path("log"))
    _write_atomic(point.path("json"), json.dumps(rec, indent=1))
    return rec


def _tail(path: str, lines: int = 5) -> str:
    try:
        with open(path) as f:
            return " | ".join(f.read().strip().splitlines()[-lines:])
    except OSError:
        return ""


def _write_atomic(path: str, text: str):
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _run_points(todo: list[Point], scene, sets, ranks, petsc, jobs, progress) -> list[dict]:
    """Run ``todo`` with at most ``jobs`` processes at a time."""
    running, done = [], []
    queue = list(todo)
    while queue or running:
        while queue and len(running) < jobs:
            p = queue.pop(0)
            log, out = open(p.path("log"), "w"), open(p.path("out"), "w")
            proc = subprocess.Popen(_command(scene, sets, p, ranks, petsc), stdout=out,
                                    stderr=log, env=child_environment())
            log = (log, out)
            running.append((p, proc, log, time.monotonic()))
        for item in list(running):
            p, proc, log, t0 = item
            if proc.poll() is None:
                continue
            running.remove(item)
            for f in log:
                f.close()
            rec = _finish(p, proc, t0)
            done.append(rec)
            progress(f"{p.name} {rec['status']} ({rec['elapsed_s']:.1f} s) "
                     + " ".join(f"{k}={v}" for k, v in p.values.items()))
        if running:
            time.sleep(0.05)
    return done


def write_summary(root: str, scene: str, vary, sets, points: list[Point]) -> list[dict]:
    """DIR/summary.json and DIR/summary.csv, one row per grid point; returns the rows."""
    rows = []
    for p in points:
        rec = p.record() or {}
        if rec.get("values") != p.values:          # a record of another grid's point
            rec = {}
        status = rec.get("status", "pending")
        if status == "complete" and not p.complete():
            status = "pending"
        rows.append({"index": p.index, "values": p.values, "status": status,
                     "result": p.path("h5") if status == "complete" else None,
                     "summary": rec.get("summary", {}),
                     **({"reason": rec["reason"]} if "reason" in rec else {})})
    doc = {"scene": scene, "vary": [[k, v] for k, v in vary], "set": list(sets), "points": rows}
    _write_atomic(os.path.join(root, "summary.json"), json.dumps(doc, indent=1))
    keys = [k for k, _ in vary]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["index"] + keys + ["status"] + list(SUMMARY_KEYS))
    for r in rows:
        s = r["summary"]
        cells = [s.get(k, r.get(k) if k == "reason" else "") for k in SUMMARY_KEYS]
        cells = [json.dumps(c) if isinstance(c, (list, dict)) else c for c in cells]
        w.writerow([r["index"]] + [r["values"][k] for k in keys] + [r["status"]] + cells)
    _write_atomic(os.path.join(root, "summary.csv"), buf.getvalue())
    return rows


def add_parser(sub):
    """The ``sweep`` subcommand of ``ancf-petsc``."""
    s = sub.add_parser("sweep", help="run a grid of scene variants (each point its own process)")
    s.add_argument("scene", help="scene file (TOML)")
    s.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a scene key and its values (repeatable: the grid is the product)")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene value for every point (repeatable)")
    s.add_argument("--jobs", type=int, default=1, help="points run at the same time (default 1)")
    s.add_argument("--ranks", type=int, default=1, help="MPI ranks per point (mpirun -n R)")
    s.add_argument("--index", type=int, default=None,
                   help="run grid point I only (0-based; for a scheduler's job array)")
    s.add_argument("--out", required=True, help="sweep directory (points/, summary.csv, .json)")
    s.add_argument("--quiet", action="store_true", help="no per-point progress lines")
    return s


def run_sweep(args, petsc_args) -> int:
    """``ancf-petsc sweep``: validate every point, run the missing ones, write the summary."""
    def fail(msg):
        print(f"ancf-petsc sweep: error: {msg}", file=sys.stderr)
        return 2

    try:
        vary = [parse_vary(v) for v in args.vary]
    except ValueError as exc:
        return fail(str(exc))
    if not vary:
        return fail("give at least one --vary KEY=V1,V2,...")
    if len({k for k, _ in vary}) != len(vary):
        return fail("a key is given to --vary twice")
    if args.jobs < 1 or args.ranks < 1:
        return fail("--jobs and --ranks must be >= 1")
    if not os.path.isfile(args.scene):
        return fail(f"scene file {args.scene!r} not found")
    root = os.path.abspath(args.out)
    if os.path.exists(root) and not os.path.isdir(root):
        return fail(f"--out {args.out!r} exists and is not a directory")
    points = grid(vary, root)
    if args.index is not None and not 0 <= args.index < len(points):
        return fail(f"--index {args.index} outside the grid of {len(points)} points")
    from .scene import SceneError, load_scene
    for p in points:                              # every point valid before any run
        try:
            load_scene(args.scene, list(args.overrides) + p.overrides())
        except SceneError as exc:
            return fail(f"point {p.index} ({', '.join(p.overrides())}): {exc}")
    os.makedirs(os.path.join(root, "points"), exist_ok=True)
    selected = points if args.index is None else [points[args.index]]
    todo = [p for p in selected if not p.complete()]
    skipped = len(selected) - len(todo)
    say = (lambda msg: None) if args.quiet else (lambda msg: print(f"sweep: {msg}",
                                                                  file=sys.stderr, flush=True))
    say(f"{len(points)} points, {len(selected)} selected, {skipped} complete (skipped), "
        f"{len(todo)} to run, {args.jobs} at a time")
    t0 = time.monotonic()
    done = _run_points(todo, os.path.abspath(args.scene), args.overrides, args.ranks,
                       petsc_args, args.jobs, say)
    rows = write_summary(root, args.scene, vary, args.overrides, points)
    failed = [r["index"] for r in done if r["status"] != "complete"]
    print(json.dumps({"sweep": root, "points": len(points), "selected": len(selected),
                      "ran": len(done), "skipped": skipped, "failed": failed,
                      "complete": sum(r["status"] == "complete" for r in rows),
                      "wall_time_s": time.monotonic() - t0,
                      "summary": os.path.join(root, "summary.json")}), flush=True)
    return 1 if failed else 0
