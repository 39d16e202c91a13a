"""PETSc solver defaults shared by the integrators: sparse direct solves sized to the system,
Newton (SNES) settings, and the scene's PETSc options for the whole run.

**Direct solver by size.** A serial system of at most :data:`SMALL_DIRECT` unknowns is
factored by PETSc's own sparse LU with the *natural* ordering: the augmented layouts of this
package put the constraint rows (zero diagonal) after the coordinates they couple, so the
natural elimination order meets a nonzero pivot there once the coordinate block is
eliminated (the coordinate block — M, or M̂ = shift_a M + shift_v D + K — is nonsingular);
no pivoting is needed. For the §8.4 pendulum (56 unknowns) one factorization and solve
takes a few µs against ~150 µs for MUMPS, with the same answer. Larger or distributed
systems use MUMPS. ``-<prefix>pc_factor_mat_solver_type`` (and every other option under the
solver's prefix) overrides the choice.

**MUMPS workspace.** Saddle-point systems with many constraint rows (a tire rim attached to
its bead nodes) make MUMPS's a-priori workspace estimate too small (INFOG(1) = −9,
``FACTOR_OUTMEMORY``). The workspace relaxation ICNTL(14) starts at
:data:`MUMPS_WORKSPACE` % (MUMPS's default: 20 %), and a factorization that fails for lack
of workspace is retried with ICNTL(14) doubled up to :data:`MUMPS_WORKSPACE_MAX` %. A
failure that remains is reported with MUMPS's INFOG(1), INFOG(2) and their meaning.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from petsc4py import PETSc

__all__ = ["SMALL_DIRECT", "DirectSolver", "NewtonTest", "scoped_options", "configure_snes",
           "configure_direct", "solver_type_for"]

SMALL_DIRECT = 3000
"""Largest serial system factored with PETSc's own LU (natural ordering); measured in
scripts/bench_step.py (see docs/notes.md)."""

MUMPS_WORKSPACE = 50
MUMPS_WORKSPACE_MAX = 800

_MUMPS_MEMORY_ERRORS = {-8: "integer workspace too small", -9: "real workspace too small",
                        -11: "real workspace too small for the solution",
                        -12: "real workspace too small for iterative refinement",
                        -13: "memory allocation failed", -14: "integer workspace too small "
                        "for the solution", -15: "integer workspace too small for iterative "
                        "refinement", -17: "internal send buffer too small",
                        -19: "maximum memory (ICNTL(23)) too small",
                        -20: "internal reception buffer too small"}
_MUMPS_OTHER = {-10: "numerically singular matrix", -6: "structurally singular matrix",
                -5: "memory allocation failed in the analysis", -7: "memory allocation failed"}


@contextmanager
def scoped_options(prefix: str, options: dict):
    """Insert options (name -> value) under ``prefix`` for the duration of a ``with`` block.

    Options already in the database (e.g. from the command line) win and are left alone;
    the ones inserted here are removed afterwards, so runs in one process do not leak
    settings into each other. The integrators hold the scene's ``petsc_options`` for the
    *whole* run (every solver reads them at its set-up and at every factorization).
    """
    opts = PETSc.Options()
    added = []
    for k, v in options.items():
        key = prefix + str(k).lstrip("-")
        if not opts.hasName(key):
            opts[key] = "" if v is True else (str(v).lower() if isinstance(v, bool) else str(v))
            added.append(key)
    try:
        yield opts
    finally:
        for key in added:
            opts.delValue(key)


def solver_type_for(comm, n_global: int) -> str:
    """Default direct solver package for a system of ``n_global`` unknowns on ``comm``."""
    return "petsc" if comm.getSize() == 1 and n_global <= SMALL_DIRECT else "mumps"


def configure_direct(ksp: PETSc.KSP, n_global: int, solver: str | None = None):
    """KSP preonly + LU with ``solver`` (default: :func:`solver_type_for`; natural ordering
    for PETSc's own LU, workspace relaxation for MUMPS); options under the KSP's prefix win
    (at ``setFromOptions``)."""
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType(PETSc.PC.Type.LU)
    solver = solver or solver_type_for(ksp.getComm(), n_global)
    pc.setFactorSolverType(solver)
    if solver == "petsc":
        pc.setFactorOrdering(PETSc.Mat.OrderingType.NATURAL)


class NewtonTest:
    """Convergence test of the Newton iterations (SNES): PETSc's three tests — ‖F‖ ≤ atol,
    ‖F‖ ≤ rtol ‖F₀‖, ‖δ‖ ≤ stol ‖x‖ — and the same step test applied to the *predicted* next
    update δ_{k+1} ≈ ‖δ_k‖² / ‖δ_{k−1}‖ once the updates fall by at least 10 per iteration
    (quadratic convergence, or the geometric rate of a lagged Jacobian). Stiff models reach
    the round-off floor of ‖F‖ (1e-6 N for the §8.4 pendulum at E = 2e11, far above
    rtol ‖F₀‖) after two iterations; PETSc's step test then needs a third whose update is
    round-off. The prediction ends the iteration there, with the error below stol ‖x‖.

    With ``coll`` (:class:`~.collectives.Collectives`) the three norms are recomputed as
    reproducible sums, so the test takes the same decision on any number of ranks (PETSc's
    VecNorm adds the ranks' partial sums in rank order, whose round-off depends on the
    partition, issue 13)."""

    def __init__(self, settings, coll=None):
        self.rtol, self.atol = settings.newton_rtol, settings.newton_atol
        self.stol, self.max_it = settings.newton_stol, settings.newton_max_it
        self.coll = coll
        self.f0 = self.y_prev = None

    def _norms(self, snes, it, norms):
        if self.coll is None:
            return norms
        x = snes.getSolution().getArray(readonly=True)
        f = snes.getFunction()[0].getArray(readonly=True)
        y = snes.getSolutionUpdate().getArray(readonly=True) if it else np.zeros_like(x)
        xn, yn, fn = self.coll.norms2(np.stack([x, y, f]))
        return xn, (yn if it else norms[1]), fn

    def __call__(self, snes, it, norms):
        xnorm, ynorm, fnorm = self._norms(snes, it, norms)
        R = PETSc.SNES.ConvergedReason
        if not fnorm == fnorm or fnorm == float("inf"):
            return R.DIVERGED_FUNCTION_NANORINF
        if it == 0:
            self.f0, self.y_prev = fnorm, None
            return R.CONVERGED_FNORM_ABS if fnorm <= self.atol else R.ITERATING
        if fnorm <= self.atol:
            return R.CONVERGED_FNORM_ABS
        if fnorm <= self.rtol * self.f0:
            return R.CONVERGED_FNORM_RELATIVE
        if ynorm <= self.stol * xnorm:
            return R.CONVERGED_SNORM_RELATIVE
        y_prev, self.y_prev = self.y_prev, ynorm
        if y_prev and ynorm <= 0.1 * y_prev and ynorm * ynorm / y_prev <= self.stol * xnorm:
            return R.CONVERGED_SNORM_RELATIVE
        if it >= self.max_it:
            return R.DIVERGED_MAX_IT
        return R.ITERATING


def configure_snes(snes: PETSc.SNES, settings, n_global: int):
    """Newton with line search, the scene's tolerances (:class:`NewtonTest`), a direct solve
    sized to the system."""
    snes.setType(PETSc.SNES.Type.NEWTONLS)
    snes.setTolerances(rtol=settings.newton_rtol, atol=settings.newton_atol,
                       stol=settings.newton_stol, max_it=settings.newton_max_it)
    from .collectives import Collectives
    snes.setConvergenceTest(NewtonTest(settings, Collectives(snes.getComm())))
    configure_direct(snes.getKSP(), n_global)


def mumps_failure(pc: PETSc.PC) -> tuple[int, int] | None:
    """(INFOG(1), INFOG(2)) of a failed MUMPS factorization on this PC, or None."""
    if pc.getFactorSolverType() != "mumps":
        return None
    try:
        F = pc.getFactorMatrix()
        info = (int(F.getMumpsInfog(1)), int(F.getMumpsInfog(2)))
    except PETSc.Error:
        return None
    return info if info[0] < 0 else None


def describe_mumps(info) -> str:
    code, extra = info
    what = _MUMPS_MEMORY_ERRORS.get(code) or _MUMPS_OTHER.get(code, "see the MUMPS manual")
    return f"MUMPS INFOG(1) = {code}, INFOG(2) = {extra} ({what})"


class DirectSolver:
    """A factored sparse matrix: KSP preonly + LU, refactored when the matrix changes.

    ``solve(b, x)`` returns True when every rank succeeded (collective). A MUMPS
    factorization that fails for lack of workspace is retried with a larger ICNTL(14)
    (module docstring); :attr:`failure` describes the last failure.
    """

    def __init__(self, A: PETSc.Mat, prefix: str, n_global: int | None = None,
                 solver: str | None = None):
        self.A = A
        self.comm = A.getComm()
        self.prefix = prefix
        self.ksp = PETSc.KSP().create(comm=self.comm)
        self.ksp.setOptionsPrefix(prefix)
        self.ksp.setOperators(A)
        configure_direct(self.ksp, A.getSize()[0] if n_global is None else n_global, solver)
        self.ksp.setFromOptions()
        self.factorizations = 0
        self.failure = ""
        self._state = None
        self.workspace = None
        self._user_workspace = PETSc.Options().hasName(prefix + "mat_mumps_icntl_14")
        self._set_workspace(MUMPS_WORKSPACE)

    @property
    def solver_type(self) -> str:
        return self.ksp.getPC().getFactorSolverType()

    def _set_workspace(self, percent: int):
        """MUMPS's workspace relaxation ICNTL(14), unless the user gave one."""
        if self.solver_type != "mumps" or self._user_workspace:
            return
        pc = self.ksp.getPC()
        pc.setFactorSetUpSolverType()
        pc.getFactorMatrix().setMumpsIcntl(14, int(percent))
        self.workspace = int(percent)

    def factored(self) -> bool:
        """Factor A if it changed since the last factorization; True on success (collective)."""
        state = self.A.stateGet()
        if _all(self.comm, state == self._state):     # decided together: no rank refactors alone
            return True
        for _ in range(8):
            ok = True
            try:
                self.ksp.setUp()
                ok = self.ksp.getPC().getFailedReason() == 0
            except PETSc.Error:
                ok = False
            self.factorizations += 1
            info = None if ok else mumps_failure(self.ksp.getPC())
            retry = info is not None and info[0] in _MUMPS_MEMORY_ERRORS
            ok = _all(self.comm, ok)
            if ok:
                self._state = state
                self.failure = ""
                return True
            self.failure = describe_mumps(info) if info else "factorization failed"
            if not _any(self.comm, retry) or not self._grow_workspace():
                return False
        return False

    def _grow_workspace(self) -> bool:
        """A fresh factorization with twice the workspace relaxation (collective)."""
        if self.workspace is None or self.workspace >= MUMPS_WORKSPACE_MAX:
            return False
        new = min(2 * self.workspace, MUMPS_WORKSPACE_MAX)
        self.ksp.reset()
        self.ksp.setOperators(self.A)
        self.ksp.setFromOptions()
        self._set_workspace(new)
        PETSc.Sys.Print(f"{self.prefix}: MUMPS workspace too small ({self.failure}); retrying "
                        f"with ICNTL(14) = {new}", comm=self.comm)
        return True

    def solve(self, b: PETSc.Vec, x: PETSc.Vec) -> bool:
        if not self.factored():
            return False
        try:
            self.ksp.solve(b, x)
            ok = self.ksp.getConvergedReason() >= 0
        except PETSc.Error:
            ok = False
        ok = ok and bool(np.all(np.isfinite(x.getArray(readonly=True))))
        ok = _all(self.comm, ok)
        if not ok and not self.failure:
            self.failure = "the solve failed or gave non-finite values"
        return ok

    def destroy(self):
        self.ksp.destroy()


def _all(comm, flag) -> bool:
    return bool(flag) if comm.getSize() == 1 else bool(comm.tompi4py().allreduce(bool(flag), op=_op("LAND")))


def _any(comm, flag) -> bool:
    return bool(flag) if comm.getSize() == 1 else bool(comm.tompi4py().allreduce(bool(flag), op=_op("LOR")))


def _op(name):
    from mpi4py import MPI
    return getattr(MPI, name)
