"""The memory estimate (ancf_petsc/scene/estimate.py) against the measured peak memory of runs.

    python scripts/calibrate_estimate.py [--quick] [--cases NAME ...]

Each case writes a scene (a clamped beam3d/beam2d with a tip load, a clamped rectangular
plate, or a cylinder or tire clamped at a node, loaded at the last node; "pinned": also a pin
joint at a middle node, so that the constrained integrator path is measured), runs it with
``ancf-petsc run`` under ``/usr/bin/time -v`` (``mpirun -n R`` for R ranks, the largest
rank counted) and prints the estimate per rank, the measured maximum resident set size and
their ratio. The last line is JSON: {case: {"ranks", "estimate_mib", "measured_mib",
"ratio"}}. The default set takes about half an hour on a 2-core machine and up to 10 GB.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]

INTEGRATORS = {"static": 'method = "static"\nt_end = 1.0\ndt = 1.0',
               "ts_alpha": 'method = "ts_alpha"\nt_end = 2e-6\ndt = 1e-6'}

CASES = {   # name: (ranks, kind, divisions or elements, method, options)
    "beam3d 1e3": (1, "beam3d", 1000, "static", {}),
    "beam3d 5e3": (1, "beam3d", 5000, "static", {}),
    "beam3d 2e4": (1, "beam3d", 20000, "static", {}),
    "beam3d 2e4 ts_alpha": (1, "beam3d", 20000, "ts_alpha", {}),
    "beam3d 2e4 5x3x1": (1, "beam3d", 20000, "ts_alpha", {"quadrature": "[5, 3, 1]"}),
    "beam3d 2e4 damped": (1, "beam3d", 20000, "ts_alpha", {"damping": True}),
    "beam2d 2e4": (1, "beam2d", 20000, "static", {}),
    "plate 32x32": (1, "rectangle", (32, 32), "static", {}),
    "plate 64x64": (1, "rectangle", (64, 64), "static", {}),
    "plate 100x100": (1, "rectangle", (100, 100), "static", {}),
    "plate 150x150": (1, "rectangle", (150, 150), "static", {}),
    "plate 100x100 ts_alpha": (1, "rectangle", (100, 100), "ts_alpha", {}),
    "tire 250x4": (1, "tire", (250, 4), "static", {}),
    "tire 1000x10": (1, "tire", (1000, 10), "static", {}),
    "tire 1000x10 ts_alpha": (1, "tire", (1000, 10), "ts_alpha", {}),
    "tire 100x100": (1, "tire", (100, 100), "static", {}),
    "tire 2000x20": (1, "tire", (2000, 20), "static", {}),
    "cylinder 400x25": (1, "cylinder", (400, 25), "static", {}),
    "beam3d 2e4 pinned": (1, "beam3d", 20000, "static", {"pin": 10000}),
    "tire 1000x10 pinned": (1, "tire", (1000, 10), "static", {"pin": 5000}),
    "beam3d 2e4, 2 ranks": (2, "beam3d", 20000, "static", {}),
    "plate 100x100, 2 ranks": (2, "rectangle", (100, 100), "static", {}),
    "tire 1000x10, 2 ranks": (2, "tire", (1000, 10), "static", {}),
}
QUICK = ("beam3d 1e3", "plate 32x32", "tire 250x4")

MESHES = {
    "rectangle": 'mesh = "rectangle"\nsize = [1.0, 1.0]',
    "cylinder": 'mesh = "cylinder"\nradius = 0.5\nlength = 1.0',
    "tire": ('mesh = "tire"\nsection_width = 0.3\nouter_diameter = 1.0\n'
             'rim_diameter = 0.6'),
}


def scene_text(kind, size, method, options) -> str:
    damping = 'damping = "navier_stokes"\nviscosity = 1e3\n' if options.get("damping") else ""
    pin = (f'[[constraints]]\ntype = "pin"\nbody = "b"\nnode = {options["pin"]}\n'
           if "pin" in options else "")     # a joint: the constrained (augmented) path
    quad = f"quadrature = {options['quadrature']}\n" if "quadrature" in options else ""
    if kind in ("beam3d", "beam2d"):
        body = (f'element = "{kind}"\nlength = 1.0\nwidth = 0.1\nheight = 0.1\n'
                f"elements = {size}\n" + ('plane = "stress"\n' if kind == "beam2d" else ""))
        clamp, force = '"first"', "[0.0, 0.0, -1.0]" if kind == "beam3d" else "[0.0, -1.0]"
    else:
        body = (f'element = "plate"\n{MESHES[kind]}\ndivisions = [{size[0]}, {size[1]}]\n'
                "thickness = 0.01\n")
        clamp = '"boundary"' if kind == "rectangle" else '"first"'
        force = "[0.0, 0.0, -1.0]"
    return f"""[scene]
name = "calibrate"
[materials.steel]
law = "hooke"
density = 7800.0
young = 2.0e11
poisson = 0.3
{damping}
[bodies.b]
material = "steel"
{body}{quad}
[[constraints]]
type = "clamp"
body = "b"
node = {clamp}

{pin}
[[loads]]
type = "point_force"
body = "b"
node = "last"
force = {force}

[integrator]
{INTEGRATORS[method]}

[[probes]]
name = "tip"
body = "b"
node = "last"
"""


def measure(path: pathlib.Path, ranks: int, work: pathlib.Path) -> tuple[float, str]:
    """Largest maximum resident set size over the ranks (bytes), and the run's stderr."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1",
               NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "ancf_petsc", "run", str(path),
           "--out", str(work / "r.h5"), "--quiet"]
    if ranks > 1:
        cmd = ["mpirun", "-n", str(ranks)] + cmd
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if res.returncode != 0 or '"complete": true' not in res.stdout:
        raise RuntimeError(f"{path.name}: the run failed:\n{res.stderr[-2000:]}")
    rss = [float(v) * 1024 for v in re.findall(r"Maximum resident set size \(kbytes\): (\d+)",
                                                res.stderr)]
    return max(rss), res.stderr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--cases", nargs="+", choices=list(CASES), metavar="NAME")
    args = ap.parse_args(argv)
    if shutil.which("/usr/bin/time") is None:
        print("needs /usr/bin/time (GNU time)", file=sys.stderr)
        return 2
    sys.path.insert(0, str(ROOT))
    from ancf_petsc.scene import load_scene
    from ancf_petsc.scene.estimate import estimate

    names = args.cases or (QUICK if args.quick else list(CASES))
    out = {}
    print(f"{'case':28s} {'estimate':>10s} {'measured':>10s} {'ratio':>7s}")
    with tempfile.TemporaryDirectory() as d:
        work = pathlib.Path(d)
        for name in names:
            ranks, kind, size, method, options = CASES[name]
            path = work / "scene.toml"
            path.write_text(scene_text(kind, size, method, options))
            est = estimate(load_scene(path).data, ranks).per_rank
            rss, _ = measure(path, ranks, work)
            out[name] = {"ranks": ranks, "estimate_mib": round(est / 2**20, 1),
                         "measured_mib": round(rss / 2**20, 1), "ratio": round(est / rss, 3)}
            print(f"{name:28s} {est / 2**20:8.0f} M {rss / 2**20:8.0f} M {est / rss:7.3f}",
                  flush=True)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
