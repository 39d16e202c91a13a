#!/usr/bin/env python
"""Work–precision study: error against CPU time for every integrator over a ladder of settings.

    python scripts/work_precision.py --scene S [--set KEY=VALUE ...] [--methods M ...]
                                     [--t-end T] [--quick] [--jobs N] [--out-dir DIR]
    python scripts/work_precision.py --study NAME [options]      # a published study
    bash scripts/work_precision_all.sh [NAME ...]                # every published study

Each method runs over a ladder of tolerances (variable-step methods) or steps (fixed-step
methods) -- the table LADDERS below; a study (``--study``, scripts/work_precision_studies.py)
gives each method its own ladder -- through ``ancf-petsc sweep`` (one sweep per method, one
process per run, ``--jobs`` at a time, resumable: a rerun skips the complete runs). The CPU
time is the run's ``cpu_time_s`` (processor time of the integration, JIT compilation
excluded: the machine may be shared). ``--max-steps`` gives every run a step budget: a run
that exhausts it is listed as ``refused`` (not a failure).

Reference. Fixed-step ts_alpha with ρ∞ = 1 (second order, no numerical damping) at
``--ref-dt`` (default: the smallest ladder step / 16), at twice and at four times that step.
The difference of the two finest, ÷ 3 (Richardson, order 2), estimates the reference's own
error (``error_estimate``); the ratio of the differences gives the observed order
(``observed_order``, 2 when the estimate is in its asymptotic range, not round-off). A second
method (``--ref2 TABLE``, e.g. explicit Adams at tol 1e-10) is run once and its distance from
the reference stored (``ref2``); ``agreement`` is the smallest error any ladder run reaches.
The reference's ``accuracy`` per quantity is the larger of the Richardson estimate and the
second method's distance (the dashed line of the diagram; a study may instead take the
second method as the reference, checked by a third: ``ref_use``, ``ref3``): a run's error
within twice it (``AT_REFERENCE``) is not a measured error (the true error is anywhere from 0 to 3 times
it), it is flagged (``at_reference_accuracy``: the quantities) and drawn hollow.

Errors at t_end, reported separately: ``tip`` (distance of the ``--tip`` probe's positions, the
gross motion), ``transverse`` and ``axial`` (the ``--mid`` probe, by default the scene's
``midpoint_deformation`` probe, paper Fig. 19: the deformation), one quantity per ``--deform``
probe (distance of its last rows), and ``drift`` (largest distance of the ``--pin`` probe, its
``--pin-columns``, from its start over the run: the constraint drift).

The paper's own settings are marked points: TLISMNI/Adams with its defaults η = 10, n_it = 5
(tol 1e-6), TLISMNI/HHT with α = −0.3 (method labels ``tlismni_adams``, ``tlismni_hht``).

Output in ``--out-dir`` (``--publish PATH`` also copies the diagram and JSON to PATH.png,
PATH.json; a study publishes to docs/work_precision/NAME unless ``--no-publish``):
``sweep/<method>/`` and ``reference/`` (the runs), ``work_precision.png`` (log–log, error on
x, CPU on y, one curve per method, one panel per error quantity) and ``work_precision.json``;
the last line of standard output is the JSON
``{"scene", "quantity", "reference", "runs": [{"method", "setting", "cpu_s", "error", "steps",
"force_evaluations", "errors", "paper", "at_reference_accuracy", ...}], "refused", "failed",
"speedup_vs_explicit_adams": ...}`` (``error`` is the tip error; ``speedup_vs_explicit_adams``
lists, for each explicit Adams run, the cheapest run of another method with a tip error at
most as large and the CPU ratio). Exit status 1 if a run failed (it is listed with its reason
and left out of the diagram).

Examples::

    python scripts/work_precision.py --scene examples/planar_pendulum.toml \\
        --set materials.steel.young=2e11 --t-end 0.02 --quick
    python scripts/work_precision.py --scene examples/cantilever_dynamic.toml --t-end 0.03 \\
        --methods ts_alpha ts_alpha_adaptive --dts 1e-3 5e-4 2.5e-4 --tols 1e-4 1e-5 1e-6
    python scripts/work_precision.py --study pendulum_2e9
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from work_precision_report import plot  # noqa: E402
from work_precision_studies import STUDIES  # noqa: E402

LADDERS = {
    # label: (method, fixed keys, ladder key, paper point {key: value} or None)
    "ts_alpha": ("ts_alpha", {"rho_infinity": 0.54}, "dt", None),
    "ts_alpha_rho1": ("ts_alpha", {"rho_infinity": 1.0}, "dt", None),
    "ts_alpha_rho1_lag": ("ts_alpha", {"rho_infinity": 1.0, "jacobian_lag": 50}, "dt", None),
    "ts_alpha_adaptive": ("ts_alpha", {}, "tol", None),
    "tlismni_hht_newton": ("tlismni_hht", {"alpha": -0.3, "outer": "newton"}, "dt", None),
    "tlismni_hht_newton_trapezoidal": ("tlismni_hht", {"alpha": 0.0, "outer": "newton"}, "dt",
                                       None),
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
AT_REFERENCE = 2.0
"""An error within this factor of the reference's accuracy is not a measurement (flagged)."""
DTS = (1e-3, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)
QUICK_DTS = (1e-4, 2.5e-5, 6.25e-6)
TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
QUICK_TOLS = (1e-6, 1e-8, 1e-10)
DTS_FUNCTIONAL = (1e-6, 5e-7, 2.5e-7)
TOLS_EXPLICIT = (1e-4, 1e-6, 1e-8)


