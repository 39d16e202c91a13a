"""The paper's examples, one function per section: runs, figures, CPU tables, measured claims.

Every function takes a :class:`Context` and returns ``{"figures": [...], "tables": [...],
"claims": {...}}``; ``claims`` holds the numbers docs/paper_results.md quotes. Time spans and
method settings are in :data:`SPANS` and :data:`METHODS` (``quick`` spans keep
``reproduce_paper.sh --quick`` short; the full spans are the documented protocol).
"""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys
from dataclasses import dataclass, field

import numpy as np

from . import plots
from .cpu_over_young import cpu_over_young
from .runner import ROOT, Runner, integrator

# (full, quick) simulated time of each group of runs [s]
SPANS = {
    "8.2_fig": (1.0, 0.05), "8.2_cpu": (0.1, 0.002),
    "8.3_fig": (0.3, 0.05), "8.3_cpu": (0.002, 0.0001),
    "8.4_fig20": (0.01, 0.002), "8.4_fig21": (0.02, 0.003),
    "8.5_fig": (1.0, 0.02), "8.5_damped": (0.2, 0.005),
    "fig22": (0.01, 0.005), "fig27": (0.02, 0.005),
}

TOL = 1e-6                  # TLISMNI/Adams and explicit Adams error tolerance (as in §8.4)
HHT_C = 0.5                 # TLISMNI/HHT: dt = HHT_C / omega_max (outer-loop convergence)
TS_FILTER = {"rho_infinity": 0.54, "steps_per_period": 20}   # TS alpha as a filter (HHT α = −0.3)
TS_TOL = 1e-5               # adaptive TS alpha (issue 10): local error on the node positions [m]
TS_TOL_FINE = 1e-6          # §8.2 over the figure span: tight enough that the error estimate
                            # sees the undamped cross-section vibration (docs/paper_results.md)

METHODS = ("ts_alpha", "tlismni_adams", "explicit_adams", "tlismni_hht")
CPU_METHODS = METHODS + ("ts_alpha_adaptive",)
"""The damped-vs-undamped CPU tables add adaptive TS alpha: with error control, damping that
removes the high-frequency content lets the step grow (the paper's claim needs a step that
can)."""


@dataclass
class Context:
    runner: Runner
    quick: bool
    out: pathlib.Path
    log: object = print
    omega: dict = field(default_factory=dict)   # cached omega_max per (scene, sets)
    spans: dict = field(default_factory=dict)   # --span overrides {key: seconds}

    def span(self, key):
        return self.spans.get(key, SPANS[key][1 if self.quick else 0])

    def omega_max(self, scene, sets=()):
        key = (scene, tuple(sets))
        if key not in self.omega:
            row = self.runner.modes(f"{scene}_{len(self.omega)}", scene, sets)
            self.omega[key] = row.get("omega_max")
        return self.omega[key]


def label(method, damping, extra=""):
    return f"{plots.METHOD_NAMES.get(method, method)}, {damping}" + (f", {extra}" if extra else "")


def ok(row):
    return row["output"] if row["error"] is None else None


def method_table(ctx, method, t_end, scene, sets=(), ts_dt=None):
    """(integrator override, description) of a method with the reproduction's settings."""
    if method == "ts_alpha":
        return integrator("ts_alpha", t_end, ts_dt, rho_infinity=1.0), f"dt = {ts_dt:g} s"
    if method == "ts_alpha_adaptive":
        return (integrator("ts_alpha", t_end, None, rho_infinity=1.0, tol=TS_TOL),
                f"tol = {TS_TOL:g} m")
    if method in ("tlismni_adams", "explicit_adams"):
        return integrator(method, t_end, 1e-6, tol=TOL), f"tol = {TOL:g}"
    w = ctx.omega_max(scene, sets)
    dt = HHT_C / w if w else 1e-6
    return integrator("tlismni_hht", t_end, dt, alpha=-0.3), f"α = −0.3, dt = {dt:.2g} s"


