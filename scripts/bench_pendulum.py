#!/usr/bin/env python
"""CPU time of the §8.4 planar pendulum over Young's modulus (Grossi & Shabana 2019, Fig. 22).

Runs ``ancf-petsc run examples/planar_pendulum.toml`` once per (E, method) as a subprocess,
with ``--set materials.<m>.young=E`` and the method's whole integrator table
(``--set integrator={...}``), and reads the one-line JSON summary and the result file.

Step rules (the table METHODS below). All structural frequencies scale with sqrt(E); they
are measured per E by ``ancf-petsc modes`` on the free bar (the pin removes only rigid
modes): omega_max = 2 pi f_max (162 kHz at E = 2e11) and f_2, the second flexible frequency
(3.5 kHz at 2e11).

- tlismni_adams, explicit_adams: adaptive; ``tol`` and the first step ``dt`` as in the scene.
- tlismni_hht: stability of its outer loop (fixed-point iteration on the accelerations with
  the mass matrix, contraction about (1 + alpha) beta (h omega_max)^2): dt = C / omega_max.
  C = 0.5 was measured: at E = 2e8 over 0.02 s, C = 0.5 ran without a rejected step and
  C >= 0.7 halved about every second step.
- ts_alpha: accuracy (implicit, Newton, unconditionally stable): 80 steps per period of the
  second bending mode, dt = 1 / (80 f_2); rho_infinity = 0.54 = (1 + alpha)/(1 - alpha) of
  HHT alpha = -0.3, the high-frequency dissipation of TLISMNI/HHT. Measured over 0.01 s at
  E = 2e10 and 2e11: the midpoint transverse deformation at t_end is within 0.5 % of the
  three other methods with 80 steps, 1.5-5 % with 40, 7-22 % with 20 (second order).
- Every step is capped at DT_MAX = 1e-3 s (the pendulum's period is about 1.2 s).
- Beyond the paper (issue 10; chosen with ``--methods``): ``ts_alpha_adaptive`` (error
  control on the node positions, tol = 1e-5, first step estimated), ``tlismni_hht_newton``
  (Newton outer loop, dt = 1e-4 s whatever E), ``tlismni_adams_newton`` (Newton outer loop,
  order 2, tol = 1e-6 on the coordinates).

``--reference`` adds, per E, a converged solution (fixed-step ts_alpha, ρ∞ = 1, REF_STEPS =
400 steps per period of the second bending mode, at most 1e-5 s; checked against half as many
steps: the JSON's ``references`` hold both and the Richardson estimate of the reference's own
error) and each run's error at t_end: ``tip_error`` (distance of the tip positions),
``transverse_error`` and ``axial_error`` (midpoint deformation, Fig. 19).

A run that fails (non-zero exit, timeout, non-finite probe, pin drifting more than PIN_TOL)
is reported with its message and gets null; the script exits with status 1 if any did.
Results: ``<out-dir>/pendulum_<method>_E<E>.h5`` per run, ``bench_pendulum.csv`` and
``bench_pendulum.json`` (every counter of every run, rewritten after each run); the last
line of standard output is ``{E: {method: cpu_time_s or null}}`` with E as "2e+11" (the
process CPU time of the integration: other jobs on the machine do not count).

Examples::

    python scripts/bench_pendulum.py                       # the paper's grid, t_end = 1 s
    python scripts/bench_pendulum.py --quick               # CI smoke test
    python scripts/bench_pendulum.py --t-end 0.01 --young 2e9 2e11 --methods tlismni_hht
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "planar_pendulum.toml"
YOUNG = (2e6, 2e7, 2e8, 2e9, 2e10, 2e11)
QUICK_YOUNG, QUICK_T_END = (2e6, 2e8), 0.005
DT_MAX = 1e-3
PIN_TOL = 1e-6

METHODS = {
    # label: (integrator method, fixed integrator keys, step rule, rule parameter)
    #   "first": dt is the first step of an adaptive method (the parameter)
    #   "stability": dt = parameter / omega_max(E)
    #   "accuracy": dt = 1 / (parameter * f_2(E))
    #   "fixed": dt = the parameter;  "auto": no dt (the method estimates its first step)
    "tlismni_adams": ("tlismni_adams", {"tol": 1e-6}, "first", 1e-5),
    "tlismni_hht": ("tlismni_hht", {"alpha": -0.3}, "stability", 0.5),
    "explicit_adams": ("explicit_adams", {"tol": 1e-6}, "first", 1e-5),
    "ts_alpha": ("ts_alpha", {"rho_infinity": 0.54}, "accuracy", 80),
    # beyond the paper (issue 10): not in the default set, chosen with --methods
    "ts_alpha_adaptive": ("ts_alpha", {"tol": 1e-5}, "auto", None),
    "tlismni_hht_newton": ("tlismni_hht", {"alpha": -0.3, "outer": "newton"}, "fixed", 1e-4),
    "tlismni_adams_newton": ("tlismni_adams", {"tol": 1e-6, "outer": "newton", "order": 2,
                                               "error_components": "coordinates"},
                             "auto", None),
}
PAPER_METHODS = ("tlismni_adams", "tlismni_hht", "explicit_adams", "ts_alpha")
COUNTERS = ("cpu_time_s", "wall_time_s", "steps_accepted", "steps_rejected", "force_evaluations",
            "jacobian_evaluations", "outer_iterations", "newton_iterations", "inner_loop_calls",
            "repartitions", "stiff_steps", "step_size_min", "step_size_max", "t_final")
DERIVED = ("transverse_end", "max_abs_transverse", "axial_end", "max_abs_axial", "pin_drift",
           "tip_error", "transverse_error", "axial_error")
REF_STEPS = 400
"""Steps per period of the second bending mode of the reference runs (``--reference``)."""


def e_key(young: float) -> str:
    """E as a short string: 2e+11, 2.5e+08."""
    mantissa, exponent = f"{young:.12e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{exponent}"


def cli() -> list[str]:
    exe = pathlib.Path(sys.executable).with_name("ancf-petsc")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "ancf_petsc"]


def scene_names(scene: pathlib.Path) -> tuple[str, str]:
    """(material, probe) names: the body of the scene's midpoint_deformation probe."""
    from ancf_petsc.scene import load_scene

    data = load_scene(scene).data
    for p in data["probes"]:
        if p["quantity"] == "midpoint_deformation":
            return data["bodies"][p["body"]]["material"], p["name"]
    raise SystemExit(f"{scene}: no midpoint_deformation probe")