def toml_table(keys: dict) -> str:
    return "{" + ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}"
                           for k, v in keys.items()) + "}"


def default_ladder(label, dts, tols, dts_functional, tols_explicit):
    """The ladder of ``label`` when a study does not give one."""
    if label == "tlismni_hht":
        return dts_functional
    if label == "explicit_adams":
        return tols_explicit
    return dts if LADDERS[label][2] == "dt" else tols


def plan(methods, t_end, ladders: dict, max_steps=None) -> list[dict]:
    """One entry per run: label, setting (ladder key and value), integrator table."""
    runs = []
    for label in methods:
        method, fixed, key, paper = LADDERS[label]
        for v in ladders[label]:
            keys = {"method": method, "t_end": t_end, **fixed, key: v}
            if max_steps:
                keys["max_steps"] = int(max_steps)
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
        points = json.load(f)["points"]
    for pt in points:              # the wall time of the run's process (its sweep record)
        try:
            with open(os.path.join(out, "points", f"p{pt['index']:04d}.json")) as f:
                pt["elapsed_s"] = json.load(f).get("elapsed_s")
        except (OSError, ValueError):
            pt["elapsed_s"] = None
    return points


def scene_probes(scene, sets) -> dict:
    """{probe name: quantity} of the scene."""
    from ancf_petsc.scene import load_scene

    return {p["name"]: p["quantity"] for p in load_scene(scene, list(sets)).data["probes"]}


def resolve_probes(probes: dict, tip, mid, pin, pin_columns, deform) -> dict:
    """The probes of the error quantities; a name the scene lacks is a ValueError."""
    for what, name in [("--tip", tip), ("--mid", mid), ("--pin", pin)] + [
            ("--deform", d) for d in deform]:
        if name and name not in probes:
            raise ValueError(f"the scene has no probe {name!r} ({what}); its probes: "
                             f"{', '.join(probes)}")
    if mid is None:
        mid = next((n for n, q in probes.items() if q == "midpoint_deformation"), None)
    elif mid == "":
        mid = None
    return {"tip": tip, "mid": mid, "pin": pin or None, "pin_columns": pin_columns,
            "deform": list(deform)}