def cpu_table(ctx, name, title, scene, variants, t_end, ts_dt, methods=CPU_METHODS):
    """Every method × every damping variant over ``t_end``: CPU (process CPU time of the
    integration), steps, force evaluations, and damped / undamped per method. Writes
    ``<name>.md`` and ``<name>.json``; returns (path, rows)."""
    rows = []
    for method in methods:
        for vname, (vscene, vsets) in variants.items():
            integ, desc = method_table(ctx, method, t_end, vscene, vsets, ts_dt)
            r = ctx.runner.run(f"{name}_{method}_{vname}", vscene,
                               list(vsets) + [f"integrator={integ}"])
            rows.append({"method": method, "variant": vname, "settings": desc,
                         **{k: r.get(k) for k in ("cpu_time_s", "wall_time_s", "steps_accepted",
                                                  "steps_rejected", "force_evaluations",
                                                  "step_size_max", "error")}})
    names = list(variants)
    lines = [f"### {title}", "",
             f"Simulated time {t_end:g} s; CPU = process CPU time of the integration. "
             "Ratio = " + f"{names[1]} / {names[0]}.", "",
             "| method | settings | " + " | ".join(f"CPU {v} [s] | steps {v}" for v in names)
             + " | ratio |", "|---" * (3 + 2 * len(names)) + "|"]
    for method in methods:
        rr = [r for r in rows if r["method"] == method]
        cells = []
        for r in rr:
            cells += ([f"failed: {r['error']}", "-"] if r["error"] else
                      [f"{r['cpu_time_s']:.3g}", f"{r['steps_accepted']}"])
        ratio = ("-" if any(r["error"] for r in rr) else
                 f"{rr[1]['cpu_time_s'] / rr[0]['cpu_time_s']:.2f}")
        lines.append(f"| {plots.METHOD_NAMES[method]} | {rr[0]['settings']} | "
                     + " | ".join(cells) + f" | {ratio} |")
    path = ctx.out / f"{name}.md"
    path.write_text("\n".join(lines) + "\n")
    (ctx.out / f"{name}.json").write_text(json.dumps(rows, indent=1))
    return str(path), rows


def _ratios(rows):
    out = {}
    for m in {r["method"] for r in rows}:
        rr = [r for r in rows if r["method"] == m]
        if not any(r["error"] for r in rr):
            out[m] = rr[1]["cpu_time_s"] / rr[0]["cpu_time_s"]
    return out


# --------------------------------------------------------------------------- §5.2
def rod(ctx):
    """§5.2 (Fig. 6): the mass at the end of a viscoelastic rod vs the mass–spring–damper."""
    r = ctx.runner.run("rod", "rod_verification")
    claims, figs = {}, []
    if r["error"] is None:
        t, x = plots.probe(r["output"], "mass", "x", offset=-0.1)
        k, m, v0 = 5e3, 1.0, 0.01
        lines = []
        for c, what in ((0.5, "c = EAγ/L = 0.5 N s/m (paper)"),
                        (0.454, "c = 2μA(1+2ν²)/L = 0.454 N s/m")):
            z, wn = c / (2 * math.sqrt(k * m)), math.sqrt(k / m)
            wd = wn * math.sqrt(1 - z * z)
            lines.append((t, v0 / wd * np.exp(-z * wn * t) * np.sin(wd * t),
                          f"mass–spring–damper, {what}"))
        up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
        tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
        claims["frequency_hz"] = 1.0 / float(np.diff(tc).mean())
        claims["analytic_frequency_hz"] = math.sqrt(k / m) / (2 * math.pi)
        # envelope: the decay rate of the positive peaks, fitted as exp(−s t); the
        # mass–spring–damper's s = c / 2m
        pk = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0)) + 1
        if len(pk) >= 2:
            claims["envelope_decay_per_s"] = float(-np.polyfit(t[pk], np.log(x[pk]), 1)[0])
            claims["peaks"] = int(len(pk))
        claims["analytic_decay_per_s"] = {"c = 0.5 (paper)": 0.5 / (2 * m),
                                          "c = 0.454 (Navier–Stokes)": 0.454 / (2 * m)}
        figs.append(plots.time_plot(
            ctx.out / "fig06_rod.png",
            [{"file": r["output"], "probe": "mass", "column": "x", "offset": -0.1,
              "label": label("ts_alpha", "Navier–Stokes μ = 192.3 Pa s", "dt = 5e-4 s")}],
            "x-displacement of the mass [m]", "Fig. 6: mass with viscoelastic rod (§5.2)",
            "One fully parameterized beam3d element, 1 kg end mass (not given in the paper). "
            "Navier–Stokes with μ = Gγ acts on the lateral contraction rates too: the "
            "equivalent damping is 0.454 N s/m (grey dashed), not the paper's 0.5.", lines=lines))
    return {"figures": figs, "tables": [], "claims": claims}


