"""kill -9 mid-run leaves a readable partial file: the stream alone (scripts/kill_stress.py,
killed at random moments, mostly inside flushes) and a real ``ancf-petsc run`` killed with
SIGKILL after its first flushes. Subprocesses: run in the serial suite only."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from petsc4py import PETSc  # noqa: F401  (PETSc starts collectively: on every rank, here)

from ancf_petsc.io.results import write_hdf5
from ancf_petsc.io.stream import FLUSH_ROWS, KILLED, partial_path
from ancf_petsc.scene import load_scene
from conftest import ROOT, example, world

pytestmark = pytest.mark.skipif(world().size > 1, reason="spawns its own processes")


def env():
    return {k: v for k, v in dict(os.environ, PYTHONPATH=str(ROOT)).items()
            if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}


def rows_on_disk(path):
    """Rows of /time in a byte copy of the file (what a kill now would leave), or 0."""
    copy = f"{path}.peek"
    try:
        shutil.copyfile(path, copy)
        with h5py.File(copy, "r") as f:
            return len(f["time"])
    except (OSError, KeyError):
        return 0
    finally:
        if os.path.exists(copy):
            os.remove(copy)


def test_stream_survives_kill_9_at_random_moments(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "kill_stress.py"), "--kills",
                          "4", "--dir", str(tmp_path)], env=env(), capture_output=True,
                         text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts["unreadable"] == 0 and counts["damaged"] == 0
    assert counts["intact"] + counts["nan_tail"] == 4


def test_run_killed_after_its_first_flushes_leaves_a_readable_partial_file(tmp_path):
    out = tmp_path / "dyn.h5"
    write_hdf5(str(out), {"time": (np.array([1.0]), {})}, {"method": "earlier"},
               load_scene(example("cantilever_dynamic.toml")))
    before = out.read_bytes()
    partial = partial_path(str(out))
    proc = subprocess.Popen([sys.executable, "-m", "ancf_petsc", "run",
                             str(example("cantilever_dynamic.toml")), "--out", str(out),
                             "--quiet", "--set", "integrator.t_end=100"], env=env(), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen, t0 = 0, time.monotonic()
    try:                     # the first flush holds t = 0; wait for the next ones
        while seen <= FLUSH_ROWS:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() - t0 < 200, f"only {seen} rows on disk after 200 s"
            time.sleep(0.2)
            seen = rows_on_disk(partial) if os.path.exists(partial) else 0
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with h5py.File(partial, "r") as f:                       # plain open: no SWMR, no h5clear
        t, tip = f["time"][:], f["probes/tip"][:]
        attrs = dict(f.attrs)
    assert len(t) >= seen > FLUSH_ROWS and len(tip) == len(t)
    assert np.isfinite(t[:seen]).all() and np.isfinite(tip[:seen]).all()
    assert t[0] == 0.0 and np.all(np.diff(t[:seen]) > 0)
    assert attrs["complete"] == False and attrs["reason"] == KILLED     # noqa: E712
    assert "scene_text" in attrs and "method" not in attrs             # no summary: killed
    assert out.read_bytes() == before