def measures(path, probes: dict) -> dict:
    """End values (tip position, midpoint deformation, --deform probes) and the pin drift."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        out = {"t": float(f["time"][-1]),
               "tip": [float(x) for x in f[f"probes/{probes['tip']}"][-1]]}
        if probes["mid"]:
            out["midpoint"] = [float(x) for x in f[f"probes/{probes['mid']}"][-1][:2]]
        for d in probes["deform"]:
            out.setdefault("deform", {})[d] = [float(x) for x in
                                               np.atleast_1d(f[f"probes/{d}"][-1])]
        if probes["pin"]:
            p = np.atleast_2d(f[f"probes/{probes['pin']}"][:].T).T
            if probes["pin_columns"]:
                p = p[:, list(probes["pin_columns"])]
            out["drift"] = float(np.sqrt(((p - p[0]) ** 2).sum(axis=1)).max())
        finite = all(np.isfinite(f[f"probes/{k}"][:]).all() for k in f["probes"])
    if not finite:
        raise ValueError("non-finite probe values")
    return out


def errors(m: dict, ref: dict) -> dict:
    e = {"tip": math.dist(m["tip"], ref["tip"])}
    if "midpoint" in m:
        e["transverse"] = abs(m["midpoint"][0] - ref["midpoint"][0])
        e["axial"] = abs(m["midpoint"][1] - ref["midpoint"][1])
    for d, v in m.get("deform", {}).items():
        e[d] = math.dist(v, ref["deform"][d])
    return e


def richardson(fine: dict, coarse: dict, coarser: dict) -> tuple[dict, dict]:
    """(error estimate of ``fine`` at order 2, observed order) per quantity from three
    solutions at h, 2h, 4h."""
    d1, d2 = errors(coarse, fine), errors(coarser, coarse)
    est = {k: v / 3.0 for k, v in d1.items()}
    order = {k: (math.log2(d2[k] / d1[k]) if d1[k] > 0 and d2[k] > 0 else None) for k in d1}
    return est, order


def reference(scene, sets, t_end, dt, out, jobs, probes, ref2=None, ref3=None,
              use="ts_alpha"):
    """The reference solution and its accuracy (module docstring). ``use = "ref2"``: the
    second method's solution is the reference (where TS alpha cannot reach its accuracy in a
    reasonable number of steps), its accuracy the distance to ``ref3``, a third, independent
    method (TS alpha's Richardson estimate and distance are kept for the record)."""
    tables = [toml_table({"method": "ts_alpha", "t_end": t_end, "dt": h, "rho_infinity": 1.0})
              for h in (dt, 2 * dt, 4 * dt)]
    extra = [t for t in (ref2, ref3) if t]
    tables += [toml_table({**t, "t_end": t_end}) for t in extra]
    points = sweep(scene, sets, tables, out, jobs)
    if any(p["status"] != "complete" for p in points):
        raise SystemExit(f"work_precision: a reference run failed: {points}")
    fine, coarse, coarser, *others = (measures(p["result"], probes) for p in points)
    est, order = richardson(fine, coarse, coarser)
    ref = {"method": "ts_alpha", "rho_infinity": 1.0, "dt": dt, **fine,
           "elapsed_s": sum(p.get("elapsed_s") or 0.0 for p in points),
           "cpu_s_all": sum(p["summary"].get("cpu_time_s") or 0.0 for p in points),
           "coarse": {"dt": 2 * dt, **coarse}, "coarser": {"dt": 4 * dt, **coarser},
           "error_estimate": est, "observed_order": order, "solution": "ts_alpha",
           "cpu_s": points[0]["summary"].get("cpu_time_s")}
    ref["accuracy"] = dict(est)
    if ref2:
        dist = errors(others[0], fine)
        ref["ref2"] = {"integrator": tables[3], "distance": dist,
                       "cpu_s": points[3]["summary"].get("cpu_time_s")}
        ref["accuracy"] = {q: max(est[q], dist[q]) for q in est}
    if ref3:
        ref["ref3"] = {"integrator": tables[-1], "distance_to_ref2": errors(others[-1],
                                                                              others[0]),
                       "cpu_s": points[-1]["summary"].get("cpu_time_s")}
    if use == "ref2":
        if not ref3:
            raise SystemExit("work_precision: the second method as the reference needs a "
                             "third method (ref3) to check it")
        ref.update({k: v for k, v in others[0].items()}, solution="ref2",
                   accuracy=dict(ref["ref3"]["distance_to_ref2"]))
    return ref


def speedups(runs) -> list[dict]:
    """For each explicit Adams run: the cheapest other run at least as accurate (tip)."""
    out = []
    for ea in (r for r in runs if r["method"] == "explicit_adams"):
        row = {"explicit_adams": ea["setting"], "error": ea["error"], "cpu_s": ea["cpu_s"],
               "at_reference_accuracy": "tip" in ea["at_reference_accuracy"]}
        better = [r for r in runs if r["method"] != "explicit_adams"
                  and r["error"] <= ea["error"]]
        if not better:
            out.append({**row, "fastest": None})
            continue
        best = min(better, key=lambda r: r["cpu_s"])
        out.append({**row, "fastest": best["method"], "fastest_setting": best["setting"],
                    "fastest_error": best["error"], "fastest_cpu_s": best["cpu_s"],
                    "ratio": ea["cpu_s"] / best["cpu_s"]})
    return out


def arguments(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", help="scene file (or --study)")
    p.add_argument("--study", choices=list(STUDIES),
                   help="a published study (scripts/work_precision_studies.py): its scene, "
                        "sets, horizon, methods, ladders, reference and probes; the options "
                        "given here override them")
    p.add_argument("--list-studies", action="store_true", help="print the study names")
    p.add_argument("--no-publish", action="store_true", help="a study: do not publish")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--methods", nargs="+", choices=list(LADDERS))
    p.add_argument("--t-end", type=float, default=None, help="default: the scene's t_end")
    p.add_argument("--quick", action="store_true",
                   help=f"{len(QUICK_METHODS)} methods x 3 settings (CI-sized)")
    p.add_argument("--dts", nargs="+", type=float, help="fixed-step ladder")
    p.add_argument("--tols", nargs="+", type=float, help="tolerance ladder")
    p.add_argument("--dts-functional", nargs="+", type=float,
                   help="steps of the paper's TLISMNI/HHT (functional outer loop; default "
                        f"{' '.join(map(str, DTS_FUNCTIONAL))})")
    p.add_argument("--tols-explicit", nargs="+", type=float,
                   help=f"explicit Adams' tolerances (default "
                        f"{' '.join(map(str, TOLS_EXPLICIT))})")
    p.add_argument("--ladder", action="append", default=[], metavar="METHOD=V1,V2,...",
                   help="the ladder of one method (overrides the others)")
    p.add_argument("--max-steps", type=int, help="step budget of every run (refused beyond)")
    p.add_argument("--ref-dt", type=float, help="reference step (default: smallest dt / 16)")
    p.add_argument("--ref2", metavar="TABLE",
                   help="second reference method, an integrator table without t_end, e.g. "
                        "'{method=\"explicit_adams\", tol=1e-10}'")
    p.add_argument("--tip", default=None, help="probe of the gross motion (default tip)")
    p.add_argument("--mid", default=None,
                   help="midpoint_deformation probe (default: the scene's first; '' none)")
    p.add_argument("--deform", action="append", default=None, metavar="PROBE",
                   help="a further deformation probe (error: distance of its last rows)")
    p.add_argument("--pin", default=None, help="probe of the constraint drift (default pin)")
    p.add_argument("--pin-columns", nargs="+", type=int, default=None,
                   help="columns of the --pin probe in the drift (default all)")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out-dir", default=None, help="default results/work_precision/<scene>")
    p.add_argument("--publish", metavar="PATH",
                   help="also copy the diagram and the JSON to PATH.png and PATH.json")
    return p, p.parse_args(argv)


def settings(args) -> dict:
    """The study's settings with the command line's on top (``--study`` or ``--scene``)."""
    st = dict(STUDIES[args.study]) if args.study else {}
    cfg = {"scene": args.scene or st.get("scene"), "sets": st.get("sets", []) + args.sets,
           "t_end": args.t_end or st.get("t_end"), "ref_dt": args.ref_dt or st.get("ref_dt"),
           "max_steps": args.max_steps or st.get("max_steps"),
           "tip": args.tip or st.get("tip", "tip"),
           "mid": args.mid if args.mid is not None else st.get("mid"),
           "pin": args.pin if args.pin is not None else st.get("pin", "pin"),
           "pin_columns": args.pin_columns or st.get("pin_columns"),
           "deform": args.deform if args.deform is not None else st.get("deform", []),
           "omitted": st.get("omitted", {}), "section": st.get("section")}
    ref2 = st.get("ref2")
    if args.ref2:
        import tomllib
        ref2 = tomllib.loads("t = " + args.ref2)["t"]
    cfg["ref2"] = ref2
    cfg["ref3"], cfg["ref_use"] = st.get("ref3"), st.get("ref_use", "ts_alpha")
    ladders = dict(st.get("ladders", {}))
    given = set()
    for item in args.ladder:
        label, _, values = item.partition("=")
        if label not in LADDERS:
            raise ValueError(f"--ladder {item!r}: unknown method {label!r}")
        ladders[label] = [float(v) for v in values.split(",")]
        given.add(label)
    methods = args.methods or (list(ladders) if args.study else None) or (
        list(QUICK_METHODS) if args.quick else list(LADDERS))
    dts = args.dts or (QUICK_DTS if args.quick else DTS)
    tols = args.tols or (QUICK_TOLS if args.quick else TOLS)
    for label in methods:
        if label in given:
            continue
        cli = {"tlismni_hht": args.dts_functional, "explicit_adams": args.tols_explicit}.get(
            label, args.dts if LADDERS[label][2] == "dt" else args.tols)
        if cli:
            ladders[label] = list(cli)
        elif label not in ladders:
            ladders[label] = list(default_ladder(label, dts, tols, DTS_FUNCTIONAL,
                                                 TOLS_EXPLICIT))
    cfg["methods"], cfg["ladders"] = methods, {k: ladders[k] for k in methods}
    if not cfg["ref_dt"]:
        steps = [v for k in methods if LADDERS[k][2] == "dt" and k != "tlismni_hht"
                 for v in ladders[k]]
        cfg["ref_dt"] = min(steps or dts) / 16
    if args.study and not args.publish and not args.no_publish:
        cfg["publish"] = str(ROOT / "docs" / "work_precision" / args.study)
    else:
        cfg["publish"] = args.publish
    return cfg


def is_budget(reason: str) -> bool:
    return "step budget" in (reason or "")


def main(argv=None) -> int:
    parser, args = arguments(argv)
    if args.list_studies:
        print("\n".join(STUDIES))
        return 0
    if not (args.scene or args.study):
        parser.error("give --scene or --study")
    from ancf_petsc.scene import SceneError, load_scene
    try:
        cfg = settings(args)
        scene = pathlib.Path(cfg["scene"])
        scene = (scene if scene.is_absolute() else ROOT / scene if args.study
                 else scene.resolve())
        data = load_scene(scene, cfg["sets"]).data
        names = scene_probes(scene, cfg["sets"])
        pin = None if cfg["pin"] == "pin" and "pin" not in names else cfg["pin"]  # default
        probes = resolve_probes(names, cfg["tip"], cfg["mid"], pin, cfg["pin_columns"],
                                cfg["deform"])
    except (SceneError, FileNotFoundError, ValueError) as exc:
        print(f"work_precision: {exc}", file=sys.stderr)
        return 2
    t_end = cfg["t_end"] or data["integrator"]["t_end"]
    methods, sets = cfg["methods"], cfg["sets"]
    name = args.study or data["scene"]["name"]
    out = pathlib.Path(args.out_dir or ROOT / "results" / "work_precision" / name)
    out.mkdir(parents=True, exist_ok=True)
    ref_dt = cfg["ref_dt"]

    print(f"work_precision: reference (ts_alpha, rho_inf = 1, dt = {ref_dt:g}, 2 dt, 4 dt"
          f"{'; ' + toml_table(cfg['ref2']) if cfg['ref2'] else ''}) ...", file=sys.stderr,
          flush=True)
    ref = reference(scene, sets, t_end, ref_dt, out / "reference", args.jobs, probes,
                    cfg["ref2"], cfg["ref3"], cfg["ref_use"])
    todo = plan(methods, t_end, cfg["ladders"], cfg["max_steps"])
    print(f"work_precision: {len(todo)} runs ({len(methods)} methods) ...", file=sys.stderr,
          flush=True)
    points = []
    for label in methods:
        tables = [r["table"] for r in todo if r["method"] == label]
        points += sweep(scene, sets, tables, out / "sweep" / label, args.jobs)
    runs, refused, failed = [], [], []
    est = ref["accuracy"]
    for r, pt in zip(todo, points):
        s = pt["summary"]
        row = {"method": r["method"], "setting": r["setting"], "paper": r["paper"],
               "integrator": r["table"]}
        if pt["status"] != "complete":
            reason = s.get("reason") or pt.get("reason", "")
            (refused if is_budget(reason) else failed).append({**row, "reason": reason})
            continue
        try:
            m = measures(pt["result"], probes)
        except ValueError as exc:
            failed.append({**row, "reason": str(exc)})
            continue
        e = errors(m, ref)
        runs.append({**row, "cpu_s": s["cpu_time_s"], "wall_s": s["wall_time_s"],
                     "elapsed_s": pt.get("elapsed_s"),
                     "error": e["tip"], "errors": e, "drift": m.get("drift"),
                     "at_reference_accuracy": [q for q, v in e.items()
                                               if v <= AT_REFERENCE * est[q]],
                     "steps": s["steps_accepted"], "steps_rejected": s["steps_rejected"],
                     "force_evaluations": s["force_evaluations"],
                     "jacobian_evaluations": s.get("jacobian_evaluations")})
    ref["agreement"] = {q: min((r["errors"][q] for r in runs if q in r["errors"]), default=None)
                        for q in est}
    quantities = list(est)
    title = (f"{name}: {data['scene']['name']} {' '.join(sets)}, t_end = {t_end:g} s "
             f"(CPU: processor time of the integration)")
    if runs:
        plot(runs, quantities, out / "work_precision.png", title, est, list(LADDERS))
    doc = {"scene": data["scene"]["name"], "study": args.study, "section": cfg["section"],
           "scene_file": str(scene.relative_to(ROOT) if scene.is_relative_to(ROOT) else scene),
           "sets": sets, "t_end": t_end, "quantity": "tip", "quantities": quantities,
           "probes": probes, "ladders": cfg["ladders"], "omitted": cfg["omitted"],
           "reference": ref, "runs": runs, "refused": refused, "failed": failed,
           "speedup_vs_explicit_adams": speedups(runs),
           "cpu_s_total": sum(r["cpu_s"] for r in runs) + ref["cpu_s_all"],
           "elapsed_s_total": ref["elapsed_s"] + sum(pt.get("elapsed_s") or 0.0
                                                     for pt in points),
           "diagram": str(out / "work_precision.png")}
    (out / "work_precision.json").write_text(json.dumps(doc, indent=1))
    if cfg["publish"]:
        import shutil
        pub = pathlib.Path(cfg["publish"])
        pub.parent.mkdir(parents=True, exist_ok=True)
        if runs:
            shutil.copyfile(out / "work_precision.png", pub.with_suffix(".png"))
        pub.with_suffix(".json").write_text(json.dumps(doc, indent=1))
    for r in runs:
        flag = " (at/below reference accuracy)" if "tip" in r["at_reference_accuracy"] else ""
        print(f"{r['method']:30s} {json.dumps(r['setting']):18s} cpu {r['cpu_s']:9.3f} s  "
              f"tip {r['errors']['tip']:.3e}{flag}  steps {r['steps']}", file=sys.stderr)
    for r in refused:
        print(f"{r['method']:30s} {json.dumps(r['setting']):18s} REFUSED: {r['reason']}",
              file=sys.stderr)
    for r in failed:
        print(f"{r['method']:30s} {json.dumps(r['setting']):18s} FAILED: {r['reason']}",
              file=sys.stderr)
    print(json.dumps(doc), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