# --------------------------------------------------------------------------- §8.1
def cantilever(ctx):
    """§8.1 (Figs. 10, 11): scripts/reproduce_cantilever.sh."""
    out = ctx.out / "cantilever"
    venv = pathlib.Path(sys.executable).parents[1]
    res = subprocess.run(["bash", str(ROOT / "scripts" / "reproduce_cantilever.sh"), str(out)],
                         capture_output=True, text=True, cwd=ROOT,
                         env={**__import__("os").environ, "ANCF_VENV": str(venv)})
    claims = {"error": None if res.returncode == 0 else res.stderr.strip()[-500:]}
    figs = []
    if res.returncode == 0:
        import h5py

        for name in ("static", "quasi_static", "damped", "undamped"):
            with h5py.File(out / f"{name}.h5") as f:
                z = -f["probes/tip"][:, 2]
                t = f["time"][:]
                late = t > t[-1] - 0.1 * t[-1]
                claims[name] = {"final_m": float(z[-1]), "late_mean_m": float(z[late].mean()),
                                "late_ptp_m": float(np.ptp(z[late])),
                                "cpu_time_s": float(f.attrs["cpu_time_s"])}
        figs = [str(out / "fig10_quasi_static.png"), str(out / "fig11_dynamic.png")]
    return {"figures": figs, "tables": [], "claims": claims}


# --------------------------------------------------------------------------- §8.2
PHI, K = 2.0e6, 1.0e9


