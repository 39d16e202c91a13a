"""Paper-style figures: probe histories over time (one curve per run, the legend naming the
law, the damping and the method), with an optional reference line and a caption printed under
the axes (what was run, and what the reader must know to compare with the paper)."""

from __future__ import annotations

import textwrap

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLES = ("-", "--", "-.", ":")

METHOD_NAMES = {"tlismni_adams": "TLISMNI/Adams", "tlismni_hht": "TLISMNI/HHT",
                "explicit_adams": "explicit Adams", "ts_alpha": "TS alpha", "static": "static",
                "ts_alpha_adaptive": "TS alpha (adaptive)"}


def probe(path, name, column=0, scale=1.0, offset=0.0):
    """(t, values) of column ``column`` (index or name) of /probes/<name>."""
    with h5py.File(path, "r") as f:
        ds = f["probes"][name]
        cols = list(ds.attrs.get("columns", []))
        k = cols.index(column) if isinstance(column, str) else column
        return f["time"][:], ds[:, k] * scale + offset


def time_plot(out, curves, ylabel, title, caption="", reference=None, xlabel="time [s]",
              xlim=None, lines=()):
    """One figure: ``curves`` = dicts(file, probe, column, label, scale=1, offset=0, lw=1);
    ``reference`` = (value, label) for a dashed horizontal line; ``lines`` = (t, y, label)
    analytical curves (black dotted, grey dashed). Failed runs (file None) are listed in the caption instead of
    drawn."""
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    missing = []
    for j, (t, y, label) in enumerate(lines):
        ax.plot(t, y, (":", "--")[j % 2], color=("k", "0.55")[j % 2], lw=1.2, label=label)
    for i, c in enumerate(curves):
        if c.get("file") is None:
            missing.append(c["label"])
            continue
        t, y = probe(c["file"], c["probe"], c.get("column", 0), c.get("scale", 1.0),
                     c.get("offset", 0.0))
        ax.plot(t, y, STYLES[i % len(STYLES)], lw=c.get("lw", 1.0), label=c["label"])
    if reference is not None:
        ax.axhline(reference[0], ls="--", color="k", lw=0.8, label=reference[1])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    if xlim is not None:
        ax.set_xlim(*xlim)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    if missing:
        caption = (caption + " " if caption else "") + "Not drawn (run failed): " + \
            "; ".join(missing) + "."
    _caption(fig, caption)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return str(out)


def loglog_plot(out, series, xlabel, ylabel, title, caption=""):
    """CPU over a parameter: ``series`` = {label: ([x], [y])}."""
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for i, (label, (x, y)) in enumerate(series.items()):
        if x:
            ax.loglog(x, y, marker="o", ls=STYLES[i % len(STYLES)], lw=1, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    _caption(fig, caption)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return str(out)


def _caption(fig, caption):
    lines = textwrap.wrap(caption, 110) if caption else []
    bottom = 0.11 + 0.032 * len(lines)
    fig.subplots_adjust(bottom=bottom, top=0.92, left=0.12, right=0.97)
    if lines:
        fig.text(0.01, 0.01, "\n".join(lines), fontsize=7, va="bottom", ha="left")


def window_stats(path, name, column, t0, t1):
    """(mean, peak-to-peak) of a probe column over t0 <= t <= t1."""
    t, y = probe(path, name, column)
    m = (t >= t0) & (t <= t1)
    if not m.any():
        return None, None
    return float(y[m].mean()), float(np.ptp(y[m]))
