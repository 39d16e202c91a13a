"""Figs. 22 and 27: CPU time of each method over Young's modulus (scripts/bench_pendulum.py on a
scene), plotted and tabulated."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

from . import plots
from .runner import ROOT


def cpu_over_young(ctx, fig, scene, title, t_key, quick_young=("2e6", "2e8")):
    """Figs. 22 and 27: scripts/bench_pendulum.py (CPU of each method over E), plotted."""
    out = ctx.out / f"bench_{scene}"
    cmd = [sys.executable, str(ROOT / "scripts" / "bench_pendulum.py"), "--scene",
           str(ROOT / "examples" / f"{scene}.toml"), "--t-end", repr(ctx.span(t_key)),
           "--out-dir", str(out)]
    if ctx.quick:
        cmd += ["--young", *quick_young]
    ctx.log("  " + " ".join(cmd[1:]))
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    try:
        data = json.loads((out / "bench_pendulum.json").read_text())
    except (OSError, ValueError):
        return {"figures": [], "tables": [], "claims": {"error": res.stderr[-500:]}}
    series = {}
    for r in sorted(data["runs"], key=lambda r: r["young"]):
        x, y = series.setdefault(plots.METHOD_NAMES[r["method"]], ([], []))
        if r["error"] is None:
            x.append(r["young"])
            y.append(r["cpu_time_s"])
    png = plots.loglog_plot(ctx.out / fig, series, "Young's modulus E [Pa]",
                            f"CPU time [s] for {data['t_end']:g} s of simulation", title,
                            "Process CPU time of the integration, this 2-core VM (shared). "
                            "Step rules: scripts/bench_pendulum.py. Failed runs: "
                            + (", ".join(f"{r['method']} at {r['young']:g}" for r in data["runs"]
                                         if r["error"]) or "none") + ".")
    md = ctx.out / f"{pathlib.Path(fig).stem}.md"
    methods = list(series)
    lines = [f"### {title}", "", f"`{' '.join(['python'] + cmd[1:])}`", "",
             "| E [Pa] | " + " | ".join(f"{m} [s]" for m in methods) + " | explicit / TLISMNI-Adams |",
             "|---" * (len(methods) + 2) + "|"]
    by_e = {}
    for r in data["runs"]:
        by_e.setdefault(r["young"], {})[plots.METHOD_NAMES[r["method"]]] = (
            None if r["error"] else r["cpu_time_s"])
    for e, cells in sorted(by_e.items()):
        ex, ad = cells.get("explicit Adams"), cells.get("TLISMNI/Adams")
        lines.append(f"| {e:g} | " + " | ".join("failed" if cells.get(m) is None else
                                                  f"{cells[m]:.3g}" for m in methods)
                     + f" | {'-' if not (ex and ad) else f'{ex / ad:.2f}'} |")
    md.write_text("\n".join(lines) + "\n")
    return {"figures": [png], "tables": [str(md)], "claims": {"cpu": by_e}}
