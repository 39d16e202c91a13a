#!/usr/bin/env python
"""The work–precision diagram and the markdown summary of published studies (the README's
tables).

    python scripts/work_precision_report.py [--only=tip,transverse] docs/work_precision/*.json

Per study: the reference (step, Richardson error estimate and observed order, the second
method's distance, the accuracy: the larger of the two), one row per method (its ladder:
errors of each quantity, CPU, steps; an error within twice the reference's accuracy is
written "≤ref", it is not a measurement), the refused runs and the explicit-Adams speedups
(``speedup_vs_explicit_adams``).
"""

import json
import sys


def g(x, digits=2):
    return "–" if x is None else f"{x:.{digits}g}"


def report(doc, only=None) -> str:
    ref = doc["reference"]
    quantities = [q for q in doc["quantities"] if not only or q in only]
    est = ref["error_estimate"]
    lines = [f"**{doc.get('study') or doc['scene']}** (§{doc.get('section')}, "
             f"`{doc['scene_file']}` {' '.join(doc['sets'])}, t_end = {doc['t_end']:g} s; "
             f"CPU total {doc.get('cpu_s_total', 0):.0f} s, processes' wall time {doc.get('elapsed_s_total', 0):.0f} s)", ""]
    r2, r3 = ref.get("ref2"), ref.get("ref3")

    def qs(d):
        return ", ".join(f"{q} {g(v)}" for q, v in d.items())
    ts = (f"TS alpha ρ∞ = 1, dt = {ref['dt']:.3g} s (Richardson estimate {qs(est)}; observed "
          f"order " + ", ".join(f"{q} {g(v, 3)}" for q, v in ref["observed_order"].items())
          + ")")
    if ref.get("solution") == "ref2":
        lines.append(f"reference: {r2['integrator']}, checked by {r3['integrator']} (distance "
                     f"{qs(r3['distance_to_ref2'])}: the accuracy); {ts} differs from it by "
                     f"{qs(r2['distance'])}.")
    else:
        lines.append(f"reference: {ts}" + (f"; {r2['integrator']} differs by "
                                          f"{qs(r2['distance'])}" if r2 else "")
                     + f"; accuracy (the larger) {qs(ref['accuracy'])}.")
    lines += ["", "| method | setting | " + " | ".join(f"{q} error" for q in quantities)
              + " | CPU [s] | steps |", "|---" * (4 + len(quantities)) + "|"]
    for label in dict.fromkeys(r["method"] for r in doc["runs"]):
        rs = [r for r in doc["runs"] if r["method"] == label]
        key = next(iter(rs[0]["setting"]))
        star = " ★" if any(r["paper"] for r in rs) else ""
        cells = [f"{label}{star}", f"{key} " + " / ".join(g(r["setting"][key]) for r in rs)]
        for q in quantities:
            cells.append(" / ".join("≤ref" if q in r["at_reference_accuracy"]
                                    else g(r["errors"].get(q)) for r in rs))
        cells.append(" / ".join(g(r["cpu_s"], 3) for r in rs))
        cells.append(" / ".join(str(r["steps"]) for r in rs))
        lines.append("| " + " | ".join(cells) + " |")
    for r in doc.get("refused", []) + doc.get("failed", []):
        lines.append(f"\nnot complete: {r['method']} {r['setting']}: {r['reason'][:160]}")
    sp = doc.get("speedup_vs_explicit_adams", [])
    if sp:
        parts = []
        for s in sp:
            lvl = f"tol {s['explicit_adams'].get('tol'):g}: {g(s['error'])}" + (
                " (≤ref)" if s.get("at_reference_accuracy") else "")
            parts.append(f"{lvl} → " + (f"{s['fastest']} {s['fastest_setting']} "
                                         f"{s['ratio']:.2g}×" if s["fastest"] else "none as accurate"))
        lines.append("\nexplicit Adams level → fastest at least as accurate (CPU ratio): "
                     + "; ".join(parts))
    drift = [r["drift"] for r in doc["runs"] if r.get("drift") is not None]
    if drift:
        lines.append(f"\nconstraint drift ({doc['probes']['pin']}): at most {max(drift):.2g} m")
    return "\n".join(lines)


def plot(runs, quantities, path, title, ref_est, labels):
    """The diagram: one panel per error quantity, one curve per method (``labels``: the
    order of the methods, which fixes each one's colour and marker)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(quantities), figsize=(5.2 * len(quantities) + 1.9, 4.3),
                             squeeze=False)
    for ax, q in zip(axes[0], quantities):
        for label in labels:
            pts = [r for r in runs if r["method"] == label and r["errors"].get(q)]  # ladder order
            if not pts:
                continue
            i = labels.index(label)
            c, mk = plt.cm.tab10(i % 10), "osD^v<>ph*"[i % 10]
            ax.loglog([r["errors"][q] for r in pts], [r["cpu_s"] for r in pts],
                      "--" if label.startswith(("ts_alpha_rho1", "tlismni_hht_newton_t")) else "-",
                      color=c, label=label)
            for r in pts:
                below = q in r["at_reference_accuracy"]
                ax.loglog(r["errors"][q], r["cpu_s"], mk, ms=4.5, mec=c,
                          mfc="none" if below else c)
                if r["paper"]:
                    ax.loglog(r["errors"][q], r["cpu_s"], "*", ms=14, mfc="none", mec=c, mew=1.5)
        if ref_est.get(q):
            ax.axvline(ref_est[q], color="0.5", ls="--", lw=0.8)
            ax.text(ref_est[q], ax.get_ylim()[1], " reference's accuracy", fontsize=7,
                    color="0.4", va="top", rotation=90)
        ax.set_xlabel(f"{q} error at t_end")
        ax.set_ylabel("CPU time of the integration [s]")
        ax.grid(True, which="both", alpha=0.3)
    fig.legend(*axes[0][0].get_legend_handles_labels(), loc="center right", fontsize=7,
               title="star: the paper's setting\nhollow: within 2x the\nreference's accuracy",
               title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1 - 1.9 / (5.2 * len(quantities) + 1.9), 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    args = sys.argv[1:]
    only = None
    if args and args[0].startswith("--only="):        # --only=tip,transverse
        only = args.pop(0).split("=", 1)[1].split(",")
    for path in args:
        with open(path) as f:
            print(report(json.load(f), only) + "\n")
