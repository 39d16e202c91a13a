#!/usr/bin/env python
"""Markdown summary of published work–precision studies (the README's tables).

    python scripts/work_precision_report.py docs/work_precision/pendulum_2e11.json [...]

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


def report(doc) -> str:
    ref = doc["reference"]
    est = ref["error_estimate"]
    lines = [f"**{doc.get('study') or doc['scene']}** (§{doc.get('section')}, "
             f"`{doc['scene_file']}` {' '.join(doc['sets'])}, t_end = {doc['t_end']:g} s; "
             f"CPU total {doc.get('cpu_s_total', 0):.0f} s, processes' wall time {doc.get('elapsed_s_total', 0):.0f} s)", ""]
    r2 = ref.get("ref2")
    lines.append(
        f"reference: TS alpha ρ∞ = 1, dt = {ref['dt']:.3g} s; own error (Richardson) "
        + ", ".join(f"{q} {g(v)}" for q, v in est.items())
        + "; observed order " + ", ".join(f"{q} {g(v, 3)}" for q, v in
                                          ref["observed_order"].items())
        + (f"; {r2['integrator']} differs by " + ", ".join(
            f"{q} {g(v)}" for q, v in r2["distance"].items()) if r2 else "")
        + "; accuracy (the larger) " + ", ".join(
            f"{q} {g(v)}" for q, v in ref.get("accuracy", est).items()) + ".")
    lines += ["", "| method | setting | " + " | ".join(f"{q} error" for q in doc["quantities"])
              + " | CPU [s] | steps |", "|---" * (4 + len(doc["quantities"])) + "|"]
    for label in dict.fromkeys(r["method"] for r in doc["runs"]):
        rs = [r for r in doc["runs"] if r["method"] == label]
        key = next(iter(rs[0]["setting"]))
        star = " ★" if any(r["paper"] for r in rs) else ""
        cells = [f"{label}{star}", f"{key} " + " / ".join(g(r["setting"][key]) for r in rs)]
        for q in doc["quantities"]:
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


if __name__ == "__main__":
    for path in sys.argv[1:]:
        with open(path) as f:
            print(report(json.load(f)) + "\n")