def last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def frequencies(scene, material, young, out_dir) -> dict:
    """omega_max and f_2 of the free bar at E (``ancf-petsc modes``, all modes)."""
    out = out_dir / "modes" / f"modes_E{e_key(young)}.h5"
    cmd = cli() + ["modes", str(scene), "--modes", "100000", "--no-table", "--out", str(out),
                   "--set", f"materials.{material}.young={young!r}", "--set", "constraints=[]"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"modes at E = {young:g} failed: {last_line(res.stderr)}")
    f = sorted(json.loads(last_line(res.stdout))["frequency_hz"])
    flexible = [x for x in f if x > 1e-6 * f[-1]]
    return {"omega_max": 2 * math.pi * f[-1], "f_2": flexible[1]}


def step(label: str, freq: dict) -> float | None:
    _, _, rule, c = METHODS[label]
    if rule == "auto":
        return None
    dt = {"first": lambda: c, "stability": lambda: c / freq["omega_max"],
          "accuracy": lambda: 1.0 / (c * freq["f_2"]), "fixed": lambda: c}[rule]()
    return min(dt, DT_MAX)


def integrator_table(label: str, t_end: float, dt: float | None) -> str:
    method, fixed = METHODS[label][0], METHODS[label][1]
    keys = {"method": method, "t_end": t_end, **({} if dt is None else {"dt": dt}), **fixed}
    return "{" + ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}"
                           for k, v in keys.items()) + "}"


def probe_summary(path, probe: str) -> dict:
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        mid = f[f"probes/{probe}"][:]
        pin = f["probes/pin"][:] if "probes/pin" in f else None
    if not np.isfinite(mid).all():
        raise ValueError("non-finite midpoint deformation")
    out = {"transverse_end": float(mid[-1, 0]), "max_abs_transverse": float(abs(mid[:, 0]).max()),
           "axial_end": float(mid[-1, 1]), "max_abs_axial": float(abs(mid[:, 1]).max()),
           "pin_drift": None if pin is None else float(np.hypot(pin[:, 0], pin[:, 1]).max())}
    if out["pin_drift"] is not None and not out["pin_drift"] <= PIN_TOL:
        raise ValueError(f"joint not held: max |r_pin| = {out['pin_drift']:.3g} m > {PIN_TOL:g}")
    return out


