"""kill -9 against the partial result file (ancf_petsc.io.stream), many times.

    python scripts/kill_stress.py [--kills 100] [--flush-rows 20]

Each trial starts a writer process that appends rows (time k, a probe k·[1, 2, 3]) to a
:class:`~ancf_petsc.io.stream.ResultStream` as fast as it can, flushing every ``flush-rows``
rows (so that it is inside a flush much of the time: the worst case), waits until a byte copy
of the file shows a random number of rows, then kills the writer with SIGKILL at a random
moment and opens the file with plain ``h5py.File``. Counted: files that open; files whose
rows up to the last seen flush are intact; files with NaN rows (the fill value) after them
(a kill inside a flush); files with wrong values anywhere. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def write_forever(path: str, flush_rows: int):
    """The writer: rows k = 0, 1, 2, ... until killed."""
    import numpy as np

    from ancf_petsc.io.stream import ResultStream
    from ancf_petsc.scene import load_scene

    s = ResultStream(path, load_scene(ROOT / "examples" / "cantilever_static.toml"),
                     flush_rows=flush_rows, flush_seconds=1e9)
    s.add_series("time")
    s.add_series("probes/tip", 3)
    k = 0
    while True:
        s.append({"time": float(k), "probes/tip": k * np.array([1.0, 2.0, 3.0])})
        k += 1


def rows_on_disk(path: str) -> int | None:
    """Rows of /time in a byte copy of the file (None while it cannot be read)."""
    import h5py

    copy = path + ".peek"
    try:
        shutil.copyfile(path, copy)
        with h5py.File(copy, "r") as f:
            return len(f["time"])
    except (OSError, KeyError):
        return None
    finally:
        if os.path.exists(copy):
            os.remove(copy)


def check(path: str, seen: int) -> str:
    """Classify the killed file: unreadable, damaged, nan_tail or intact."""
    import h5py
    import numpy as np

    try:
        with h5py.File(path, "r") as f:
            t, p = f["time"][:], f["probes/tip"][:]
            complete = bool(f.attrs["complete"])
    except (OSError, KeyError):
        return "unreadable"
    n = min(len(t), len(p))
    if complete or n < seen:
        return "damaged"
    k = np.arange(max(len(t), len(p)), dtype=float)
    t_ok = (t == k[: len(t)]) | np.isnan(t)
    p_ok = (p == k[: len(p), None] * [1.0, 2.0, 3.0]) | np.isnan(p)
    if not (t_ok.all() and p_ok.all()) or np.isnan(t[:seen]).any() or np.isnan(p[:seen]).any():
        return "damaged"
    return "nan_tail" if np.isnan(t).any() or np.isnan(p).any() or len(t) != len(p) else "intact"


def trial(tmp: pathlib.Path, flush_rows: int, rng: random.Random) -> tuple[str, int]:
    path = str(tmp / "r.h5")
    for f in tmp.glob("r*"):
        f.unlink()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env = {k: v for k, v in env.items() if not k.startswith(("OMPI_COMM_WORLD", "PMIX_"))}
    proc = subprocess.Popen([sys.executable, __file__, "--write", path, "--flush-rows",
                             str(flush_rows)], env=env)
    partial = str(tmp / "r.partial.h5")
    target, seen, t0 = rng.randint(1, 20 * flush_rows), 0, time.monotonic()
    try:
        while seen < target:
            if proc.poll() is not None:
                raise RuntimeError(f"the writer exited with status {proc.returncode}")
            if time.monotonic() - t0 > 120:
                raise RuntimeError("the writer made no progress in 120 s")
            seen = max(seen, (os.path.exists(partial) and rows_on_disk(partial)) or 0)
        time.sleep(rng.uniform(0.0, 0.05))
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    return check(partial, seen), seen


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=100)
    ap.add_argument("--flush-rows", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dir", default=None, help="working directory (default: a temporary one)")
    ap.add_argument("--write", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.write:
        write_forever(args.write, args.flush_rows)
        return 0
    import tempfile

    rng = random.Random(args.seed)
    counts = {"intact": 0, "nan_tail": 0, "damaged": 0, "unreadable": 0}
    with tempfile.TemporaryDirectory(dir=args.dir) as d:
        for _ in range(args.kills):
            outcome, seen = trial(pathlib.Path(d), args.flush_rows, rng)
            counts[outcome] += 1
            print(f"{outcome} (killed after {seen} rows were on disk)", file=sys.stderr)
    print(json.dumps({"kills": args.kills, "flush_rows": args.flush_rows, **counts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