def pendulum_moving_base(ctx):
    """§8.2 (Figs. 13–15, CPU damped vs undamped)."""
    T = ctx.span("8.2_fig")
    ts = "TS alpha ρ∞ = 1, dt = 1e-5 s"
    runs = {}
    for law, sets in (("nh", []), ("mr", ["bodies.pendulum.material=mooney_rivlin"])):
        for damp, scene in (("damped", "pendulum_moving_base"),
                            ("undamped", "pendulum_moving_base_undamped")):
            runs[law, damp] = ctx.runner.run(f"p82_{law}_{damp}", scene,
                                             sets + [f"integrator.t_end={T}"])
    names = {"nh": "neo-Hookean", "mr": "Mooney–Rivlin"}
    damping = {"damped": "damped μ = 10 Pa s", "undamped": "undamped"}
    figs = [plots.time_plot(
        ctx.out / "fig13_tip_vertical.png",
        [{"file": ok(runs[k]), "probe": "tip", "column": "z",
          "label": f"{names[k[0]]}, {damping[k[1]]} ({ts})"} for k in runs],
        "vertical position of the tip [m]",
        "Fig. 13: pendulum with moving base, tip vertical position (§8.2)",
        "Paper form of eq. 16 for both laws (phi = 2(mu10 + mu01)); 4 beam3d elements; base "
        "X = -0.02 sin(2 pi t) m along x.")]
    caption14 = ("det J at the tip node, neo-Hookean (paper form: S = phi I at C = I, so det J "
                 f"oscillates about 1 - phi/k = {1 - PHI / K:g}). The oscillation is the "
                 "14.6 kHz cross-section mode: with fixed-step TS alpha it needs dt <= 1e-5 s; "
                 "at dt = 1e-4 s the mode is not resolved and the viscous stress damps it far "
                 "too slowly.")
    figs.append(plots.time_plot(
        ctx.out / "fig14_det_J.png",
        [{"file": ok(runs["nh", d]), "probe": "det_J", "label": f"neo-Hookean, {damping[d]} ({ts})"}
         for d in ("undamped", "damped")],
        "det J at the tip [-]", "Fig. 14: determinant of the position-vector gradients (§8.2)",
        caption14, reference=(1 - PHI / K, "1 - φ/k"), xlim=(0, min(T, 0.1))))
    figs.append(plots.time_plot(
        ctx.out / "fig15_r_y.png",
        [{"file": ok(runs["mr", d]), "probe": "r_y", "label": f"Mooney–Rivlin, {damping[d]} ({ts})"}
         for d in ("undamped", "damped")],
        "|r_y| at the tip [-]", "Fig. 15: norm of the gradient r_y at the tip (§8.2)",
        "Mooney–Rivlin, paper form of eq. 16; the cross-section gradient oscillates with the "
        "cross-section modes (459 Hz and 14.6 kHz: ancf-petsc modes).", xlim=(0, min(T, 0.1))))
    claims = {"t_end": T}
    for (law, damp), r in runs.items():
        if r["error"]:
            continue
        c = claims.setdefault(f"{law}_{damp}", {"cpu_time_s": r["cpu_time_s"]})
        for probe in ("det_J", "r_y"):
            for a, b in ((0.0, 0.02), (0.06, 0.08), (T - 0.02, T)):
                mean, ptp = plots.window_stats(r["output"], probe, 0, a, b)
                c[f"{probe}_{a:g}_{b:g}"] = {"mean": mean, "ptp": ptp}
        c["tip_z_end"] = float(plots.probe(r["output"], "tip", "z")[1][-1])
    for law in ("nh", "mr"):
        if not any(runs[law, d]["error"] for d in ("damped", "undamped")):
            zd = plots.probe(runs[law, "damped"]["output"], "tip", "z")[1]
            zu = plots.probe(runs[law, "undamped"]["output"], "tip", "z")[1]
            n = min(len(zd), len(zu))
            claims[f"{law}_tip_max_difference_m"] = float(np.abs(zd[:n] - zu[:n]).max())
            claims[f"{law}_tip_range_m"] = float(np.ptp(zu))
    tcpu = ctx.span("8.2_cpu")
    table, rows = cpu_table(
        ctx, "cpu_8_2", "§8.2 pendulum with moving base, neo-Hookean (paper form): CPU undamped "
        "vs damped (μ = 10 Pa s)", "pendulum_moving_base",
        {"undamped": ("pendulum_moving_base_undamped", ()),
         "damped": ("pendulum_moving_base", ())}, tcpu, 1e-5)
    claims["cpu_ratio_damped_undamped"] = _ratios(rows)
    claims["adaptive_fine"] = _adaptive_pair(
        ctx, "p82_adaptive", T, table,
        {"undamped": "pendulum_moving_base_undamped", "damped": "pendulum_moving_base"})
    return {"figures": figs, "tables": [table], "claims": claims}


def _adaptive_pair(ctx, prefix, T, table, scenes, tol=TS_TOL_FINE):
    """Adaptive TS alpha at ``tol`` over the figure span T, undamped and damped: where the
    error control follows the high-frequency vibration that damping removes. Appends a line
    to the CPU table ``table``; returns {variant: {cpu_time_s, steps_accepted, ...}, ratio}."""
    out = {}
    integ = integrator("ts_alpha", T, None, rho_infinity=1.0, tol=tol)
    for v, scene in scenes.items():
        r = ctx.runner.run(f"{prefix}_{v}", scene, [f"integrator={integ}"])
        out[v] = {k: r.get(k) for k in ("cpu_time_s", "steps_accepted", "steps_rejected",
                                        "error")}
    u, d = out["undamped"], out["damped"]
    if not (u["error"] or d["error"]):
        out["ratio"] = d["cpu_time_s"] / u["cpu_time_s"]

    def cell(r):
        return (f"failed: {r['error']} | -" if r["error"] else
                f"{r['cpu_time_s']:.3g} | {r['steps_accepted']}")

    ratio = f"{out['ratio']:.2f}" if "ratio" in out else "-"
    with open(table, "a") as f:
        f.write(f"\nOver the figure span {T:g} s, adaptive TS alpha at tol = {tol:g} m:\n\n"
                "| method | settings | CPU undamped [s] | steps undamped | CPU damped [s] | "
                "steps damped | ratio |\n|---|---|---|---|---|---|---|\n"
                f"| TS alpha (adaptive) | tol = {tol:g} m | {cell(u)} | {cell(d)} | {ratio} |\n")
    return out