def end_values(path, probe: str) -> dict:
    """Tip position and midpoint deformation at the last recorded time."""
    import h5py

    with h5py.File(path, "r") as f:
        return {"t": float(f["time"][-1]), "tip": [float(x) for x in f["probes/tip"][-1]],
                "midpoint": [float(x) for x in f[f"probes/{probe}"][-1]]}


def reference(scene, material, probe, young, t_end, freq, out_dir) -> dict:
    """A converged solution at t_end: fixed-step ts_alpha with rho_inf = 1 (no numerical
    damping) at REF_STEPS steps per period of the second bending mode (at most 1e-5 s), and
    the same at half as many steps; the difference of the two (÷3, second order) estimates
    the reference's own error."""
    runs = {}
    for label, steps in (("fine", REF_STEPS), ("coarse", REF_STEPS / 2)):
        dt = min(1.0 / (steps * freq["f_2"]), 1e-5 * (1 if label == "fine" else 2))
        out = out_dir / f"reference_{label}_E{e_key(young)}.h5"
        table = f'{{method = "ts_alpha", t_end = {t_end!r}, dt = {dt!r}, rho_infinity = 1.0}}'
        cmd = cli() + ["run", str(scene), "--set", f"materials.{material}.young={young!r}",
                       "--set", f"integrator={table}", "--set", "output.every=1000000",
                       "--out", str(out), "--quiet"]
        print(f"E = {e_key(young)} Pa, reference ({label}, dt = {dt:.3g} s) ...",
              file=sys.stderr, flush=True)
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise SystemExit(f"reference run failed: {last_line(res.stderr)}")
        runs[label] = {"dt": dt, **end_values(out, probe),
                       "wall_time_s": json.loads(last_line(res.stdout))["wall_time_s"]}
    fine, coarse = runs["fine"], runs["coarse"]
    est = {k: max(abs(a - b) for a, b in zip(fine[k], coarse[k])) / 3.0
           for k in ("tip", "midpoint")}
    return {**fine, "coarse": coarse, "error_estimate": est}


def errors(path, probe, ref) -> dict:
    """|tip − tip_ref| (Euclidean) and the midpoint deformation errors at t_end."""
    import math

    end = end_values(path, probe)
    return {"tip_error": math.dist(end["tip"], ref["tip"]),
            "transverse_error": abs(end["midpoint"][0] - ref["midpoint"][0]),
            "axial_error": abs(end["midpoint"][1] - ref["midpoint"][1])}


def run_one(scene, material, probe, method, young, t_end, dt, out_dir, timeout) -> dict:
    out = out_dir / f"pendulum_{method}_E{e_key(young)}.h5"
    table = integrator_table(method, t_end, dt)
    cmd = cli() + ["run", str(scene), "--set", f"materials.{material}.young={young!r}",
                   "--set", f"integrator={table}", "--out", str(out), "--quiet"]
    row = {"young": young, "method": method, "dt": dt, "t_end": t_end, "integrator": table,
           "output": str(out), "error": None, **{k: None for k in COUNTERS + DERIVED}}
    t0 = time.perf_counter()
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        row["error"] = f"timeout after {timeout:g} s"
        return row
    finally:
        row["process_s"] = time.perf_counter() - t0
    if res.returncode != 0:
        row["error"] = last_line(res.stderr) or f"exit status {res.returncode}"
        return row
    summary = json.loads(last_line(res.stdout))
    row.update({k: summary.get(k) for k in COUNTERS}, summary=summary)
    try:
        row.update(probe_summary(out, probe))
    except (ValueError, OSError, KeyError) as exc:
        row["error"] = str(exc)
        row["wall_time_s"] = row["cpu_time_s"] = None
    return row


