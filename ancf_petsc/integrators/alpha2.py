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

__all__ = ["alpha_parameters", "viewed_parameters", "checked_parameters", "Alpha2State"]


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


# ------------------------------------------------------------------ ALPHA2's acceleration
def _libpetsc():
    """The PETSc library petsc4py runs on (the one mapped into this process)."""
    import ctypes

    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "libpetsc.so" in line}
    except OSError:
        paths = set()
    if not paths:
        import petsc
        paths = {os.path.join(petsc.get_petsc_dir(), "lib", "libpetsc.so")}
    lib = ctypes.CDLL(sorted(paths)[0])
    vp = ctypes.c_void_p
    lib.VecCopy.argtypes = [vp, vp]
    lib.TSGetTimeStep.argtypes = [vp, ctypes.POINTER(ctypes.c_double)]
    lib.TSAlpha2GetParams.argtypes = [vp] + [ctypes.POINTER(ctypes.c_double)] * 4
    lib.TSAlpha2SetPredictor.argtypes = [vp, vp, vp]
    return lib


class Alpha2State:
    """ALPHA2's start-of-step acceleration A0, read and (for a restart) set, so that a run
    continued from a checkpoint takes exactly the steps of the uninterrupted one.

    ALPHA2 (alpha2.c) carries A0 from step to step (A0 ← A1 of the last stage) and recomputes
    it only in its start-up procedure TSAlpha_Restart (two half steps and a backward
    difference), which runs at the first step of every new TS. petsc4py 3.26 exposes
    neither vector, so this class installs the public predictor callback
    ``TSAlpha2SetPredictor`` through ctypes; ALPHA2 calls it before every stage solve with
    (X0, V0, A0, X1). It sets X1 = X0, exactly ALPHA2's default predictor, and

    * at a step's stage (not a start-up half step, whose parameters are (1, 1, 1, ½)) keeps
      copies of X0, V0, A0 and the stage's step h, from which :meth:`acceleration` forms the
      end-of-step A1 = (X1 − X0 − h V0)/(β h²) − (1 − 2β)/(2β) A0 with the same PETSc Vec
      operations, in the same order, as TSAlpha_StageVecs (bit for bit the A0 of the next
      step);
    * after :meth:`restart_with` (a restored run), overwrites the A0 of the first stage with
      the checkpoint's acceleration and, during the start-up half steps before it, sets
      :attr:`skipping` so that the residual returns zero: those half steps then converge at
      once (no Newton iteration, no model evaluation) and leave nothing behind that the step
      uses. Rejected attempts of that first TSStep repeat the start-up; A0 is set again.
    """

    def __init__(self, ts, template):
        import ctypes

        self.ts, self.lib = ts, _libpetsc()
        self.x0, self.v0, self.a0 = (template.duplicate() for _ in range(3))
        self.h = None
        self.skipping = False
        self._restart = None
        self._d = [ctypes.c_double() for _ in range(4)]
        proto = ctypes.CFUNCTYPE(ctypes.c_int, *[ctypes.c_void_p] * 6)
        self._callback = proto(self._predict)
        err = self.lib.TSAlpha2SetPredictor(ctypes.c_void_p(ts.handle),
                                            ctypes.cast(self._callback, ctypes.c_void_p), None)
        if err:
            raise RuntimeError(f"TSAlpha2SetPredictor failed (PETSc error {err})")

    def params(self):
        """ALPHA2's current (α_m, α_f, γ, β), exact."""
        import ctypes

        self.lib.TSAlpha2GetParams(ctypes.c_void_p(self.ts.handle),
                                   *[ctypes.byref(d) for d in self._d])
        return tuple(d.value for d in self._d)

    def _predict(self, ts, X0, V0, A0, X1, ctx):
        try:
            lib = self.lib
            lib.VecCopy(X0, X1)
            if self.params() == (1.0, 1.0, 1.0, 0.5):        # a start-up half step
                self.skipping = self._restart is not None
                return 0
            self.skipping = False
            if self._restart is not None:
                lib.VecCopy(self._restart.handle, A0)
            for src, dst in ((X0, self.x0), (V0, self.v0), (A0, self.a0)):
                lib.VecCopy(src, dst.handle)
            self.h = self.ts.getTimeStep()
            return 0
        except Exception:                                     # noqa: BLE001 - PETSc reports it
            import traceback
            traceback.print_exc()
            return 76                                         # PETSC_ERR_LIB

    def acceleration(self, X1, out):
        """A1 of the last accepted stage (ending at X1) into ``out``: the next step's A0."""
        b, h = self.params()[3], self.h
        out.waxpy(-1.0, self.x0, X1)
        out.axpy(-h, self.v0)
        out.axpby(-(1 - 2 * b) / (2 * b), 1 / (h * h * b), self.a0)
        return out

    def restart_with(self, a0):
        """Start the next TSStep from acceleration ``a0`` (a Vec, kept) instead of ALPHA2's
        start-up estimate."""
        self._restart = a0

    def started(self):
        """The first TSStep after :meth:`restart_with` was accepted."""
        if self._restart is not None:
            self._restart.destroy()
        self._restart = None
        self.skipping = False

    def destroy(self):
        for v in (self.x0, self.v0, self.a0):
            v.destroy()
        if self._restart is not None:
            self._restart.destroy()
        self.ts = None                  # destroyed after the TS (which holds the callback)