# --------------------------------------------------------------------------- §8.3
def tire(ctx):
    """§8.3 (Fig. 17, CPU damped vs undamped, mesh convergence)."""
    T = ctx.span("8.3_fig")
    runs = {d: ctx.runner.run(f"p83_{d}", s, [f"integrator.t_end={T}"])
            for d, s in (("damped", "tire_pressurization"),
                         ("undamped", "tire_pressurization_undamped"))}
    conv_dir = ctx.out / "tire_convergence"
    meshes = ["12x2", "24x4", "48x8"] + ([] if ctx.quick else ["96x16"])
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "tire_convergence.py"),
                          "--divisions", *meshes, "--out-dir", str(conv_dir)],
                         capture_output=True, text=True, cwd=ROOT)
    conv = json.loads(res.stdout.strip().splitlines()[-1]) if res.stdout.strip() else {}
    static = conv.get("12x2")
    ts = "TS alpha ρ∞ = 1, dt = 1e-4 s"
    figs = [plots.time_plot(
        ctx.out / "fig17_tire_radial.png",
        [{"file": ok(runs[d]), "probe": "node1", "scale": 1e3,
          "label": f"{d}{' μ = 1000 Pa s' if d == 'damped' else ''} ({ts})"}
         for d in ("undamped", "damped")],
        "radial deformation of node 1 [mm]", "Fig. 17: tire pressurization, node 1 (§8.3)",
        "11R22.5, 24 plates (12 around x 2 across), thickness 0.01 m (our choice), 90 psi "
        "follower pressure ramped by eq. 23 over 0.01 s, rim fixed (reference node, beads "
        "attached). Node 1 = crown node at +x. Dashed: static solution of the same mesh.",
        reference=None if static is None else (static * 1e3, "static (same mesh)"))]
    conv_md = ctx.out / "tire_convergence.md"
    lines = ["### §8.3 tire: static crown radial growth under 90 psi over meshes", "",
             "`python scripts/tire_convergence.py --divisions " + " ".join(meshes) + "`", "",
             "| mesh (around x across) | plates | growth [mm] |", "|---|---|---|"]
    for m, g in conv.items():
        n1, n2 = (int(v) for v in m.split("x"))
        lines.append(f"| {m} | {n1 * n2} | {'failed' if g is None else f'{g * 1e3:.2f}'} |")
    conv_md.write_text("\n".join(lines) + "\n")
    claims = {"t_end": T, "static_growth_m": static, "convergence_m": conv}
    for d, r in runs.items():
        if r["error"] is None and static:
            t, y = plots.probe(r["output"], "node1")
            late = t >= T - 0.02
            claims[d] = {"late_max_deviation_rel": float(np.abs(y[late] - static).max() / static),
                         "late_mean_m": float(y[late].mean()), "cpu_time_s": r["cpu_time_s"]}
    table, rows = cpu_table(
        ctx, "cpu_8_3", "§8.3 tire pressurization: CPU undamped vs damped (μ = 1000 Pa s)",
        "tire_pressurization", {"undamped": ("tire_pressurization_undamped", ()),
                                "damped": ("tire_pressurization", ())},
        ctx.span("8.3_cpu"), 1e-4)
    claims["cpu_ratio_damped_undamped"] = _ratios(rows)
    return {"figures": figs, "tables": [table, str(conv_md)], "claims": claims}


