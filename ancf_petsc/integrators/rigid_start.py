"""Initial velocities of a mechanism that starts moving as a rigid whole (t = 0).

A scene gives initial velocities v0 for some bodies (often none) and drivers whose C_t ≠ 0
(a crank turned at ω). The velocity-level constraints C_q q̇ = −C_t (eq. 19) must hold at
t = 0, but which consistent q̇ a run starts from matters: projecting v0 onto the constraints
in the kinetic-energy norm (``initial_velocity = "projection"``) or keeping the independent
velocities (eq. 19, ``"independent"``) both give a flexible body a *deformation rate* where
a driver meets a body at rest — measured on the §8.5 slider crank without hand-written
velocities: the connecting rod's midpoint transverse deformation reaches 11.7 mm in 0.1 s
instead of ~0.5 mm.

``"rigid"`` (the default) completes v0 with the rigid motion of the bodies that the
constraints ask for:

    q̇ = v0 + R θ,   θ = argmin ½ θᵀ (Rᵀ M R) θ  subject to  C_q R θ = −(C_q v0 + C_t)

(least squares if no rigid motion satisfies it), where the columns of R are the rigid
velocity fields of each group of bodies (bodies sharing nodes move together): a translation
u moves every position vector r by u; a rotation ω moves r by ω × r and every gradient or
frame vector g by ω × g (planar: ω e_z). A group whose eliminated coordinates (clamps)
would move keeps only the fields that leave them at rest (the null space of those rows).
The result is then projected onto the constraints in the kinetic-energy norm
(:meth:`~.tlismni_core.TLISMNICore.project_velocities`), which changes nothing when the rigid
motion is consistent and removes what least squares left otherwise. Velocities v0 that are
already consistent are kept (θ = 0).

Every reduction is over arrays identical on all ranks or a reproducible sum
(:mod:`.collectives`), so the start does not depend on the number of ranks.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from .collectives import Collectives

__all__ = ["RigidStart", "rigid_basis", "rigid_velocities"]


def rigid_basis(x: np.ndarray, is_point: np.ndarray, axis: np.ndarray, vdim: int) -> np.ndarray:
    """Rigid velocity fields at local coordinates: (n, 3) planar (u_x, u_y, ω) or (n, 6) in
    3D (u_x, u_y, u_z, ω_x, ω_y, ω_z). ``x``: the node vector each coordinate belongs to
    (n, vdim); ``is_point``: the coordinate is a component of a position vector (translations
    move it); ``axis``: its component index."""
    n = x.shape[0]
    rows = np.arange(n)
    if vdim == 2:
        F = np.zeros((n, 3))
        F[rows, axis] = is_point
        F[:, 2] = np.where(axis == 0, -x[:, 1], x[:, 0])          # e_z × x
        return F
    F = np.zeros((n, 6))
    F[rows, axis] = is_point
    for k in range(3):                                             # (e_k × x)_axis
        e = np.zeros(3)
        e[k] = 1.0
        F[:, 3 + k] = np.cross(e, x)[rows, axis]
    return F


class RigidStart:
    """The rigid completion of initial velocities for ``model`` and its constraint set ``cs``
    (module docstring). Collective."""

    def __init__(self, model, cs):
        self.model, self.cs = model, cs
        self.coll = Collectives(model.comm)
        dm = model.dofmap
        self.dm = dm
        self.groups = self._groups()

    # ------------------------------------------------------------------ body groups
    def _groups(self) -> np.ndarray:
        """Group index of each local node (bodies sharing a node form one group)."""
        dm, mpi = self.dm, self.model.comm.tompi4py()
        names = list(dm.blocks)
        big = len(names)
        first = np.full(dm.n_nodes, big, dtype=np.int64)
        local_sets = []
        for b, name in enumerate(names):
            ln = np.unique(dm.blocks[name].conn)
            gn = dm.local_nodes[ln]
            local_sets.append((b, ln, gn))
            first[gn] = np.minimum(first[gn], b)
        glob = np.empty_like(first)
        mpi.Allreduce(first, glob, op=MPI.MIN)
        first = glob
        pairs = {(b, int(f)) for b, _, gn in local_sets for f in np.unique(first[gn]) if f != b}
        pairs = set().union(*mpi.allgather(pairs))
        parent = list(range(big))

        def find(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for a, b in sorted(pairs):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        roots = sorted({find(b) for b in range(big)})
        group_of_block = np.array([roots.index(find(b)) for b in range(big)], dtype=np.int64)
        self.n_groups = len(roots)
        node_group = np.full(dm.local_nodes.size, -1, dtype=np.int64)
        for b, ln, _ in local_sets:
            node_group[ln] = group_of_block[b]
        return node_group

    # ------------------------------------------------------------------ the fields
    def basis(self, q) -> list[np.ndarray]:
        """Owned free-coordinate arrays of the admissible rigid fields at the coordinates q
        (a free-coordinate Vec): per group its translations and rotations, restricted to the
        combinations that leave the group's eliminated coordinates at rest."""
        dm, m = self.dm, self.model
        e = np.empty(dm.n_local_dofs)
        dm.gather(q, m.e_fixed_loc, e)
        dpn, vdim = dm.dofs_per_node, dm.vdim
        nb = 3 if vdim == 2 else 6
        ldof = np.arange(dm.n_local_dofs)
        node, comp = ldof // dpn, ldof % dpn
        vec, axis = comp // vdim, comp % vdim
        x = e.reshape(-1, vdim)[node * (dpn // vdim) + vec]
        F = rigid_basis(x, (vec == 0).astype(float), axis, vdim)
        eq, g = dm.eq_loc, self.groups[node]
        owned = (eq >= dm.rstart) & (eq < dm.rend)
        mine = dm.partition.owned_mask()[node]
        out = []
        for grp in range(self.n_groups):
            sel = g == grp
            fixed = sel & (eq < 0) & mine                  # eliminated, counted once
            E = F[fixed]
            EtE = np.stack([[self.coll.sum(E[:, i] * E[:, j]) for j in range(nb)]
                            for i in range(nb)])
            w, V = np.linalg.eigh(EtE)
            N = V[:, w <= 1e-12 * max(w.max(initial=0.0), 1.0)]  # fields at rest there
            Fo = np.zeros((dm.n_owned, nb))
            keep = sel & owned
            Fo[eq[keep] - dm.rstart] = F[keep]
            has = self.coll.max(float(np.abs(Fo).max(initial=0.0))) > 0.0
            if has:
                out += [Fo @ N[:, j] for j in range(N.shape[1])]
        return out

    # ------------------------------------------------------------------ the completion
    def complete(self, t: float, q, v0, out):
        """out = v0 + R θ (module docstring); returns the number of rigid fields used.
        ``q``: consistent coordinates (Vec); ``v0``, ``out``: free-coordinate Vecs."""
        cs, coll, mass = self.cs, self.coll, self.model.mass.mat
        cols = self.basis(q)
        v0.copy(out)
        if not cols or cs.m == 0:
            return 0
        qn = cs.gather(q)
        cs.update_cq(t, qn)
        b = -self._rows(cs.cq_mult(cs.gather(v0)) + cs.ct_values(t, qn))
        if not np.abs(b).max(initial=0.0) > 0.0:
            return 0                                       # v0 already consistent
        A = np.stack([self._rows(cs.cq_mult(cs.gather(c))) for c in cols], axis=1)
        w = self.model.create_vec()
        MR = []
        for c in cols:
            w.setArray(c)
            Mw = w.duplicate()
            mass.mult(w, Mw)
            MR.append(Mw.getArray(readonly=True).copy())
            Mw.destroy()
        w.destroy()
        k = len(cols)
        S = np.array([[coll.sum(cols[i] * MR[j]) for j in range(k)] for i in range(k)])
        S = 0.5 * (S + S.T)
        L = np.linalg.cholesky(S + 1e-14 * np.trace(S) / k * np.eye(k))
        # θ = L⁻ᵀ φ with φ the minimum-norm least-squares solution of (A L⁻ᵀ) φ = b
        B = np.linalg.solve(L, A.T).T
        phi = np.linalg.lstsq(B, b, rcond=1e-12)[0]
        theta = np.linalg.solve(L.T, phi)
        a = out.getArray()
        for th, c in zip(theta, cols):
            a += th * c
        out.stateIncrease()
        return k

    def _rows(self, owned_rows: np.ndarray) -> np.ndarray:
        """The full m-vector on every rank from each rank's owned rows (exact: one
        contribution per entry)."""
        cs = self.cs
        full = np.zeros(cs.m)
        full[cs.mstart:cs.mend] = owned_rows
        total = np.empty_like(full)
        self.model.comm.tompi4py().Allreduce(full, total, op=MPI.SUM)
        return total


def rigid_velocities(core, t, q, v0, qn, out):
    """The start velocities of ``initial_velocity = "rigid"``: v0 completed by the rigid
    motion (:class:`RigidStart`), then projected onto the velocity constraints in the
    kinetic-energy norm by the TLISMNI ``core`` (``qn``: its gathered q). Collective."""
    w = v0.duplicate()
    try:
        RigidStart(core.model, core.cs).complete(t, q, v0, w)
        return core.project_velocities(t, q, w, qs=qn, out=out)
    finally:
        w.destroy()
