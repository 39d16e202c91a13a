"""Runs of ``ancf-petsc`` for the reproduction: one subprocess per run, its one-line JSON
summary kept in ``<out>/runs.json`` (every run, with its command), failures kept as rows with
their message instead of stopping the reproduction."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

def cli() -> list[str]:
    exe = pathlib.Path(sys.executable).with_name("ancf-petsc")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "ancf_petsc"]


def last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def summary_line(text: str) -> dict:
    """The run's one-line JSON summary: the last line that is a JSON object (PETSc may print
    "Option left: ..." for an unused option after it)."""
    for ln in reversed(text.strip().splitlines()):
        if ln.startswith("{"):
            return json.loads(ln)
    raise ValueError("no JSON summary in the output")


def integrator(method: str, t_end: float, dt: float, **keys) -> str:
    """``--set integrator={...}`` value: the whole integrator table."""
    items = {k: v for k, v in {"method": method, "t_end": t_end, "dt": dt, **keys}.items()
             if v is not None}                      # no dt: the method estimates its first step
    return "{" + ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}"
                           for k, v in items.items()) + "}"


class Runner:
    """Executes and records the runs of one reproduction in ``out_dir``."""

    def __init__(self, out_dir: pathlib.Path, timeout: float | None = None, log=print,
                 keep: bool = False):
        self.out = pathlib.Path(out_dir)
        (self.out / "runs").mkdir(parents=True, exist_ok=True)
        self.timeout, self.log = timeout, log
        self.rows: list[dict] = []      # this invocation's runs
        self.kept: list[dict] = []      # with keep: earlier runs into the same directory
        if keep and (self.out / "runs.json").exists():
            self.kept = json.loads((self.out / "runs.json").read_text())

    def run(self, rid: str, scene: str, sets=(), petsc=()) -> dict:
        """``ancf-petsc run examples/<scene>.toml --out runs/<rid>.h5 --set ...``; returns
        the row (summary keys, ``output``, ``error`` or None, ``process_s``, ``command``)."""
        out = self.out / "runs" / f"{rid}.h5"
        args = list(petsc)
        cmd = cli() + ["run", str(EXAMPLES / f"{scene}.toml"), "--out", str(out), "--quiet"]
        for s in sets:
            cmd += ["--set", s]
        cmd += args
        row = self._execute(rid, cmd, out)
        row.update(scene=scene, sets=list(sets))
        return row

    def modes(self, rid: str, scene: str, sets=(), n: int = 100000) -> dict:
        """``ancf-petsc modes``: the row has ``frequency_hz`` (ascending) and ``omega_max``."""
        out = self.out / "runs" / f"{rid}_modes.h5"
        cmd = cli() + ["modes", str(EXAMPLES / f"{scene}.toml"), "--modes", str(n),
                       "--no-table", "--out", str(out)]
        for s in sets:
            cmd += ["--set", s]
        row = self._execute(rid + "_modes", cmd, out)
        if row["error"] is None:
            f = sorted(row["frequency_hz"])
            row["omega_max"] = 2 * math.pi * f[-1]
        return row

    def _execute(self, rid, cmd, out) -> dict:
        self.log(f"  {rid} ...")
        t0 = time.perf_counter()
        row = {"id": rid, "output": str(out), "command": " ".join(cmd), "error": None}
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=self.timeout,
                                 cwd=ROOT)
        except subprocess.TimeoutExpired:
            res = None
            row["error"] = f"timeout after {self.timeout:g} s"
        row["process_s"] = time.perf_counter() - t0
        if res is not None and res.returncode != 0:
            row["error"] = last_line(res.stderr) or f"exit status {res.returncode}"
        elif res is not None:
            try:
                row.update(summary_line(res.stdout))
            except ValueError as exc:
                row["error"] = f"{exc}: {last_line(res.stdout)}"
        if row["error"]:
            self.log(f"  {rid}: FAILED: {row['error']}")
        self.rows.append(row)
        self.kept = [r for r in self.kept if r["id"] != rid]
        (self.out / "runs.json").write_text(json.dumps(self.kept + self.rows, indent=1))
        return row