# --------------------------------------------------------------------------- §8.4, §8.5
def _comparison_runs(ctx, prefix, scene, material, T, viscosity, filter_dt, T_damped=None,
                     ts_dt=None):
    """The runs of Figs. 20/21 (§8.4) and 24–26 (§8.5) over T: explicit Adams, TLISMNI/Adams,
    TLISMNI/HHT, TLISMNI/Adams with Navier–Stokes damping (over ``T_damped``, default T: its
    step can be bounded by the viscous eigenvalues), at a large step ``filter_dt`` (where
    α = −0.3 filters) TLISMNI/HHT with the Newton outer loop (issue 10, not bounded by
    ω_max) and TS alpha with ρ∞ = 0.54 (the same high-frequency dissipation), and, with
    ``ts_dt``, the damped solution by TS alpha (ρ∞ = 1) over T."""
    damped = [f"materials.{material}.damping=navier_stokes",
              f"materials.{material}.viscosity={viscosity!r}"]
    runs, desc = {}, {}
    for key, method, extra, span in (("explicit", "explicit_adams", [], T),
                                     ("adams", "tlismni_adams", [], T),
                                     ("hht", "tlismni_hht", [], T),
                                     ("adams_damped", "tlismni_adams", damped, T_damped or T)):
        integ, d = method_table(ctx, method, span, scene)
        runs[key] = ctx.runner.run(f"{prefix}_{key}", scene, extra + [f"integrator={integ}"])
        desc[key] = d + ("" if span == T else f", to {span:g} s")
    integ = integrator("tlismni_hht", T, filter_dt, alpha=-0.3, outer="newton")
    runs["hht_newton"] = ctx.runner.run(f"{prefix}_hht_newton", scene, [f"integrator={integ}"])
    desc["hht_newton"] = f"α = −0.3, Newton outer loop, dt = {filter_dt:g} s"
    integ = integrator("ts_alpha", T, filter_dt, rho_infinity=TS_FILTER["rho_infinity"])
    runs["ts_filter"] = ctx.runner.run(f"{prefix}_ts_filter", scene, [f"integrator={integ}"])
    desc["ts_filter"] = f"ρ∞ = 0.54, dt = {filter_dt:g} s"
    if ts_dt is not None:
        integ = integrator("ts_alpha", T, ts_dt, rho_infinity=1.0)
        runs["ts_damped"] = ctx.runner.run(f"{prefix}_ts_damped", scene,
                                           damped + [f"integrator={integ}"])
        desc["ts_damped"] = f"ρ∞ = 1, dt = {ts_dt:g} s"
    return runs, desc


def _agreement(a, b, probe="midpoint", column=0):
    """max |a − b| / max |b| of a probe column, on b's times (a interpolated)."""
    ta, ya = plots.probe(a, probe, column)
    tb, yb = plots.probe(b, probe, column)
    m = tb <= ta[-1]
    return float(np.abs(np.interp(tb[m], ta, ya) - yb[m]).max() / np.abs(yb).max())


def _late_ptp(path, t0, probe="midpoint", column=0):
    """Peak-to-peak of a probe column over t >= t0 (None if the run ends before t0)."""
    t, y = plots.probe(path, probe, column)
    late = y[t >= t0]
    return float(np.ptp(late)) if late.size else None


