"""Worker runs of the study scripts (scaling_study.py, partition_study.py): the script itself
under ``mpirun -n R`` in worker mode, its last line of standard output as JSON."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def run_worker(script: str, ranks: int, worker_args: list[str], timeout: float,
               what: str) -> dict | None:
    """``mpirun -n ranks python script --worker *worker_args`` from the repository root (root
    allowed, oversubscription allowed, the checkout first on PYTHONPATH); the JSON of its last
    line, or None after printing the tail of its standard error, naming ``what`` failed."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    cmd = ["mpirun", "-n", str(ranks), sys.executable, script, "--worker", *worker_args]
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=timeout)
    if res.returncode != 0:
        print(f"  {what} FAILED:\n{res.stderr[-2000:]}", file=sys.stderr)
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])
