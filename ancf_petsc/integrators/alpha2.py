"""The generalized-α parameters of PETSc's TS ALPHA2, set and checked (DESIGN §7).

Numerical damping is set by the spectral radius at infinity ρ∞ (ρ∞ = 1 is no dissipation,
PETSc's default). petsc4py's ``setAlphaRadius`` calls ``TSAlphaSetRadius``, which ALPHA2
does not implement, so ρ∞ goes through the options database (``-<prefix>ts_alpha_radius``);
the α_m, α_f, γ, β that ALPHA2 then reports in ``TSView`` are checked against Chung &
Hulbert's formulas (:func:`alpha_parameters`) before a run starts. TSView prints them with
%g; the values used afterwards are the exact doubles of TSAlpha2SetRadius_Alpha (alpha2.c,
the formulas of :func:`alpha_parameters`), since q_{n+1} is recovered with α_f (a 6-digit
α_f left ‖C‖ ~ 1e-9 at h = 0.01).
"""

from __future__ import annotations

import os
import re
import tempfile

from petsc4py import PETSc

__all__ = ["alpha_parameters", "viewed_parameters", "checked_parameters"]


def alpha_parameters(rho: float) -> dict:
    """Generalized-α parameters of Chung & Hulbert (1993) for spectral radius ρ∞."""
    am = (2 - rho) / (1 + rho)
    af = 1 / (1 + rho)
    g = 0.5 + am - af
    return {"alpha_m": am, "alpha_f": af, "gamma": g, "beta": 0.25 * (1 + am - af) ** 2}


def viewed_parameters(ts: PETSc.TS) -> dict:
    """α_m, α_f, γ, β as ALPHA2 reports them in ``TSView`` (rank 0 reads, all ranks get)."""
    comm = ts.getComm().tompi4py()
    name = None
    if comm.rank == 0:
        fd, name = tempfile.mkstemp(suffix=".txt")
        os.close(fd)
    name = comm.bcast(name)
    viewer = PETSc.Viewer().createASCII(name, comm=ts.getComm())
    ts.view(viewer)
    viewer.destroy()
    out = None
    if comm.rank == 0:
        with open(name) as fh:
            text = fh.read()
        os.remove(name)
        m = re.search(r"Alpha_m=(\S+), Alpha_f=(\S+), Gamma=(\S+), Beta=(\S+)", text)
        out = dict(zip(("alpha_m", "alpha_f", "gamma", "beta"), map(float, m.groups()))) if m else {}
    return comm.bcast(out)


def checked_parameters(ts: PETSc.TS, rho: float) -> dict | str:
    """The exact parameters for ρ∞ if ALPHA2 reports them (to TSView's 6 digits), else a
    message saying what went wrong."""
    got, want = viewed_parameters(ts), alpha_parameters(rho)
    if not got:
        return "could not read the ALPHA2 parameters back from TSView to check rho_infinity"
    if any(abs(got[k] - want[k]) > 1e-5 * abs(want[k]) for k in want):
        return f"ALPHA2 parameters {got} do not match rho_infinity ({want})"
    return want
