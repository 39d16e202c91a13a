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

**Iterative solver by size** (:func:`linear_solver_kind`, :func:`configure_snes`). Newton
solves of a model that gives its near-null space (``Model.near_null_space``: the rigid
translations, which move r only, and the infinitesimal rotations, which act on r and on
every gradient vector; used by ``static`` and by ``ts_alpha`` on scenes without joints) are
GMRES(:data:`GMRES_RESTART`) preconditioned by GAMG on node-vector blocks (block size 3,
:attr:`~..assembly.dofmap.DofMap.block_size`), with :data:`GAMG_OPTIONS` (SOR in the
smoothers, graph threshold 0.05), above :data:`ITERATIVE_ABOVE` unknowns; direct below.
In static solves the iterative tolerances follow Eisenstat–Walker (:data:`EW_VERSION`).
``-ancf_ksp_type`` / ``-ancf_pc_type`` (or the scene's ``petsc_options``) override the choice
either way: ``preonly``, ``lu`` or ``cholesky`` select the direct solve, any other value the
iterative one (then tuned by every ``-ancf_ksp_*``, ``-ancf_pc_gamg_*``, ``-ancf_mg_levels_*``
option).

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

__all__ = ["SMALL_DIRECT", "ITERATIVE_ABOVE", "GAMG_OPTIONS", "EW_VERSION", "run_options",
           "DirectSolver",
           "NearlySymmetric", "NewtonTest", "scoped_options", "solver_switch",
           "substructured_ldlt", "substructured_interface", "release_substructured",
           "configure_snes", "configure_direct", "configure_iterative", "linear_solver_kind",
           "solver_type_for"]

SMALL_DIRECT = 3000
"""Largest serial system factored with PETSc's own LU (natural ordering); measured in
scripts/bench_step.py (see docs/notes.md)."""

ITERATIVE_ABOVE = 400_000
"""Unknowns above which the Newton solves default to GMRES + GAMG (when the model gives its
near-null space): about 3.4e4 plates of the tire. Measured with scripts/scaling_study.py
(docs/notes.md): a MUMPS solve is 2.5-3.6× faster than GAMG's at 1.2e5 unknowns (10⁴
plates) and 5.5× at 10³, so direct stays the default there; the threshold above is not a
measured time crossover but MUMPS's memory (3.1 GB peak at 10⁴ plates against 2.2 GB with
GAMG; 14.6 GB at 5.9e5 unknowns in issue 14's table)."""
GAMG_OPTIONS = {"pc_gamg_threshold": 0.05, "mg_levels_pc_type": "sor"}
"""Defaults of the GAMG preconditioner (under the integrator's prefix, for the run; the
command line and the scene's petsc_options win): a graph threshold of 0.05 and SOR inside
the Chebyshev smoothers halve the iterations on the tire (docs/notes.md)."""
KSP_RTOL = 1e-8
"""Relative residual tolerance of the iterative linear solves (ts_alpha's Newton)."""
EW_VERSION = 1
"""Eisenstat–Walker forcing terms (their choice 1) set the tolerance of each iterative
linear solve of a *static* Newton solve (``configure_snes(..., inexact=True)``): loose
while the residual is large, tightening as Newton converges. On the pressurized tire
(docs/notes.md, *Inexact Newton*) than :data:`KSP_RTOL` in every solve: 1.86× faster on one
rank and 1.8× on two at 10⁴ plates, 1.56× at 10⁵ on two, the same equilibrium to 2e-15 m.
Not in ts_alpha, where it doubled the Newton iterations of a step (14 → 28–30 in 5 steps,
each with a new GAMG set-up) and ran 1.3–1.5× slower (choices 2 and 1).
``-ancf_snes_ksp_ew false`` turns it off, ``-ancf_snes_ksp_ew_*`` tune it."""
KSP_MAX_IT = 1000
GMRES_RESTART = 200

MUMPS_WORKSPACE = 50
MUMPS_WORKSPACE_MAX = 800
MUMPS_SADDLE_WORKSPACE = 200
"""ICNTL(14) of the Newton solves (SNES) of constrained systems on more than one rank
(:func:`run_options`)."""


SKEW_RTOL = 1e-12
"""Relative residual tolerance of GMRES in the Newton solves of a nearly symmetric tangent
(:class:`NearlySymmetric`)."""
SKEW_MAX_IT = 10
"""GMRES iterations after which a nearly symmetric solve is redone by LU, and LU kept."""


MUMPS_OPTIONS = {"mat_mumps_icntl_7": 2}
"""MUMPS's ordering for the Newton solves of models without constraints: AMF (approximate
minimum fill). Our MUMPS (Debian's) has no METIS or SCOTCH, so its automatic choice is PORD;
on the 10⁴-plate tire (its tangent at full pressure, `scripts/bench_mumps_orderings.py`) AMF
needs 9 % fewer flops (80.8 against 88.6 GFlop) and factors 11 % faster on one rank, 5 %
on two, and its analysis on two ranks takes 0.18 s against PORD's 0.88 s."""


def run_options(model) -> dict:
    """Solver defaults inserted under an integrator's prefix for its run (the command line and
    the scene's ``petsc_options`` win): :data:`GAMG_OPTIONS`; for a model without
    constraints :data:`MUMPS_OPTIONS`; for a model with constraints on more than one rank, a
    MUMPS workspace of :data:`MUMPS_SADDLE_WORKSPACE` %.
    A constrained (saddle-point) system reaches MUMPS distributed, where MUMPS cannot permute
    large entries onto the zero diagonal (ICNTL(6) needs a centralized matrix); its delayed
    pivots then overflow the default workspace (the §8.3 tire on 2 ranks: INFOG(1) = −9 in
    the first Newton solve, the step shrunk to 2e-11 s, the run failed). A SNES solve has no
    workspace retry (:class:`DirectSolver` has)."""
    out = dict(GAMG_OPTIONS)
    if model.constraints:
        if model.comm.getSize() > 1:
            out["mat_mumps_icntl_14"] = MUMPS_SADDLE_WORKSPACE
    else:
        out.update(MUMPS_OPTIONS)
    return out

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


def configure_direct(ksp: PETSc.KSP, n_global: int, solver: str | None = None,
                     symmetric: bool = False):
    """KSP preonly + LU with ``solver`` (default: :func:`solver_type_for`; natural ordering
    for PETSc's own LU, workspace relaxation for MUMPS); with ``symmetric`` (a symmetric
    operator) and MUMPS, Cholesky instead: MUMPS's LDLᵀ with pivoting (SYM = 2, symmetric
    indefinite: a tangent past a limit point stays factorable) on the upper triangle, about
    half the factor entries and flops of LU. Options under the KSP's prefix win (at
    ``setFromOptions``; ``-<prefix>pc_type lu`` restores LU)."""
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    solver = solver or solver_type_for(ksp.getComm(), n_global)
    pc.setType(PETSc.PC.Type.CHOLESKY if symmetric and solver == "mumps" else PETSc.PC.Type.LU)
    pc.setFactorSolverType(solver)
    if solver == "petsc":
        pc.setFactorOrdering(PETSc.Mat.OrderingType.NATURAL)


class NearlySymmetric:
    """The Newton solves of a tangent that is symmetric but for a small skew part (the
    follower pressure's ∂Q_p/∂e, the viscous forces' ∂Q_v/∂e), factored by MUMPS: flexible
    GMRES preconditioned by MUMPS's LDLᵀ of the tangent's upper triangle. Cholesky on an AIJ
    matrix reads the upper triangle, so the preconditioner triu(J) + triu(J)ᵀ − diag(J)
    differs from J by the skew part alone, and the true residual falls below
    :data:`SKEW_RTOL` in one or two iterations (FGMRES: one preconditioner application per
    iteration and none for the solution, against two for left-preconditioned GMRES); the
    factorization needs half the flops of LU and ~25 % less memory (docs/notes.md, *LDLᵀ of
    the upper triangle*).

    The LDLᵀ is MUMPS's SYM = 1, without numerical pivoting (:func:`factor_without_pivoting`):
    on 2 ranks it keeps the one-rank flops (41.8 GFlop at 10⁴ tire plates against 43.6 with
    SYM = 2's pivoting), factors 5–10 % faster there and shortens the 2-rank Newton step by
    4 % (docs/notes.md, *SYM = 1*). Indefinite
    tangents factor too (negative pivots are kept); a pivot that loses its accuracy shows as
    GMRES not converging, and an exactly zero one as a failed preconditioner: both are the
    case below.

    A tangent far from symmetric (GMRES not converged in :data:`SKEW_MAX_IT` iterations, or
    the LDLᵀ failed) has that solve redone by MUMPS's LU of J, in the KSP's post-solve hook,
    and keeps LU (as the preconditioner: GMRES then converges in one iteration) for the rest
    of the run; rank 0 prints it (:attr:`switched`: the reason and the iterations).

    ``A``, ``P``: the KSP's operators (the tangent, as both), set here so that the factor is
    created now, with SYM = 1. ``substructured``: a :class:`~.substructuring.Substructured`
    context (more than one rank, a short interface: :func:`substructured_ldlt`) whose
    one-factorization-per-rank LDLᵀ is the preconditioner instead of MUMPS's distributed one;
    the same switch to LU applies to it."""

    def __init__(self, ksp: PETSc.KSP, A: PETSc.Mat, P: PETSc.Mat | None = None,
                 substructured=None):
        self.switched = None                     # the reason and iterations of a switch
        self.solves = 0                          # linear solves so far
        self.switched_at = None                  # the solve (1, 2, ...) that switched
        self.substructured = substructured
        self.substructured_at_start = None if substructured is None else {
            "interface": substructured.n_interface, "ranks": ksp.getComm().getSize()}
        ksp.setType(PETSc.KSP.Type.FGMRES)
        ksp.setGMRESRestart(SKEW_MAX_IT)
        ksp.setTolerances(rtol=SKEW_RTOL, max_it=SKEW_MAX_IT)
        ksp.setOperators(A, A if P is None else P)
        pc = ksp.getPC()
        if substructured is not None:
            pc.setType(PETSc.PC.Type.PYTHON)
            pc.setPythonContext(substructured)
        else:
            pc.setType(PETSc.PC.Type.CHOLESKY)
            pc.setFactorSolverType("mumps")
            factor_without_pivoting(pc)
        ksp.setPostSolve(self._post)
        ksp.setAttr(_NEARLY_SYMMETRIC, self)

    def _post(self, ksp, b, x):
        self.solves += 1
        reason = ksp.getConvergedReason()
        if reason > 0 or self.switched is not None:
            return
        its = ksp.getIterationNumber()
        pc = ksp.getPC()
        dd = self.substructured
        failed = dd.failure if dd is not None else mumps_failure(pc)   # the LDLᵀ failed
        what = "a rank's LDLᵀ (substructured)" if dd is not None else "the LDLᵀ"
        why = (f"{what} without pivoting failed: {describe_mumps(failed)}" if failed else
               f"GMRES with it did not converge in {its} iterations: the tangent is far from "
               "symmetric")
        if dd is not None:
            dd.destroy()                          # no more Neumann captures
            self.substructured = None
        pc.setType(PETSc.PC.Type.LU)
        pc.setFactorSolverType("mumps")
        pc.setUp()
        pc.apply(b, x)                            # the direct solution of this system
        ksp.setConvergedReason(PETSc.KSP.ConvergedReason.CONVERGED_ITS)
        self.switched = (_ksp_reason_name(reason), its)
        self.switched_at = self.solves
        PETSc.Sys.Print(f"{ksp.getOptionsPrefix() or ''}: the LDLᵀ of the tangent's upper "
                        f"triangle ({self.switched[0]}): {why}; LU of the tangent from now on",
                        comm=ksp.getComm())


_NEARLY_SYMMETRIC = "ancf_nearly_symmetric"


def _nearly_symmetric(ksp: PETSc.KSP | None):
    """The :class:`NearlySymmetric` set up on ``ksp``, or None."""
    return ksp.getAttr(_NEARLY_SYMMETRIC) if ksp is not None else None


def solver_switch(ksp: PETSc.KSP | None) -> dict | None:
    """What a :class:`NearlySymmetric` solve on ``ksp`` switched to LU for (None if it did
    not, or ``ksp`` is not one): recorded as ``factorization_switch`` in the integrator's
    parameters, so that the result file says which factorization its solves used."""
    ns = _nearly_symmetric(ksp)
    if ns is None or ns.switched is None:
        return None
    return {"from": "cholesky+gmres", "to": "lu", "reason": ns.switched[0],
            "gmres_iterations": ns.switched[1], "linear_solve": ns.switched_at}


def substructured_ldlt(model, J: PETSc.Mat, prefix: str):
    """The :class:`~.substructuring.Substructured` LDLᵀ for the Newton solves of ``model``
    on ``J`` (a matrix of ``model.create_mat()``) when it applies: more than one rank, an
    interface of at most :data:`~.substructuring.INTERFACE_MAX` coordinates that every rank
    touches (a rank without elements, or sharing none, is left to MUMPS), and
    ``-<prefix>substructure`` not false; else None. Collective."""
    from .substructuring import INTERFACE_MAX, Substructured, interface

    wanted = PETSc.Options().getBool(prefix + "substructure", True)   # read (used) always
    if not wanted or model is None or model.comm.getSize() == 1:
        return None
    gamma = interface(model.dofmap)
    if gamma[2].size > INTERFACE_MAX or _any(model.comm, gamma[0].size == 0):   # a rank off it
        return None
    return Substructured(model, J, prefix, gamma)


def substructured_interface(ksp: PETSc.KSP | None) -> dict | None:
    """The interface of a :class:`NearlySymmetric` solve's substructured LDLᵀ
    (``{"interface": coordinates, "ranks": n}``), None if it has none: recorded as
    ``substructuring`` in the integrator's parameters."""
    return getattr(_nearly_symmetric(ksp), "substructured_at_start", None)


def release_substructured(ksp: PETSc.KSP | None):
    """Free the substructured LDLᵀ of a :class:`NearlySymmetric` solve on ``ksp`` (its ranks'
    factors; the model stops filling its Neumann matrix): at the end of a run."""
    ns = _nearly_symmetric(ksp)
    if ns is not None and ns.substructured is not None:
        ns.substructured.destroy()
        ns.substructured = None


def factor_without_pivoting(pc: PETSc.PC):
    """Create the MUMPS factor of a Cholesky PC as SYM = 1: LDLᵀ without numerical pivoting
    (SYM = 2, PETSc's choice for any matrix not flagged positive definite, searches 1×1 and
    2×2 pivots). PETSc takes SYM = 1 for a matrix flagged SPD when the factor is created,
    and keeps it for the factor's life; the flag is withdrawn right after (the matrix is
    neither symmetric nor, necessarily, definite). The factor reads its options (``-<PC
    prefix>mat_mumps_*``) under the PC's prefix, as one PETSc creates would."""
    P = pc.getOperators()[1]
    P.setOption(PETSc.Mat.Option.SPD, True)
    try:
        pc.setFactorSetUpSolverType()
    finally:
        for o in (PETSc.Mat.Option.SPD, PETSc.Mat.Option.SYMMETRIC, PETSc.Mat.Option.HERMITIAN):
            P.setOption(o, False)
    pc.getFactorMatrix().setOptionsPrefix(pc.getOptionsPrefix())


def _ksp_reason_name(reason: int) -> str:
    names = {v: k for k, v in vars(PETSc.KSP.ConvergedReason).items() if isinstance(v, int)}
    return names.get(reason, str(reason))


def named_linear_solver(prefix: str) -> tuple[str | None, str | None]:
    """(``<prefix>ksp_type``, ``<prefix>pc_type``) as the command line or the scene's
    ``petsc_options`` name them (None where they do not)."""
    opts = PETSc.Options()
    return tuple(opts.getString(prefix + k) if opts.hasName(prefix + k) else None
                 for k in ("ksp_type", "pc_type"))


def user_chose_linear_solver(prefix: str) -> bool:
    """Whether the command line or the scene's ``petsc_options`` name ``<prefix>ksp_type``
    or ``<prefix>pc_type``."""
    return named_linear_solver(prefix) != (None, None)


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


def linear_solver_kind(prefix: str, n_global: int, near_null=None) -> str:
    """``"direct"`` or ``"iterative"`` for the Newton solves of a system of ``n_global``
    unknowns (module docstring, *solvers by size*): the command line or the scene's
    ``petsc_options`` decide when they name ``<prefix>ksp_type`` or ``<prefix>pc_type``
    (``preonly``, ``lu`` or ``cholesky``: direct; anything else: iterative); otherwise
    iterative above :data:`ITERATIVE_ABOVE` unknowns when the near-null space of the system
    is known (``near_null``), direct below."""
    ksp, pc = named_linear_solver(prefix)
    if ksp is not None or pc is not None:
        return "direct" if ksp == "preonly" or pc in ("lu", "cholesky") else "iterative"
    return "iterative" if near_null is not None and n_global > ITERATIVE_ABOVE else "direct"


def configure_iterative(ksp: PETSc.KSP, near_null=None):
    """GMRES(:data:`GMRES_RESTART`) + GAMG with the near-null space (a ``PETSc.NullSpace``,
    attached to the operator by the caller) on the node-vector blocks of the matrix;
    relative tolerance :data:`KSP_RTOL`. Options under the KSP's prefix win."""
    ksp.setType(PETSc.KSP.Type.GMRES)
    ksp.setGMRESRestart(GMRES_RESTART)
    ksp.setTolerances(rtol=KSP_RTOL, max_it=KSP_MAX_IT)
    ksp.getPC().setType(PETSc.PC.Type.GAMG)


def configure_snes(snes: PETSc.SNES, settings, n_global: int, near_null=None,
                   mat: PETSc.Mat | None = None, symmetric: bool = False,
                   inexact: bool = False, nearly_symmetric: bool = False,
                   model=None) -> str:
    """Newton with line search, the scene's tolerances (:class:`NewtonTest`), and the linear
    solver of :func:`linear_solver_kind`: a direct solve sized to the system (LDLᵀ when
    ``symmetric``, :func:`configure_direct`; when ``nearly_symmetric`` — a tangent with a
    small skew part and no constraint rows — and MUMPS by size, GMRES on MUMPS's LDLᵀ of the
    upper triangle, :class:`NearlySymmetric`, unless the options name a KSP or PC), or
    GMRES + GAMG with ``near_null`` (a ``PETSc.NullSpace``, set on the Jacobian matrix
    ``mat``, default the SNES's: call after ``snes.setJacobian``), its tolerances by
    Eisenstat–Walker (:data:`EW_VERSION`) when ``inexact``. With ``model`` (whose
    ``create_mat`` made the Jacobian matrix) the nearly symmetric solve is substructured
    where :func:`substructured_ldlt` applies. Returns the kind chosen."""
    snes.setType(PETSc.SNES.Type.NEWTONLS)
    snes.setTolerances(rtol=settings.newton_rtol, atol=settings.newton_atol,
                       stol=settings.newton_stol, max_it=settings.newton_max_it)
    from .collectives import Collectives
    snes.setConvergenceTest(NewtonTest(settings, Collectives(snes.getComm())))
    prefix = snes.getOptionsPrefix() or ""
    kind = linear_solver_kind(prefix, n_global, near_null)
    if kind == "iterative":
        if near_null is not None:
            P = mat if mat is not None else snes.getJacobian()[1]
            if P is not None:
                P.setNearNullSpace(near_null)
        configure_iterative(snes.getKSP(), near_null)
        if inexact:
            snes.setUseEW(True)
            snes.setParamsEW(version=EW_VERSION)
    elif (nearly_symmetric and not symmetric and not user_chose_linear_solver(prefix)
          and solver_type_for(snes.getComm(), n_global) == "mumps"):
        A, P, _ = snes.getJacobian()
        P = mat if mat is not None else P
        dd = substructured_ldlt(model, P, prefix)
        NearlySymmetric(snes.getKSP(), A if A is not None else P, P, dd)   # kept by its hook
    else:
        configure_direct(snes.getKSP(), n_global, symmetric=symmetric)
    return kind


def factorization(ksp: PETSc.KSP) -> str | None:
    """``"lu"`` or ``"cholesky"`` (the PC type of a direct solve, after ``setFromOptions``),
    ``"cholesky+gmres"`` for :class:`NearlySymmetric` (substructured or not), None for an
    iterative one: recorded
    in the integrator's parameters."""
    pc = ksp.getPC().getType()
    if pc == "python":                          # the substructured LDLᵀ, or a user's PC
        from .substructuring import Substructured
        pc = ("cholesky" if isinstance(ksp.getPC().getPythonContext(), Substructured)
              else None)
    if pc == "cholesky" and ksp.getType() in ("gmres", "fgmres"):
        return "cholesky+gmres"
    return pc if pc in ("lu", "cholesky") else None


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