def write_outputs(out_dir, rows, meta) -> None:
    with open(out_dir / "bench_pendulum.json", "w") as f:
        json.dump({**meta, "runs": rows}, f, indent=1)
    fields = ["young", "method", "dt", "t_end", *COUNTERS, *DERIVED, "process_s", "error",
              "integrator", "output"]
    with open(out_dir / "bench_pendulum.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def fmt(v, spec) -> str:
    return "-" if v is None else format(v, spec)


def report(rows, methods, youngs) -> dict:
    """Print the per-run table and the E x method CPU-time matrix; return {E: {m: s}}."""
    print(f"{'E [Pa]':>8} {'method':<21} {'dt [s]':>9} {'CPU [s]':>9} {'steps':>8} "
          f"{'rejected':>8} {'force ev.':>10} {'transverse(t_end)':>18} {'max|transverse|':>16}"
          f" {'tip error':>10} {'transv. err':>11}")
    for r in rows:
        print(f"{e_key(r['young']):>8} {r['method']:<21} {fmt(r['dt'], '9.3g')} "
              f"{fmt(r['cpu_time_s'], '9.3f')} {fmt(r['steps_accepted'], '8d')} "
              f"{fmt(r['steps_rejected'], '8d')} {fmt(r['force_evaluations'], '10d')} "
              f"{fmt(r['transverse_end'], '18.6e')} {fmt(r['max_abs_transverse'], '16.6e')}"
              f" {fmt(r.get('tip_error'), '10.2e')} {fmt(r.get('transverse_error'), '11.2e')}"
              + (f"  FAILED: {r['error']}" if r["error"] else ""))
    seconds = {e_key(y): {m: None for m in methods} for y in youngs}
    for r in rows:
        seconds[e_key(r["young"])][r["method"]] = None if r["error"] else r["cpu_time_s"]
    print("\nCPU time [s] (cpu_time_s of the integration, Fig. 22)")
    print(f"{'E [Pa]':>8} " + " ".join(f"{m:>15}" for m in methods))
    for y, cells in seconds.items():
        print(f"{y:>8} " + " ".join(f"{fmt(cells[m], '15.3f')}" for m in methods))
    return seconds


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", type=pathlib.Path, default=SCENE)
    p.add_argument("--t-end", type=float, default=None, help="simulated time (default 1.0)")
    p.add_argument("--young", type=float, nargs="+", default=None,
                   help=f"Young's moduli (default {' '.join(map(e_key, YOUNG))})")
    p.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(PAPER_METHODS),
                   help="labels of the METHODS table (default: the paper's four)")
    p.add_argument("--reference", action="store_true",
                   help="also compute a converged reference per E (fixed-step ts_alpha, "
                        f"rho_inf = 1, {REF_STEPS} steps per period of the second bending mode, "
                        "checked against half as many) and report each run's error at t_end")
    p.add_argument("--out-dir", type=pathlib.Path, default=ROOT / "results" / "bench_pendulum")
    p.add_argument("--timeout", type=float, default=None, help="seconds per run (default none)")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke test: t_end {QUICK_T_END}, E {' '.join(map(e_key, QUICK_YOUNG))}")
    args = p.parse_args(argv)
    if args.t_end is None:
        args.t_end = QUICK_T_END if args.quick else 1.0
    if args.young is None:
        args.young = list(QUICK_YOUNG if args.quick else YOUNG)
    if args.t_end <= 0 or any(y <= 0 for y in args.young):
        p.error("--t-end and --young must be positive")
    return args


def main(argv=None) -> int:
    args = parse(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    material, probe = scene_names(args.scene)
    meta = {"scene": str(args.scene), "t_end": args.t_end, "command": " ".join(sys.argv),
            "methods": {m: {"method": METHODS[m][0], "settings": METHODS[m][1],
                            "rule": METHODS[m][2], "parameter": METHODS[m][3]}
                        for m in args.methods},
            "dt_max": DT_MAX, "pin_tol": PIN_TOL, "frequencies": {}}
    rows = []
    for young in args.young:
        freq = frequencies(args.scene, material, young, args.out_dir)
        meta["frequencies"][e_key(young)] = freq
        ref = None
        if args.reference:
            ref = reference(args.scene, material, probe, young, args.t_end, freq, args.out_dir)
            meta.setdefault("references", {})[e_key(young)] = ref
        for method in args.methods:
            dt = step(method, freq)
            print(f"E = {e_key(young)} Pa, {method}, dt = "
                  f"{'auto' if dt is None else format(dt, '.3g')} s ...", file=sys.stderr,
                  flush=True)
            row = run_one(args.scene, material, probe, method, young, args.t_end, dt,
                          args.out_dir, args.timeout)
            if ref is not None and row["error"] is None:
                row.update(errors(row["output"], probe, ref))
            rows.append(row)
            write_outputs(args.out_dir, rows, meta)
    seconds = report(rows, args.methods, args.young)
    print(f"\nfull counters: {args.out_dir / 'bench_pendulum.csv'}, "
          f"{args.out_dir / 'bench_pendulum.json'}")
    print(json.dumps(seconds), flush=True)
    return 1 if any(r["error"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
