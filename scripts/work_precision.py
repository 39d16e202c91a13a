#!/usr/bin/env python
"""Work–precision study: error against CPU time for every integrator over a ladder of settings.

    python scripts/work_precision.py --scene S [--set KEY=VALUE ...] [--methods M ...]
                                     [--t-end T] [--quick] [--jobs N] [--out-dir DIR]

Each method runs over a ladder of tolerances (variable-step methods) or steps (fixed-step
methods) -- the table LADDERS below -- through ``ancf-petsc sweep`` (one process per run,
``--jobs`` at a time, resumable: a rerun skips the complete runs). The CPU time is the run's
``cpu_time_s`` (processor time of the integration, JIT compilation excluded: the machine may
be shared).

Reference. Fixed-step ts_alpha with ρ∞ = 1 (second order, no numerical damping) at
``--ref-dt`` (default: the smallest ladder step / 16) and at twice that step; the difference
of the two, ÷ 3 (Richardson, order 2), estimates the reference's own error, stored in the JSON
with both solutions. The JSON also gives, per quantity, the smallest error any other method
reaches (``agreement``: a second method agreeing with the reference to that level).

Errors at t_end, reported separately: ``tip`` (distance of the ``--tip`` probe's positions, the
gross motion), ``transverse`` and ``axial`` (the ``midpoint_deformation`` probe, paper Fig. 19,
if the scene has one: the deformation), and ``drift`` (largest distance of the ``--pin`` probe
from its start over the run: the constraint drift, if the scene has that probe).

The paper's own settings are marked points: TLISMNI/Adams with its defaults η = 10, n_it = 5
(tol 1e-6), TLISMNI/HHT with α = −0.3 (method labels ``tlismni_adams``, ``tlismni_hht``).

Output in ``--out-dir`` (``--publish PATH`` also copies the diagram and JSON to PATH.png,
PATH.json): ``sweep/`` and ``reference/`` (the runs), ``work_precision.png``
(log–log, error on x, CPU on y, one curve per method, one panel per error quantity) and
``work_precision.json``; the last line of standard output is the JSON
``{"scene", "quantity", "reference", "runs": [{"method", "setting", "cpu_s", "error", "steps",
"force_evaluations", "errors", "paper", ...}], "speedup_vs_explicit_adams": ...}``
(``error`` is the tip error; ``speedup_vs_explicit_adams`` lists, for each explicit Adams run,
the cheapest run of another method with an error at most as large and the CPU ratio).
Exit status 1 if a run failed (it is listed with its reason and left out of the diagram).

Examples::

    python scripts/work_precision.py --scene examples/planar_pendulum.toml \\
        --set materials.steel.young=2e11 --t-end 0.02 --quick
    python scripts/work_precision.py --scene examples/cantilever_dynamic.toml --t-end 0.03 \\
        --methods ts_alpha ts_alpha_adaptive --dts 1e-3 5e-4 2.5e-4 --tols 1e-4 1e-5 1e-6
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

LADDERS = {
    # label: (method, fixed keys, ladder key, paper point {key: value} or None)
    "ts_alpha": ("ts_alpha", {"rho_infinity": 0.54}, "dt", None),
    "ts_alpha_adaptive": ("ts_alpha", {}, "tol", None),
    "tlismni_hht_newton": ("tlismni_hht", {"alpha": -0.3, "outer": "newton"}, "dt", None),
    "tlismni_adams_newton": ("tlismni_adams", {"outer": "newton", "order": 2,
                                               "error_components": "coordinates"}, "tol", None),
    "explicit_adams": ("explicit_adams", {"dt": 1e-5}, "tol", None),
    "tlismni_adams": ("tlismni_adams", {"dt": 1e-5}, "tol", {"tol": 1e-6}),
    "tlismni_hht": ("tlismni_hht", {"alpha": -0.3}, "dt", {"alpha": -0.3}),
}
"""The methods: the functional-iteration TLISMNI methods (``tlismni_adams``, ``tlismni_hht``)
are the paper's; their steps are bounded by h ω_max ≲ 1, so their ladders are the --dts-
functional steps (default: for the §8.4 pendulum at 2e11, ω_max = 2π·162 kHz)."""
QUICK_METHODS = ("ts_alpha", "ts_alpha_adaptive", "tlismni_hht_newton", "tlismni_adams_newton",
                 "explicit_adams")
DTS = (1e-3, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)
QUICK_DTS = (1e-4, 2.5e-5, 6.25e-6)
TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
QUICK_TOLS = (1e-6, 1e-8, 1e-10)
DTS_FUNCTIONAL = (1e-6, 5e-7, 2.5e-7)
TOLS_EXPLICIT = (1e-4, 1e-6, 1e-8)


def toml_table(keys: dict) -> str:
    return "{" + ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}"
                           for k, v in keys.items()) + "}"


def plan(methods, t_end, dts, tols, dts_functional, tols_explicit) -> list[dict]:
    """One entry per run: label, setting (ladder key and value), integrator table."""
    runs = []
    for label in methods:
        method, fixed, key, paper = LADDERS[label]
        if label == "tlismni_hht":
            values = dts_functional
        elif label == "explicit_adams":
            values = tols_explicit
        else:
            values = dts if key == "dt" else tols
        for v in values:
            keys = {"method": method, "t_end": t_end, **fixed, key: v}
            is_paper = paper is not None and all(keys.get(k) == pv for k, pv in paper.items())
            runs.append({"method": label, "setting": {key: v}, "paper": bool(is_paper),
                         "table": toml_table(keys)})
    return runs


def sweep(scene, sets, tables, out, jobs) -> list[dict]:
    """Run ``tables`` as one ``ancf-petsc sweep`` over ``integrator``; the summary's points."""
    cmd = [sys.executable, "-m", "ancf_petsc", "sweep", str(scene),
           "--vary", "integrator=" + ",".join(tables), "--jobs", str(jobs), "--out", str(out),
           "--set", "output.every=1000000"]
    for s in sets:
        cmd += ["--set", s]
    res = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if res.returncode == 2:
        raise SystemExit(f"work_precision: the sweep refused its input (exit 2): {cmd}")
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)["points"]


