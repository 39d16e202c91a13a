#!/usr/bin/env python
"""Hard cases that must stay numerically stable, each run with every method that accepts it.

    python scripts/hard_cases.py [--quick] [--cases NAME ...] [--jobs N] [--out-dir DIR]

Every (case, method) is one point of an ``ancf-petsc sweep`` per case (resumable: a rerun
skips complete runs) with ``output.energy = true``, and is classified

* ``ok``: the run completed, no probe or energy value is NaN, the energy residual ``total`` is
  within the case's bound (CASES: a fraction of the case's energy scale, the largest of
  max T, max |U|, max |W_ext|, max |W_c|; for a method with numerical damping, HHT α < 0 or
  ρ∞ < 1, only the energy it creates, max total, is bounded: it removes energy by design),
  the constraint probes hold to 1e-8 and the case's own checks pass (elastica tip against the
  closed form, det J > 0, rigid spin phase, angular momentum kept (``output.momentum``
  recorded for the cases that check it: ANGULAR_MOMENTUM_TOL), no secular growth of the
  residual);
* ``refused: <reason>``: the run stopped with a clear message naming the reason (a step budget
  ``max_steps``, an inversion, an unsupported combination: exit status 1 or 2 without a
  traceback);
* ``failed: <reason>``: a crash (traceback, signal), a NaN, or a wrong answer (a bound or a
  check not met): a defect.

The methods' step budgets (``max_steps``) are set so that a method bounded by h ω_max ≲ 1 on a
stiff case refuses within minutes instead of running for hours; an accuracy-bound method whose
full horizon needs more steps than BUDGET but only minutes gets them in its case's entry. ``--quick`` shortens every
horizon (QUICK_T_END). The last line of standard output is the JSON
``{case: {method: "ok" | "refused: ..." | "failed: ..."}}``; ``hard_cases.json`` in the output
directory also holds every run's measured values. Exit status 1 if anything failed.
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
EX = ROOT / "examples"
CONSTRAINT_TOL = 1e-8
ANGULAR_MOMENTUM_TOL = {"conserving": 1e-8, "other": 1e-3}
"""Bounds of max |L(t) − L(0)| / |L(0)| of a free body (its forces are internal and objective:
L is a first integral of the semi-discrete equations, ancf_petsc.momentum). Generalized-α
with ρ∞ = 1 is the implicit midpoint rule on (e, ė), which keeps quadratic invariants: L to
the Newton tolerance ("conserving"); the multistep methods do not conserve it and drift
with their error tolerance ("other": the case's energy bound, a viscous torque from a
non-objective damping force would stop a 100 rad/s spin within milliseconds).
hard_cases.json holds the measured ``angular_momentum_drift``."""

# --------------------------------------------------------------------------- methods
M = {
    "ts_alpha": {"method": "ts_alpha", "rho_infinity": 0.9},
    "ts_alpha_adaptive": {"method": "ts_alpha", "tol": 1e-6},
    "tlismni_hht_newton": {"method": "tlismni_hht", "alpha": -0.3, "outer": "newton"},
    "tlismni_adams_newton": {"method": "tlismni_adams", "outer": "newton", "order": 2,
                             "error_components": "coordinates", "tol": 1e-6},
    "tlismni_adams": {"method": "tlismni_adams", "tol": 1e-6},
    "tlismni_hht": {"method": "tlismni_hht", "alpha": -0.3},
    "explicit_adams": {"method": "explicit_adams", "tol": 1e-6},
    "static": {"method": "static"},
}
BUDGET = 50000
"""max_steps of every dynamic run: a method that needs more refuses (a step budget)."""


def _spin_sets(omega):
    return ["constraints=[]", "loads=[]", "materials.steel.damping=navier_stokes",
            "materials.steel.viscosity=1e6",
            'initial_velocities=[{body="beam", velocity=[0.0, 0.0, 0.0], '
            f'angular_velocity=[0.0, {omega!r}, 0.0], center=[0.5, 0.0, 0.0]}}]']


def _elastica_sets():
    # L/h = 50 (h = 0.02 m), nu = 0, P = 10 EI / L^2 downward at the tip, 20 elements
    EI = 2.0e11 * 0.02 ** 4 / 12
    return ["bodies.beam.height=0.02", "bodies.beam.width=0.02", "bodies.beam.elements=20",
            f"loads.0.force=[0.0, 0.0, {-10.0 * EI!r}]"]


CASES = {
    # name: (scene, sets, t_end, quick t_end, {method: extra keys}, bound of |total| / scale,
    #        checks)
    "pendulum_2e11": ("planar_pendulum.toml", ["materials.steel.young=2e11"], 1.0, 0.02,
                      {"ts_alpha_adaptive": {}, "ts_alpha": {"dt": 1e-4},
                       "tlismni_hht_newton": {"dt": 1e-4}, "tlismni_adams_newton": {},
                       "explicit_adams": {"dt": 1e-5}, "tlismni_adams": {"dt": 1e-5},
                       "tlismni_hht": {"dt": 4.9e-7}},
                      1e-2, ("pin",)),
    # the accuracy-bound variable steps need ~85000 (TS alpha) and ~110000 (TLISMNI/Adams
    # Newton) steps for 10 s: budgets of minutes; the stiffness-bound functional TLISMNI/Adams
    # and explicit Adams (h ~ 2e-5 and 4e-5 s) keep BUDGET and refuse
    "pendulum_10s": ("planar_pendulum.toml", ["materials.steel.young=2e7"], 10.0, 1.0,
                     {"ts_alpha_adaptive": {"max_steps": 200000},
                      "ts_alpha": {"dt": 1e-3, "rho_infinity": 1.0},
                      "tlismni_hht_newton": {"dt": 1e-3, "alpha": 0.0},
                      "tlismni_adams_newton": {"max_steps": 200000},
                      "tlismni_adams": {"dt": 1e-5},
                      "explicit_adams": {"dt": 1e-5}},
                     1e-3, ("pin", "no_secular_growth")),
    # 160 turns in 10 s: the fixed step needs 100000 steps (~2 ms each here) and TLISMNI/Adams
    # Newton ~155000 (tol 1e-6 at 100 rad/s): budgets of minutes, not hours; the adaptive
    # TS alpha (h ~ 2e-5 s, ~5e5 steps) and explicit Adams (h ~ 1e-6 s) keep BUDGET
    "spinning_beam": ("cantilever_dynamic.toml", _spin_sets(100.0), 10.0, 0.1,
                      {"ts_alpha_adaptive": {},
                       "ts_alpha": {"dt": 1e-4, "rho_infinity": 1.0, "max_steps": 110000},
                       "tlismni_adams_newton": {"max_steps": 200000},
                       "explicit_adams": {"dt": 1e-6}},
                      1e-3, ("no_dissipation", "spin_phase", "angular_momentum")),
    # the tire's step costs ~50 ms here: a budget of 2000 steps (the full horizon needs 1000
    # fixed steps; an adaptive run that needs more refuses within minutes)
    "tire_step": ("tire_pressurization.toml",
                  ['loads.0={type="pressure", body="tire", face="inner", p=620528.0}'], 0.1, 0.01,
                  {"ts_alpha": {"dt": 1e-4, "max_steps": 2000},
                   "ts_alpha_adaptive": {"dt": 1e-5, "max_steps": 2000}},
                  5e-2, ()),
    # the ramp's adaptive run needs ~2010 steps (it refused at t = 0.0998 s with 2000)
    "tire_ramp": ("tire_pressurization.toml", [], 0.1, 0.01,
                  {"ts_alpha": {"dt": 1e-4, "max_steps": 2000},
                   "ts_alpha_adaptive": {"dt": 1e-5, "max_steps": 3000}},
                  5e-2, ()),
    "elastica_k10": ("cantilever_static.toml", _elastica_sets(), 5.0, 5.0,
                     {"static": {"dt": 0.25}}, 1e-2, ("elastica",)),
    "slider_crank_dead_centre": ("slider_crank_flexible.toml", [], 1.2, 0.1,
                                 {"tlismni_adams": {}, "tlismni_adams_newton": {},
                                  "tlismni_hht_newton": {"dt": 1e-4},
                                  "ts_alpha_adaptive": {}},
                                 1e-2, ("slider_on_line",)),
}
for _law in ("neo_hookean", "mooney_rivlin"):
    for _form in ("paper", "isochoric"):
        CASES[f"rubber_{_law}_{_form}"] = (
            "pendulum_moving_base.toml",
            [f"bodies.pendulum.material={_law}", f"materials.{_law}.form={_form}",
             f"materials.{_law}.k=1e9"], 1.0, 0.02,
            # 1 s: the fixed steps need 100000 (~1 ms each here), the adaptive TS alpha ~53000
            # (paper forms); TLISMNI/Adams Newton ~144000 (isochoric) and ~930000 (paper
            # forms, whose volumetric vibration at C = I it resolves: about an hour here,
            # it keeps BUDGET and refuses)
            {"ts_alpha": {"dt": 1e-5, "rho_infinity": 1.0, "max_steps": 110000},
             "ts_alpha_adaptive": {"dt": 1e-6, "max_steps": 200000},
             "tlismni_adams_newton": {"dt": 1e-6, **({"max_steps": 200000}
                                                     if _form == "isochoric" else {})},
             "tlismni_hht_newton": {"dt": 1e-5, "max_steps": 110000}},
            5e-2, ("det_J",))


# --------------------------------------------------------------------------- checks
def elastica_tip(k: float = 10.0) -> tuple[float, float]:
    """(horizontal, vertical) tip displacement / L of the inextensible elastica under a tip
    load with PL²/EI = k: θ'' = −k cos θ (s ∈ [0, 1]), θ(0) = 0, θ'(1) = 0 (scipy)."""
    import numpy as np
    from scipy.integrate import solve_bvp

    s = np.linspace(0.0, 1.0, 201)
    guess = np.vstack([0.5 * np.pi * s * (2 - s), 0.5 * np.pi * 2 * (1 - s)])
    sol = solve_bvp(lambda s, y: np.vstack([y[1], -k * np.cos(y[0])]),
                    lambda a, b: np.array([a[0], b[1]]), s, guess, tol=1e-10)
    th = sol.sol(np.linspace(0, 1, 4001))[0]
    x = np.trapezoid(np.cos(th), dx=1 / 4000)
    y = np.trapezoid(np.sin(th), dx=1 / 4000)
    return 1.0 - x, y