def oscillation(path, period, t0=0.0, probe="midpoint", column=0, dt=None):
    """RMS of a probe column about its moving average over one ``period`` (the amplitude of
    the vibration at that period and faster, without the slow motion), over t ≥ t0 + period/2
    to the end − period/2; on a uniform resampling of the record (at its smallest step, or at
    ``dt``: a long record of tiny steps would give an array of billions)."""
    t, y = plots.probe(path, probe, column)
    if dt is not None:
        n = max(int(round(period / dt)), 2)
    else:
        n = max(int(round(period / np.diff(t).min())), 2) if len(t) > 2 else 2
    tu = np.linspace(t[0], t[-1], max(len(t) if dt is None else 2,
                                      int((t[-1] - t[0]) / period * n) + 1))
    yu = np.interp(tu, t, y)
    w = max(int(round(period / (tu[1] - tu[0]))), 1)
    if w >= len(tu) or len(t) < 4:
        return None
    avg = np.convolve(yu, np.ones(w) / w, mode="valid")
    mid = tu[(w - 1) // 2: (w - 1) // 2 + len(avg)]
    keep = mid >= t0 + period / 2
    return float(np.sqrt(np.mean((yu[(w - 1) // 2: (w - 1) // 2 + len(avg)] - avg)[keep] ** 2)))


def planar_pendulum(ctx):
    """§8.4 (Figs. 20, 21; damped TLISMNI/Adams CPU) at the paper's E = 2e11 Pa."""
    T = ctx.span("8.4_fig21")
    runs, desc = _comparison_runs(ctx, "p84", "planar_pendulum", "steel", T, 2e5, 2.5e-4)
    L = {"explicit": label("explicit_adams", "undamped", desc["explicit"]),
         "adams": label("tlismni_adams", "undamped", desc["adams"]),
         "hht": label("tlismni_hht", "undamped", desc["hht"]),
         "hht_newton": label("tlismni_hht", "undamped", desc["hht_newton"]),
         "adams_damped": label("tlismni_adams", "damped μ = 2e5 Pa s", desc["adams_damped"]),
         "ts_filter": label("ts_alpha", "undamped", desc["ts_filter"])}
    mid = lambda k: {"file": ok(runs[k]), "probe": "midpoint", "column": "transverse",  # noqa
                     "label": L[k]}
    t20 = ctx.span("8.4_fig20")
    figs = [plots.time_plot(ctx.out / "fig20_pendulum_short.png", [mid("explicit"), mid("adams")],
                            "midpoint transverse deformation [m]",
                            "Fig. 20: planar pendulum, short interval (§8.4, E = 2e11 Pa)",
                            "8 beam2d elements, Hooke plane stress; Fig. 19 definition.",
                            xlim=(0, t20)),
            plots.time_plot(ctx.out / "fig21_pendulum.png",
                            [mid("hht"), mid("hht_newton"), mid("adams"), mid("adams_damped"),
                             mid("ts_filter")],
                            "midpoint transverse deformation [m]",
                            "Fig. 21: planar pendulum midpoint transverse deformation (§8.4)",
                            "TLISMNI/HHT's functional outer loop converges only for omega_max h "
                            "< 1.8, so its step (0.5/omega_max) is far too small for alpha = -0.3 "
                            "to damp the bending modes (0.92 and 2.9 kHz); with the Newton outer "
                            "loop it takes dt = 2.5e-4 s (omega_1 h = 1.45), as TS alpha with the "
                            "same high-frequency dissipation (rho_inf = 0.54).")]
    claims = {"t_end": T, "young": 2e11}
    if not (runs["explicit"]["error"] or runs["adams"]["error"]):
        claims["fig20_adams_vs_explicit_rel"] = _agreement(runs["adams"]["output"],
                                                           runs["explicit"]["output"])
    for k, r in runs.items():
        if r["error"] is None:
            claims[k] = {"cpu_time_s": r["cpu_time_s"], "steps": r["steps_accepted"],
                         "late_ptp_transverse": _late_ptp(r["output"], T / 2),
                         "bending_rms_second_half": oscillation(r["output"], 1 / 897.0, T / 2)}
    return {"figures": figs, "tables": [], "claims": claims}


def slider_crank(ctx):
    """§8.5 (Figs. 24–26) at the paper's E = 2e8 Pa."""
    T = ctx.span("8.5_fig")
    runs, desc = _comparison_runs(ctx, "p85", "slider_crank_flexible", "steel", T, 2e6, 0.01,
                                  T_damped=ctx.span("8.5_damped"), ts_dt=1e-4)
    L = {"explicit": label("explicit_adams", "undamped", desc["explicit"]),
         "adams": label("tlismni_adams", "undamped", desc["adams"]),
         "hht": label("tlismni_hht", "undamped", desc["hht"]),
         "hht_newton": label("tlismni_hht", "undamped", desc["hht_newton"]),
         "adams_damped": label("tlismni_adams", "damped μ = 2e6 Pa s", desc["adams_damped"]),
         "ts_filter": label("ts_alpha", "undamped", desc["ts_filter"]),
         "ts_damped": label("ts_alpha", "damped μ = 2e6 Pa s", desc["ts_damped"])}
    cur = lambda k, c: {"file": ok(runs[k]), "probe": "midpoint", "column": c,  # noqa
                        "label": L[k]}
    cap = ("Connecting rod of 8 beam2d elements, E = 2e8 Pa; crank 0.15 m at pi rad/s; the "
           "rod's first bending mode is at 4.0 Hz (ancf-petsc modes).")
    figs = [plots.time_plot(ctx.out / "fig24_crank_explicit_vs_adams.png",
                            [cur("explicit", "transverse"), cur("adams", "transverse")],
                            "midpoint transverse deformation [m]",
                            "Fig. 24: slider crank, midpoint transverse deformation (§8.5)", cap)]
    for fig, col, what in (("fig25_crank_transverse.png", "transverse", "Fig. 25"),
                           ("fig26_crank_axial.png", "axial", "Fig. 26")):
        figs.append(plots.time_plot(
            ctx.out / fig, [cur(k, col) for k in ("adams", "hht", "hht_newton", "adams_damped",
                                                  "ts_damped", "ts_filter")],
            f"midpoint {col} deformation [m]",
            f"{what}: slider crank, connecting-rod midpoint {col} deformation (§8.5)",
            cap + " TLISMNI/HHT at its convergence-bounded step does not filter the 4 Hz mode "
            "(alpha = -0.3 damps a mode by about -alpha(1+alpha)^2 (omega h)^3/8 per step); with "
            "the Newton outer loop, and TS alpha with the same rho_inf = 0.54, at dt = 0.01 s "
            "(omega_1 h = 0.25) it is damped a little. With mu = 2e6 Pa s the functional iteration of TLISMNI/Adams is bounded by "
            "the viscous eigenvalues (steps < 1e-6 s): it is run over a shorter span, and TS "
            "alpha gives the damped solution over the whole span."))
    claims = {"t_end": T, "young": 2e8}
    if not (runs["explicit"]["error"] or runs["adams"]["error"]):
        claims["fig24_adams_vs_explicit_rel"] = _agreement(runs["adams"]["output"],
                                                           runs["explicit"]["output"])
    for k, r in runs.items():
        if r["error"] is None:
            claims[k] = {"cpu_time_s": r["cpu_time_s"], "steps": r["steps_accepted"],
                         "repartitions": r.get("repartitions"),
                         # second half of the run's own span (the damped TLISMNI/Adams
                         # run is shorter: SPANS["8.5_damped"])
                         "late_ptp_transverse": _late_ptp(r["output"],
                                                          (r.get("t_final") or T) / 2),
                         # the 4 Hz bending vibration about its 0.25 s moving average,
                         # after the first 0.25 s when the run is long enough for it
                         "bending_rms": oscillation(r["output"], 0.25, _settle(r, T), dt=1e-4),
                         "axial_rms": oscillation(r["output"], 0.25, _settle(r, T),
                                                  column=1, dt=1e-4),
                         "t_final": r.get("t_final"),
                         "slider_error_m": _slider_error(r["output"])}
    return {"figures": figs, "tables": [], "claims": claims}


def _settle(row, T, period=0.25):
    """Start of the §8.5 vibration measure: one period, or 0 on a span under four periods."""
    return period if (row.get("t_final") or T) >= 4 * period else 0.0


def _slider_error(path):
    t, x = plots.probe(path, "slider", "x")
    a, L, th = 0.15, 1.0, np.pi * t
    return float(np.abs(x - (a * np.cos(th) + np.sqrt(L * L - (a * np.sin(th))**2))).max())


SECTIONS = {
    "5.2": rod, "8.1": cantilever, "8.2": pendulum_moving_base, "8.3": tire,
    "8.4": planar_pendulum,
    "fig22": lambda ctx: cpu_over_young(ctx, "fig22_pendulum_cpu.png", "planar_pendulum",
                                        "Fig. 22: planar pendulum, CPU time over E (§8.4)",
                                        "fig22"),
    "8.5": slider_crank,
    "fig27": lambda ctx: cpu_over_young(ctx, "fig27_crank_cpu.png", "slider_crank_flexible",
                                        "Fig. 27: slider crank, CPU time over E (§8.5)", "fig27"),
}
"""Sections in run order (``--only`` selects by these keys)."""