def probe_names(scene, sets):
    """(tip probe, midpoint_deformation probe or None, pin probe or None)."""
    from ancf_petsc.scene import load_scene

    probes = load_scene(scene, list(sets)).data["probes"]
    mid = next((p["name"] for p in probes if p["quantity"] == "midpoint_deformation"), None)
    names = {p["name"] for p in probes}
    return names, mid


def measures(path, tip, mid, pin) -> dict:
    """End values (tip position, midpoint deformation) and the pin drift of one result."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        out = {"t": float(f["time"][-1]), "tip": [float(x) for x in f[f"probes/{tip}"][-1]]}
        if mid:
            out["midpoint"] = [float(x) for x in f[f"probes/{mid}"][-1][:2]]
        if pin:
            p = f[f"probes/{pin}"][:]
            out["drift"] = float(np.sqrt(((p - p[0]) ** 2).sum(axis=1)).max())
        finite = all(np.isfinite(f[f"probes/{k}"][:]).all() for k in f["probes"])
    if not finite:
        raise ValueError("non-finite probe values")
    return out


def errors(m: dict, ref: dict) -> dict:
    import math

    e = {"tip": math.dist(m["tip"], ref["tip"])}
    if "midpoint" in m:
        e["transverse"] = abs(m["midpoint"][0] - ref["midpoint"][0])
        e["axial"] = abs(m["midpoint"][1] - ref["midpoint"][1])
    return e


def reference(scene, sets, t_end, dt, out, jobs, names):
    tables = [toml_table({"method": "ts_alpha", "t_end": t_end, "dt": h, "rho_infinity": 1.0})
              for h in (dt, 2 * dt)]
    points = sweep(scene, sets, tables, out, jobs)
    if any(p["status"] != "complete" for p in points):
        raise SystemExit(f"work_precision: a reference run failed: {points}")
    fine, coarse = (measures(p["result"], *names) for p in points)
    est = {k: v / 3.0 for k, v in errors(coarse, fine).items()}
    return {"method": "ts_alpha", "rho_infinity": 1.0, "dt": dt, **fine,
            "coarse": {"dt": 2 * dt, **coarse}, "error_estimate": est,
            "cpu_s": points[0]["summary"].get("cpu_time_s")}


def speedups(runs) -> list[dict]:
    """For each explicit Adams run: the cheapest other run at least as accurate (tip)."""
    out = []
    for ea in (r for r in runs if r["method"] == "explicit_adams"):
        better = [r for r in runs if r["method"] != "explicit_adams"
                  and r["error"] <= ea["error"]]
        if not better:
            out.append({"explicit_adams": ea["setting"], "error": ea["error"], "fastest": None})
            continue
        best = min(better, key=lambda r: r["cpu_s"])
        out.append({"explicit_adams": ea["setting"], "error": ea["error"],
                    "cpu_s": ea["cpu_s"], "fastest": best["method"],
                    "fastest_setting": best["setting"], "fastest_cpu_s": best["cpu_s"],
                    "ratio": ea["cpu_s"] / best["cpu_s"]})
    return out


def plot(runs, quantities, path, title, ref_est):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(quantities), figsize=(5.2 * len(quantities), 4.3),
                             squeeze=False)
    for ax, q in zip(axes[0], quantities):
        for label in LADDERS:
            pts = [r for r in runs if r["method"] == label and r["errors"].get(q)]  # ladder order
            if not pts:
                continue
            line, = ax.loglog([r["errors"][q] for r in pts], [r["cpu_s"] for r in pts], "o-",
                              label=label, ms=4)
            for r in pts:
                if r["paper"]:
                    ax.loglog(r["errors"][q], r["cpu_s"], "*", ms=14, mfc="none",
                              mec=line.get_color(), mew=1.5)
        if ref_est.get(q):
            ax.axvline(ref_est[q], color="0.5", ls="--", lw=0.8)
            ax.text(ref_est[q], ax.get_ylim()[1], " reference's own error", fontsize=7,
                    color="0.4", va="top", rotation=90)
        ax.set_xlabel(f"{q} error at t_end [m]")
        ax.set_ylabel("CPU time of the integration [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8, title="(star: the paper's setting)", title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", required=True)
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--methods", nargs="+", choices=list(LADDERS))
    p.add_argument("--t-end", type=float, default=None, help="default: the scene's t_end")
    p.add_argument("--quick", action="store_true",
                   help=f"{len(QUICK_METHODS)} methods x 3 settings (CI-sized)")
    p.add_argument("--dts", nargs="+", type=float, help="fixed-step ladder")
    p.add_argument("--tols", nargs="+", type=float, help="tolerance ladder")
    p.add_argument("--dts-functional", nargs="+", type=float, default=list(DTS_FUNCTIONAL),
                   help="steps of the paper's TLISMNI/HHT (functional outer loop)")
    p.add_argument("--tols-explicit", nargs="+", type=float, default=list(TOLS_EXPLICIT))
    p.add_argument("--ref-dt", type=float, help="reference step (default: smallest dt / 16)")
    p.add_argument("--tip", default="tip", help="probe of the gross motion (default tip)")
    p.add_argument("--pin", default="pin", help="probe of the constraint drift (default pin)")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out-dir", default=None, help="default results/work_precision/<scene>")
    p.add_argument("--publish", metavar="PATH",
                   help="also copy the diagram and the JSON to PATH.png and PATH.json")
    args = p.parse_args(argv)

    scene = pathlib.Path(args.scene).resolve()
    from ancf_petsc.scene import SceneError, load_scene
    try:
        data = load_scene(scene, args.sets).data
    except (SceneError, FileNotFoundError) as exc:
        print(f"work_precision: {exc}", file=sys.stderr)
        return 2
    t_end = args.t_end or data["integrator"]["t_end"]
    methods = args.methods or (QUICK_METHODS if args.quick else list(LADDERS))
    dts = args.dts or (QUICK_DTS if args.quick else DTS)
    tols = args.tols or (QUICK_TOLS if args.quick else TOLS)
    names, mid = probe_names(scene, args.sets)
    if args.tip not in names:
        print(f"work_precision: the scene has no probe {args.tip!r} (--tip)", file=sys.stderr)
        return 2
    probes = (args.tip, mid, args.pin if args.pin in names else None)
    out = pathlib.Path(args.out_dir or ROOT / "results" / "work_precision" / data["scene"]["name"])
    out.mkdir(parents=True, exist_ok=True)
    ref_dt = args.ref_dt or min(dts) / 16

    print(f"work_precision: reference (ts_alpha, rho_inf = 1, dt = {ref_dt:g} and "
          f"{2 * ref_dt:g}) ...", file=sys.stderr, flush=True)
    ref = reference(scene, args.sets, t_end, ref_dt, out / "reference", args.jobs, probes)
    todo = plan(methods, t_end, dts, tols, args.dts_functional, args.tols_explicit)
    print(f"work_precision: {len(todo)} runs ({len(methods)} methods) ...", file=sys.stderr,
          flush=True)
    points = sweep(scene, args.sets, [r["table"] for r in todo], out / "sweep", args.jobs)
    runs, failed = [], []
    for r, pt in zip(todo, points):
        s = pt["summary"]
        row = {"method": r["method"], "setting": r["setting"], "paper": r["paper"],
               "integrator": r["table"]}
        if pt["status"] != "complete":
            failed.append({**row, "reason": s.get("reason") or pt.get("reason", "")})
            continue
        try:
            m = measures(pt["result"], *probes)
        except ValueError as exc:
            failed.append({**row, "reason": str(exc)})
            continue
        e = errors(m, ref)
        runs.append({**row, "cpu_s": s["cpu_time_s"], "wall_s": s["wall_time_s"],
                     "error": e["tip"], "errors": e, "drift": m.get("drift"),
                     "steps": s["steps_accepted"], "steps_rejected": s["steps_rejected"],
                     "force_evaluations": s["force_evaluations"],
                     "jacobian_evaluations": s.get("jacobian_evaluations")})
    agreement = {q: min((r["errors"][q] for r in runs if q in r["errors"]), default=None)
                 for q in ref["error_estimate"]}
    ref["agreement"] = agreement
    quantities = [q for q in ("tip", "transverse", "axial") if q in ref["error_estimate"]]
    title = (f"{data['scene']['name']} {' '.join(args.sets)}, t_end = {t_end:g} s "
             f"(CPU: processor time of the integration)")
    if runs:
        plot(runs, quantities, out / "work_precision.png", title, ref["error_estimate"])
    doc = {"scene": data["scene"]["name"], "scene_file": str(scene), "sets": args.sets,
           "t_end": t_end, "quantity": "tip", "quantities": quantities, "reference": ref,
           "runs": runs, "failed": failed, "speedup_vs_explicit_adams": speedups(runs),
           "diagram": str(out / "work_precision.png")}
    (out / "work_precision.json").write_text(json.dumps(doc, indent=1))
    if args.publish:
        import shutil
        pub = pathlib.Path(args.publish)
        pub.parent.mkdir(parents=True, exist_ok=True)
        if runs:
            shutil.copyfile(out / "work_precision.png", pub.with_suffix(".png"))
        pub.with_suffix(".json").write_text(json.dumps(doc, indent=1))
    for r in runs:
        print(f"{r['method']:22s} {json.dumps(r['setting']):18s} cpu {r['cpu_s']:9.3f} s  "
              f"tip {r['errors']['tip']:.3e} m  steps {r['steps']}", file=sys.stderr)
    for r in failed:
        print(f"{r['method']:22s} {json.dumps(r['setting']):18s} FAILED: {r['reason']}",
              file=sys.stderr)
    print(json.dumps(doc), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
