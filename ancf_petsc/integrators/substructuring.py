"""Substructuring: the LDLᵀ of a nearly symmetric tangent by non-overlapping domain
decomposition, one sequential factorization per rank (a PETSc ``PCPYTHON`` context).

Rank r's elements give its Neumann matrix A_r over its local form
(:mod:`~ancf_petsc.assembly.neumann`: A = Σ_r P_r A_r P_rᵀ). Its interface Γ_r: the ghost
coordinates and the owned coordinates that another rank holds as ghosts; every other
coordinate is interior to r (touched by r's elements alone), so A_r's interior rows are A's.
MUMPS on the rank alone (COMM_SELF) factors A_r's upper triangle by LDLᵀ without pivoting
(SYM = 1, :func:`~.solvers.factor_without_pivoting`) with Γ_r as its Schur variables, which
yields S_r = A_ΓΓ,r − A_ΓI,r A_II,r⁻¹ A_IΓ,r; the interface matrix S = Σ_r S_r is summed
densely (Allreduce) and factored by LAPACK (PETSc's dense LU) on every rank. Applying it to b:

    y_I = A_II⁻¹ b_I,   S u_Γ = b_Γ − Σ_r A_ΓI,r y_r,   u_I = A_II⁻¹ (b_I − A_IΓ u_Γ)

(block elimination; ICNTL(26) = 0: MUMPS solves with A_II alone). With exact arithmetic
this is the inverse of the symmetric matrix whose every rank's share is the upper triangle
of A_r in local-form order, so it replaces MUMPS's distributed LDLᵀ as the preconditioner of
:class:`~.solvers.NearlySymmetric`'s flexible GMRES: the ranks' factorizations need no
communication and are balanced by the partition (docs/notes.md, *substructuring*; measured
in scripts/bench_schur_dd.py). The dense interface limits it to a short interface
(:data:`INTERFACE_MAX`), i.e. few ranks and a partition with a short cut.

``MatFactorSetSchurIS`` and ``MatFactorGetSchurComplement`` are not in petsc4py: they are
called through ctypes on the libpetsc that petsc4py loaded.
"""

from __future__ import annotations

import ctypes

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ..assembly.neumann import NeumannMatrix

__all__ = ["INTERFACE_MAX", "interface", "libpetsc", "Substructured"]

INTERFACE_MAX = 1500
"""Largest interface (coordinates, all ranks together) for a substructured solve: the
dense interface matrix is n² doubles on every rank and its LU 2n³/3 flops. On the
10⁴-plate tire on 2 ranks (scripts/bench_schur_dd.py --ldlt) the graph partition's
interface of 1,176 took 0.04 s and the solve gained; the blocks partition's 2,400 took
0.37 s, and it lost."""

EV_FACTOR = PETSc.Log.Event("ANCF_DDFactor")          # the rank's LDLᵀ and S_r
EV_INTERFACE = PETSc.Log.Event("ANCF_DDInterface")    # S = Σ_r S_r and its LU
EV_APPLY = PETSc.Log.Event("ANCF_DDApply")

_VP = ctypes.c_void_p
_lib = None


def libpetsc() -> ctypes.CDLL:
    """The libpetsc that petsc4py loaded (its path from /proc/self/maps)."""
    global _lib
    if _lib is None:
        with open("/proc/self/maps") as f:
            path = next(line.split()[-1] for line in f if "libpetsc.so" in line)
        _lib = ctypes.CDLL(path)
    return _lib


def _check(code: int, what: str):
    if code != 0:
        raise RuntimeError(f"substructuring: {what} failed (PETSc error {code})")