def dissipative(keys: dict) -> bool:
    """A method with numerical damping (HHT α < 0, generalized-α ρ∞ < 1): its energy residual
    is negative by design, so only the energy it creates is bounded."""
    if keys["method"] == "tlismni_hht":
        return keys.get("alpha", -0.3) < 0.0
    if keys["method"] == "ts_alpha":
        return keys.get("rho_infinity", 1.0) < 1.0
    return False


def conserving(keys: dict) -> bool:
    """Generalized-α with ρ∞ = 1 (α_m = α_f = ½, γ = ½, β = ¼): the implicit midpoint rule on
    (e, ė), which keeps the angular momentum of a free body exactly (to the Newton
    tolerance)."""
    return keys["method"] == "ts_alpha" and keys.get("rho_infinity", 1.0) == 1.0


def check(case: str, h5: str, bound, checks, damped=False, keeps_l=False) -> tuple[str, dict]:
    """("ok" or "failed: <why>", measured values) of one complete run; ``damped``: only the
    positive part of the energy residual is bounded (numerical dissipation is allowed);
    ``keeps_l``: the method conserves angular momentum (:func:`conserving`)."""
    import h5py
    import numpy as np

    with h5py.File(h5, "r") as f:
        t = f["time"][:]
        probes = {k: f["probes"][k][:] for k in f["probes"]}
        e = {k: f["energy"][k][:] for k in f["energy"]} if "energy" in f else {}
        mom = {k: f["momentum"][k][:] for k in f["momentum"]} if "momentum" in f else {}
    vals = {"t_end": float(t[-1]), "rows": int(len(t))}
    bad = [k for k, v in {**probes, **e, **mom}.items() if not np.isfinite(v).all()]
    if bad:
        return f"failed: NaN in {bad}", vals
    if e:
        scale = max(e["kinetic"].max(), abs(e["strain"]).max(), abs(e["external_work"]).max(),
                    abs(e["constraint_work"]).max(), 1e-300)
        vals.update(energy_scale=float(scale), total_max=float(abs(e["total"]).max()),
                    total_end=float(e["total"][-1]), dissipated=float(e["dissipated"][-1]))
        vals["total_min"] = float(e["total"].min())
        worst = e["total"].max() if damped else abs(e["total"]).max()
        if bound is not None and worst > bound * scale:
            what = "max total" if damped else "max |total|"
            return (f"failed: energy residual {what} = {worst:.3g} J > "
                    f"{bound:g} x {scale:.3g} J"), vals
    for c in checks:
        if c == "pin":
            p = probes["pin"]
            drift = float(np.sqrt(((p - p[0]) ** 2).sum(axis=1)).max())
            vals["pin_drift"] = drift
            if drift > CONSTRAINT_TOL:
                return f"failed: pin drift {drift:.3g} m > {CONSTRAINT_TOL:g}", vals
        elif c == "slider_on_line":
            dev = float(abs(probes["slider"][:, 1]).max())
            vals["slider_off_line"] = dev
            if dev > CONSTRAINT_TOL:
                return f"failed: slider off its line by {dev:.3g} m > {CONSTRAINT_TOL:g}", vals
        elif c == "det_J":
            vals["det_J_min"] = float(probes["det_J"].min())
            if probes["det_J"].min() <= 0:
                return f"failed: det J = {probes['det_J'].min():.3g} <= 0 (inversion)", vals
        elif c == "no_secular_growth":
            tot = e["total"]
            n = len(tot)
            first, last = abs(tot[: n // 2]).max(), abs(tot[n // 2:]).max()
            vals.update(total_first_half=float(first), total_second_half=float(last))
            if last > 2.0 * first + 1e-9 * vals["energy_scale"]:
                return (f"failed: energy residual grows: {first:.3g} J (first half), "
                        f"{last:.3g} J (second)"), vals
        elif c == "no_dissipation":
            frac = e["dissipated"][-1] / e["kinetic"][0]
            vals["dissipated_fraction"] = float(frac)
            if frac > 1e-4:
                return f"failed: rigid spin dissipated {frac:.3g} of T", vals
        elif c == "angular_momentum":
            if "angular" not in mom:
                return "failed: no /momentum/angular in the result", vals
            L = mom["angular"]
            drift = float(np.linalg.norm(L - L[0], axis=1).max() / np.linalg.norm(L[0]))
            vals.update(angular_momentum_0=[float(c) for c in L[0]],
                        angular_momentum_drift=drift)
            tol = ANGULAR_MOMENTUM_TOL["conserving" if keeps_l else "other"]
            vals["angular_momentum_bound"] = tol
            if drift > tol:
                return (f"failed: angular momentum drifts by {drift:.3g} of |L(0)| > "
                        f"{tol:g}"), vals
        elif c == "spin_phase":
            tip = probes["tip"]
            ang = np.unwrap(np.arctan2(-tip[:, 2], tip[:, 0] - 0.5))
            err = float(abs((ang[-1] - ang[0]) - 100.0 * (t[-1] - t[0])))
            vals["spin_phase_error_rad"] = err
            if err > 1e-3 * max(1.0, 100.0 * t[-1]):
                return f"failed: spin phase off by {err:.3g} rad", vals
        elif c == "elastica":
            ux, uz = elastica_tip(10.0)
            tip = probes["tip"][-1]
            got = (1.0 - tip[0], -tip[2])
            vals.update(elastica=[ux, uz], tip=[float(got[0]), float(got[1])])
            if abs(got[0] - ux) > 0.01 * ux or abs(got[1] - uz) > 0.01 * uz:
                return (f"failed: tip ({got[0]:.4f}, {got[1]:.4f}) L, elastica "
                        f"({ux:.4f}, {uz:.4f}) L"), vals
    return "ok", vals


def classify(point: dict) -> str | None:
    """"refused: ..." / "failed: ..." for a run that did not complete (None if complete)."""
    if point["status"] == "complete":
        return None
    reason = (point.get("summary") or {}).get("reason") or point.get("reason") or ""
    log = ""
    try:
        log = pathlib.Path(point["log"]).read_text()
    except (OSError, KeyError, TypeError):
        pass
    if "Traceback" in log or point.get("exit_status") not in (1, 2):
        return f"failed: crashed (exit {point.get('exit_status')}): {reason or log[-300:]}"
    return f"refused: {reason or log.strip().splitlines()[-1] if log.strip() else reason}"


def run_case(name, quick, out, jobs) -> dict:
    scene, sets, t_end, t_quick, methods, bound, checks = CASES[name]
    t_end = t_quick if quick else t_end
    labels = list(methods)
    tables, damped, keeps_l = [], {}, {}
    for lb in labels:
        keys = {**M[lb], "t_end": t_end, **methods[lb]}
        if lb != "static":
            keys.setdefault("max_steps", BUDGET)
        damped[lb] = dissipative(keys)
        keeps_l[lb] = conserving(keys)
        tables.append("{" + ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}"
                                      for k, v in keys.items()) + "}")
    d = out / name
    cmd = [sys.executable, "-m", "ancf_petsc", "sweep", str(EX / scene), "--vary",
           "integrator=" + ",".join(tables), "--out", str(d), "--jobs", str(jobs),
           "--set", "output.energy=true"]
    if "angular_momentum" in checks:
        cmd += ["--set", "output.momentum=true"]
    for s in sets:
        cmd += ["--set", s]
    res = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if res.returncode == 2:
        return {"verdicts": {lb: "failed: the sweep refused the case's input (exit 2)"
                             for lb in labels}, "measured": {}, "t_end": t_end, "bound": bound}
    points = json.loads((d / "summary.json").read_text())["points"]
    verdicts, measured = {}, {}
    for lb, pt in zip(labels, points):
        rec = json.loads((d / "points" / f"p{pt['index']:04d}.json").read_text())
        pt = {**pt, "exit_status": rec.get("exit_status"),
              "log": str(d / "points" / f"p{pt['index']:04d}.log")}
        v = classify(pt)
        if v is None:
            v, vals = check(name, pt["result"], bound, checks, damped[lb], keeps_l[lb])
            vals["cpu_s"] = pt["summary"].get("cpu_time_s")
            vals["steps"] = pt["summary"].get("steps_accepted")
            measured[lb] = vals
        verdicts[lb] = v
        print(f"hard_cases: {name:32s} {lb:22s} {v}", file=sys.stderr, flush=True)
    return {"verdicts": verdicts, "measured": measured, "t_end": t_end, "bound": bound}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="short horizons (QUICK t_end)")
    p.add_argument("--cases", nargs="+", choices=list(CASES))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out-dir", default=str(ROOT / "results" / "hard_cases"))
    args = p.parse_args(argv)
    out = pathlib.Path(args.out_dir) / ("quick" if args.quick else "full")
    out.mkdir(parents=True, exist_ok=True)
    results = {c: run_case(c, args.quick, out, args.jobs) for c in (args.cases or CASES)}
    (out / "hard_cases.json").write_text(json.dumps(results, indent=1))
    verdicts = {c: r["verdicts"] for c, r in results.items()}
    print(json.dumps(verdicts), flush=True)
    return 1 if any(v.startswith("failed") for r in verdicts.values() for v in r.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