def interface(dofmap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This rank's interface Γ_r: (its local-form indices, ascending; their global equations;
    the global equations of the whole interface, ascending). Collective."""
    n_own = dofmap.n_owned
    v = dofmap.create_vec()
    with v.localForm() as lf:
        a = lf.getArray()
        a[:n_own] = 0.0
        a[n_own:] = 1.0
    v.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    shared = np.flatnonzero(v.getArray(readonly=True) > 0.0)
    v.destroy()
    n_ghost = np.asarray(dofmap.ghosts).size
    lf_idx = np.concatenate([shared, n_own + np.arange(n_ghost)]).astype(PETSc.IntType)
    geq = np.concatenate([dofmap.rstart + shared,
                          np.asarray(dofmap.ghosts, dtype=np.int64)]).astype(np.int64)
    whole = np.concatenate(dofmap.comm.tompi4py().allgather(dofmap.rstart + shared))
    return lf_idx, geq, whole.astype(np.int64)


class Substructured:
    """The ``PCPYTHON`` context of the substructured LDLᵀ (module docstring) for the Newton
    solves of ``model`` on the tangent matrix ``J`` (:meth:`Model.create_mat`); ``prefix``:
    the rank's MUMPS factor reads ``-<prefix>dd_mat_mumps_*`` (AMF ordering by default).
    Collective. The model fills the Neumann matrix at every assembly of ``J``
    (``Model.neumann``) until :meth:`destroy`.

    :attr:`failure`: after a set-up, None, or MUMPS's (INFOG(1), INFOG(2)) of the first rank
    whose factorization failed; the PC then reports ``SUBPC_ERROR``."""

    def __init__(self, model, J: PETSc.Mat, prefix: str = "",
                 gamma: tuple | None = None):
        dm = model.dofmap
        self.comm = dm.comm.tompi4py()
        self.model = model
        self.n_owned = dm.n_owned
        self.gamma, geq, whole = interface(dm) if gamma is None else gamma
        self.n_interface = whole.size
        self.pos = np.searchsorted(whole, geq)
        if geq.size and not np.array_equal(whole[np.minimum(self.pos, whole.size - 1)], geq):
            raise RuntimeError("substructuring: a ghost coordinate is on no rank's interface")
        self.owned_gamma = self.gamma < self.n_owned
        self.neumann = NeumannMatrix(dm, J)
        n = self.neumann.n_local
        self.interior = np.ones(n, dtype=bool)
        self.interior[self.gamma] = False
        model.neumann = self.neumann
        self.ksp = PETSc.KSP().create(PETSc.COMM_SELF)
        self.ksp.setOptionsPrefix(prefix + "dd_")
        self.ksp.setOperators(self.neumann.mat)
        self.ksp.setType(PETSc.KSP.Type.PREONLY)
        pc = self.ksp.getPC()
        pc.setType(PETSc.PC.Type.CHOLESKY)
        pc.setFactorSolverType("mumps")
        from .solvers import MUMPS_OPTIONS, factor_without_pivoting
        factor_without_pivoting(pc)
        self.F = pc.getFactorMatrix()
        self.F.setMumpsIcntl(7, MUMPS_OPTIONS["mat_mumps_icntl_7"])
        self._schur_is = PETSc.IS().createGeneral(self.gamma, comm=PETSc.COMM_SELF)
        _check(libpetsc().MatFactorSetSchurIS(_VP(self.F.handle), _VP(self._schur_is.handle)),
               "MatFactorSetSchurIS")
        self.ksp.setFromOptions()
        self.lu = None
        self.failure = None
        self.setups = 0
        self._w = PETSc.Vec().createSeq(n, comm=PETSc.COMM_SELF)
        self._y, self._Aw = self._w.duplicate(), self._w.duplicate()
        self._b = np.zeros(n)
        self._g = PETSc.Vec().createSeq(self.n_interface, comm=PETSc.COMM_SELF)
        self._u = self._g.duplicate()

    # ------------------------------------------------------------------ PCPYTHON
    def setUp(self, pc):
        """Factor A_r with its Schur complement, sum S and factor it (collective)."""
        from .solvers import mumps_failure

        self.setups += 1
        EV_FACTOR.begin()
        self.ksp.setUp()
        failed = mumps_failure(self.ksp.getPC())
        S_r = None if failed else self._schur()
        EV_FACTOR.end()
        first = self.comm.allreduce(self.comm.Get_rank() if failed else self.comm.Get_size(),
                                    op=MPI.MIN)
        if first < self.comm.Get_size():
            self.failure = self.comm.bcast(failed, root=first)
            if self.lu:
                self.lu.destroy()
            self.lu = None
            pc.setFailedReason(PETSc.PC.FailedReason.SUBPC_ERROR)
            return
        self.failure = None
        self.F.setMumpsIcntl(26, 0)               # solves with A_II alone (PETSc resets it)
        EV_INTERFACE.begin()
        n = self.n_interface
        S = np.zeros((n, n), order="F")
        S[np.ix_(self.pos, self.pos)] += S_r
        self.comm.Allreduce(MPI.IN_PLACE, S)
        if self.lu:
            self.lu.destroy()
        self.lu = PETSc.Mat().createDense((n, n), array=S, comm=PETSc.COMM_SELF)
        self.lu.factorLU(*self.lu.getOrdering(PETSc.Mat.OrderingType.NATURAL))  # LAPACK getrf
        self._S = S                               # the factors' storage
        EV_INTERFACE.end()

    def _schur(self) -> np.ndarray:
        """S_r from MUMPS (its lower triangle holds it, SYM = 1), symmetric."""
        lib, k = libpetsc(), self.gamma.size
        S_h, status = _VP(), ctypes.c_int()
        _check(lib.MatFactorGetSchurComplement(_VP(self.F.handle), ctypes.byref(S_h),
                                               ctypes.byref(status)), "MatFactorGetSchurComplement")
        ptr = ctypes.POINTER(ctypes.c_double)()
        lib.MatDenseGetArrayRead(S_h, ctypes.byref(ptr))
        S_r = np.ctypeslib.as_array(ptr, shape=(k * k,)).reshape(k, k, order="F")
        S_r = np.tril(S_r) + np.tril(S_r, -1).T
        lib.MatDenseRestoreArrayRead(S_h, ctypes.byref(ptr))
        _check(lib.MatFactorRestoreSchurComplement(_VP(self.F.handle), ctypes.byref(S_h),
                                                   status), "MatFactorRestoreSchurComplement")
        return S_r

    def apply(self, pc, x, y):
        """y = the substructured inverse applied to x (collective)."""
        if not self.lu:                           # a failed set-up: no preconditioner
            y.set(0.0)
            return
        EV_APPLY.begin()
        n_own, g_idx, inner = self.n_owned, self.gamma, self.interior
        b = self._b
        b[:n_own] = x.getArray(readonly=True)
        b[n_own:] = 0.0
        w, yv, Aw = self._w, self._y, self._Aw
        w.setArray(np.where(inner, b, 0.0))
        self.F.solve(w, yv)                       # y_I = A_II⁻¹ b_I
        w.setArray(np.where(inner, yv.getArray(readonly=True), 0.0))
        self.neumann.mat.mult(w, Aw)
        g = np.zeros(self.n_interface)
        g[self.pos[self.owned_gamma]] += b[g_idx[self.owned_gamma]]   # b_Γ, once (owner)
        g[self.pos] -= Aw.getArray(readonly=True)[g_idx]             # − Σ_r A_ΓI,r y_r
        self.comm.Allreduce(MPI.IN_PLACE, g)
        self._g.setArray(g)
        self.lu.solve(self._g, self._u)
        u_gamma = self._u.getArray(readonly=True)
        z = np.zeros_like(b)
        z[g_idx] = u_gamma[self.pos]
        w.setArray(z)
        self.neumann.mat.mult(w, Aw)
        w.setArray(np.where(inner, b - Aw.getArray(readonly=True), 0.0))
        self.F.solve(w, yv)                       # u_I = A_II⁻¹ (b_I − A_IΓ u_Γ)
        u = np.where(inner, yv.getArray(readonly=True), z)
        y.setArray(u[:n_own])
        EV_APPLY.end()

    def view(self, pc, viewer):
        viewer.printfASCII(f"  substructured LDLᵀ: interface {self.n_interface} coordinates, "
                           f"this rank {self.neumann.n_local} local ({self.gamma.size} on "
                           f"the interface)\n")

    def destroy(self, pc=None):
        """Stop filling the Neumann matrix and free the rank's factor (once; the PC calls it
        again when it is destroyed)."""
        if self.lu is False:
            return
        if self.model.neumann is self.neumann:
            self.model.neumann = None
        for o in (self.ksp, self._schur_is, self._w, self._y, self._Aw, self._g, self._u,
                  self.lu or None):
            if o is not None:
                o.destroy()
        self.neumann.destroy()
        self.lu = False                           # destroyed
