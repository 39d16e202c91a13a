"""The assembled mechanical model: M ë + Q_int(e, ė) − Q_ext(t) = 0 over the free coordinates.

A :class:`Model` is built from a scene by :mod:`ancf_petsc.scene.builder`. It holds only the
force terms the scene declares (``model.terms``) and the joint constraints it declares
(``model.constraints``, solved by constraint-aware integrators); every term counts its evaluations, so a
scene without gravity, damping or a load neither builds nor evaluates that term.
Integrators see the model through three calls: :meth:`residual` (R = Q_int − Q_ext),
:meth:`jacobian` (∂R/∂e + shift_v ∂R/∂ė + shift_a M) and the constant :attr:`mass`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from petsc4py import PETSc

from .probes import Probe, midpoint_deformation, observed_nodes, probe_table  # noqa: F401

EV_RESIDUAL = PETSc.Log.Event("ANCF_Residual")
EV_JACOBIAN = PETSc.Log.Event("ANCF_Jacobian")


@dataclass
class Body:
    """One meshed body: element family, its mesh generator and its global node numbers.

    The mesh (:class:`~ancf_petsc.scene.meshing.Mesh`) generates the connectivity and
    reference vectors of any element or node ids; the model's set-up asks only for its
    rank's. :attr:`nodes_e0` and :attr:`conn` generate the whole mesh on each call.
    """

    name: str
    element: object                 # element family module (e.g. elements.beam3d)
    material: dict | None           # the validated material (None for a rigid body)
    node_offset: int = 0            # global id of the body's first node
    mesh: object = None             # scene.meshing.Mesh: generator, geometry, rule, extras
    table: dict = field(default_factory=dict)   # the validated [bodies.<name>] table
    rigid: bool = False             # a rigid body (one reference node)

    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    @property
    def n_elements(self) -> int:
        return self.mesh.n_elements

    @property
    def nodes_e0(self) -> np.ndarray:
        """(n_nodes, vectors_per_node, vdim) of the whole body, generated on each call."""
        return self.mesh.nodes_e0

    @property
    def conn(self) -> np.ndarray:
        """(n_el, nodes_per_element) body-local node ids of the whole body, generated."""
        return self.mesh.conn

    def global_node(self, local: int) -> int:
        return self.node_offset + int(local)

    def element_nodes(self, els) -> np.ndarray:
        """Global node ids (k, nodes_per_element) of body elements ``els`` (a body is the
        element block :class:`~ancf_petsc.assembly.dofmap.DofMap` partitions)."""
        return self.mesh.element_nodes(els) + self.node_offset

    def element_vectors(self, els) -> np.ndarray:
        """Reference element vectors e0 of body elements ``els`` (the family's layout),
        generated for those elements' nodes only."""
        conn = self.mesh.element_nodes(els)
        nodes, local = np.unique(conn, return_inverse=True)
        return self.element.element_vectors(self.mesh.node_vectors(nodes),
                                            local.reshape(conn.shape))


def reference_vectors(bodies, nodes) -> np.ndarray:
    """Reference node vectors e0 (k, vectors_per_node, vdim) of global ``nodes``, generated
    by the bodies' meshes (no whole-mesh array: any rank can ask for any node)."""
    nodes = np.asarray(nodes, dtype=np.int64).reshape(-1)
    starts = np.array([b.node_offset for b in bodies], dtype=np.int64)
    which = np.searchsorted(starts, nodes, side="right") - 1
    shape = bodies[0].mesh.node_vectors(np.zeros(1, np.int64)).shape[1:]
    out = np.empty((nodes.size,) + shape)
    for k in np.unique(which):
        sel = which == k
        out[sel] = bodies[k].mesh.node_vectors(nodes[sel] - starts[k])
    return out


class Model:
    """Free-coordinate model distributed over ``dofmap.comm``."""

    def __init__(self, dofmap, bodies, e_ref_loc, terms, mass, probes=(), scene=None,
                 v0_loc=None, constraints=()):
        self.dofmap = dofmap
        self.comm = dofmap.comm
        self.bodies = bodies
        # the rank's local coordinates (owned + ghost nodes, all their coordinates): the
        # reference configuration and the initial rates; nothing over the whole mesh
        self.e_ref_loc = np.asarray(e_ref_loc, dtype=np.float64)
        self.v0_loc = np.zeros_like(self.e_ref_loc) if v0_loc is None else v0_loc
        self.e_fixed_loc = self.e_ref_loc.copy()            # prescribed values (clamps)
        self._e_ref = None                                  # a whole e_ref set by the user
        self.terms = list(terms)
        self.mass = mass
        self.probes = list(probes)
        self.scene = scene
        # joint constraints C(q, t) = 0 (library Constraint objects; clamps are eliminated and
        # not listed); empty for scenes without joints and rigid bodies
        self.constraints = list(constraints)
        self.e_loc = np.zeros(dofmap.n_local_dofs)
        self.edot_loc = np.zeros(dofmap.n_local_dofs)
        self._zero_loc = np.zeros(dofmap.n_local_dofs)
        self.needs_velocity = any(t.needs_velocity for t in self.terms)
        self._offsets = dofmap.block_offsets()
        self._jvals = None                     # COO values of jacobian_values, made on use
        self._tangent_terms = {name: [t for t in self.terms
                                      if t.has_tangent and t.block.name == name]
                               for name in dofmap.blocks}
        self._chunks = {}
        self.neumann = None
        """A :class:`~.assembly.neumann.NeumannMatrix` that :meth:`jacobian` fills with this
        rank's own share of its target matrix (a substructured solve's), or None."""
        self.residual_calls = 0
        self.jacobian_calls = 0

    # ------------------------------------------------------------------ whole-mesh views
    @property
    def e_ref(self) -> np.ndarray:
        """All coordinates of the whole mesh at the reference configuration (n_nodes · dpn,),
        generated by the meshes on each read (for whole-mesh consumers: joint constraints,
        modal analysis; the set-up uses :attr:`e_ref_loc`). Assigning it replaces the
        reference of the local coordinates too."""
        if self._e_ref is not None:
            return self._e_ref
        return self.reference_coordinates(np.arange(self.dofmap.n_nodes)).reshape(-1)

    def reference_coordinates(self, nodes) -> np.ndarray:
        """Reference coordinates (k, dofs_per_node) of global ``nodes``: generated by the
        meshes, or the rows of an assigned :attr:`e_ref`."""
        dpn = self.dofmap.dofs_per_node
        if self._e_ref is not None:
            return self._e_ref.reshape(-1, dpn)[np.asarray(nodes, dtype=np.int64)]
        return reference_vectors(self.bodies, nodes).reshape(-1, dpn)

    @e_ref.setter
    def e_ref(self, value):
        self._e_ref = np.asarray(value, dtype=np.float64)
        self.e_ref_loc = self._e_ref[self.dofmap.global_ldofs].copy()

    @property
    def v0(self) -> np.ndarray:
        """The initial rates of all coordinates of the whole mesh, on every rank (each owner
        gives its nodes', one Allreduce). Assigning it sets the local rates. Collective."""
        return self.dofmap.whole_from_owned(self.v0_loc, -np.inf)

    @v0.setter
    def v0(self, value):
        self.v0_loc = np.asarray(value, dtype=np.float64)[self.dofmap.global_ldofs].copy()

    # ------------------------------------------------------------------ vectors and matrices
    @property
    def term_names(self) -> list[str]:
        return [t.name for t in self.terms]

    def create_vec(self) -> PETSc.Vec:
        return self.dofmap.create_vec()

    def create_mat(self) -> PETSc.Mat:
        """A new matrix on the model's sparsity pattern (built once per model,
        :mod:`.assembly.pattern`); :meth:`jacobian` assembles into it."""
        return self.dofmap.create_mat()

    @property
    def symmetric_tangent(self) -> bool:
        """Whether J = ∂R/∂e + shift_v ∂R/∂ė + shift_a M is symmetric: no constraint
        equations and only terms with a symmetric tangent (elastic forces, constant loads; not
        damping or a follower pressure). The Newton solves then factor it by LDLᵀ
        (:func:`.integrators.solvers.configure_direct`)."""
        return not self.constraints and all(t.symmetric_tangent for t in self.terms)

    def near_null_space(self) -> PETSc.NullSpace:
        """The rigid-body modes of the ANCF coordinates at the reference configuration, on the
        free coordinates, orthonormalized (the near-null space GAMG needs, :mod:`.integrators.
        solvers`): d translations t (δr = t, gradients unchanged) and the infinitesimal
        rotations ω (3D: three, planar: one) about the centroid c of the nodes,
        δr = ω × (r − c) and δr_i = ω × r_i for every gradient r_i. Collective."""
        dm = self.dofmap
        vdim, dpn = dm.vdim, dm.dofs_per_node
        mpi = self.comm.tompi4py()
        owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
        rows = dm.eq_loc[owned] - dm.rstart
        ld = np.flatnonzero(owned)
        node, vec, comp = ld // dpn, (ld % dpn) // vdim, ld % vdim
        e = self.e_ref_loc.reshape(-1, dpn // vdim, vdim)
        mine = dm.partition.owned_mask()                 # the centroid of all nodes
        c = mpi.allreduce(e[mine, 0].sum(axis=0)) / dm.n_nodes
        v = e[node, vec] - np.where(vec[:, None] == 0, c, 0.0)      # (n, vdim): r − c or r_i
        modes = [((vec == 0) & (comp == k)).astype(float) for k in range(vdim)]
        if vdim == 3:
            for k in range(3):                                        # (e_k × v)_comp
                w = np.cross(np.eye(3)[k], v)
                modes.append(w[np.arange(len(v)), comp])
        else:
            w = np.stack([-v[:, 1], v[:, 0]], axis=1)
            modes.append(w[np.arange(len(v)), comp])
        V = np.zeros((dm.n_owned, len(modes)))
        V[rows] = np.stack(modes, axis=1)
        for _ in range(2):                      # orthonormal: V U Λ^(-1/2) from VᵀV = U Λ Uᵀ
            lam, U = np.linalg.eigh(mpi.allreduce(V.T @ V))
            keep = lam > 1e-12 * lam.max()                        # dependent modes dropped
            V = V @ (U[:, keep] / np.sqrt(lam[keep]))
        vecs = []
        for k in range(V.shape[1]):
            x = self.create_vec()
            x.setArray(V[:, k])
            vecs.append(x)
        return PETSc.NullSpace().create(constant=False, vectors=vecs, comm=self.comm)

    def initial_state(self) -> tuple[PETSc.Vec, PETSc.Vec]:
        """Free coordinates at the reference configuration, and the initial velocities."""
        x, v = self.create_vec(), self.create_vec()
        dm = self.dofmap
        owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
        rows = dm.eq_loc[owned].astype(PETSc.IntType)
        x.setValues(rows, self.e_ref_loc[owned])
        v.setValues(rows, self.v0_loc[owned])
        x.assemble()
        v.assemble()
        return x, v

    # ------------------------------------------------------------------ evaluation
    def _gather(self, x, xdot):
        self.dofmap.gather(x, self.e_fixed_loc, self.e_loc)
        if self.needs_velocity:
            if xdot is None:                      # static: no rates
                self.edot_loc[:] = 0.0
            else:
                self.dofmap.gather(xdot, self._zero_loc, self.edot_loc)

    def kinetic_energy(self, v: PETSc.Vec) -> float:
        """½ vᵀ M v over the free coordinates (eliminated ones are at rest). Collective."""
        Mv = v.duplicate()
        self.mass.mat.mult(v, Mv)
        out = 0.5 * v.dot(Mv)
        Mv.destroy()
        return out

    def residual(self, t: float, x: PETSc.Vec, xdot: PETSc.Vec | None, f: PETSc.Vec):
        """f = Q_int(e, ė) − Q_ext(t) over the free coordinates."""
        EV_RESIDUAL.begin()
        self.residual_calls += 1
        self._gather(x, xdot)
        dm = self.dofmap
        w = dm.begin_residual()
        with w.localForm() as lf:
            r = lf.getArray()
            for term in self.terms:
                term.add_residual(t, self.e_loc, self.edot_loc, r, dm)
        dm.end_residual(w, f)
        EV_RESIDUAL.end()

    def term_residual(self, t: float, x: PETSc.Vec, xdot: PETSc.Vec | None, terms,
                      f: PETSc.Vec):
        """f = Σ sign·Q of the given ``terms`` only (their part of R; not counted as a residual
        evaluation: used by the energy accounting, :mod:`ancf_petsc.energy`). Collective."""
        self._gather(x, xdot)
        dm = self.dofmap
        w = dm.begin_residual()
        with w.localForm() as lf:
            r = lf.getArray()
            for term in terms:
                term.add_residual(t, self.e_loc, self.edot_loc, r, dm)
        dm.end_residual(w, f)

    def strain_energy(self, x: PETSc.Vec, terms=None) -> float:
        """U = Σ ∫ W dV0 of the elastic terms (each with ``strain_energy``; default: every term
        that has one), summed over the ranks' elements. Collective."""
        self.dofmap.gather(x, self.e_fixed_loc, self.e_loc)
        terms = [t for t in self.terms if hasattr(t, "strain_energy")] if terms is None else terms
        local = sum(float(t.strain_energy(self.e_loc)) for t in terms)
        return self.comm.tompi4py().allreduce(local)

    CHUNK_BYTES = 8 << 20
    """Size of the element-matrix buffer of :meth:`jacobian` (the elements of a block are
    done in chunks of this many bytes of matrices, added into J as they are made)."""

    def jacobian(self, t, x, xdot, shift_v: float, shift_a: float, J: PETSc.Mat):
        """J = ∂R/∂e + shift_v ∂R/∂ė + shift_a M on a matrix of :meth:`create_mat`: element
        matrices made a chunk at a time and added straight into J's values (no element
        matrices kept, no COO map), then M's values added. Collective."""
        EV_JACOBIAN.begin()
        self.jacobian_calls += 1
        self._gather(x, xdot)
        pattern = self.dofmap.pattern
        v = pattern.begin(J)
        for name, terms in self._tangent_terms.items():
            for term in terms:
                term.tangent_calls += 1
            n = len(self.dofmap.blocks[name])
            if not terms or n == 0:
                continue
            buf = self._chunk_buffer(self.dofmap.blocks[name].n_dof)
            for lo in range(0, n, buf.shape[0]):
                K = buf[: min(buf.shape[0], n - lo)]
                for k, term in enumerate(terms):
                    term.add_tangents(t, self.e_loc, self.edot_loc, K, shift_v, k == 0,
                                      slice(lo, lo + K.shape[0]))
                pattern.add(v, name, lo, K)
        if self.neumann is not None and J.handle == self.neumann.target:
            self.neumann.capture(v, shift_a, self.mass)     # the rank's own share, first
        if shift_a != 0.0:
            v.axpy(shift_a, pattern.values_of(self.mass.mat))
        pattern.end(J, v)
        EV_JACOBIAN.end()

    def _chunk_buffer(self, n_dof: int) -> np.ndarray:
        """The element-matrix buffer (n, n_dof, n_dof) of :meth:`jacobian`."""
        if n_dof not in self._chunks:
            n = max(1, self.CHUNK_BYTES // (8 * n_dof * n_dof))
            self._chunks[n_dof] = np.empty((n, n_dof, n_dof))
        return self._chunks[n_dof]

    def warm_up(self):
        """Evaluate every kernel once (JIT compilation, first-touch allocation) and reset the
        evaluation counters, so that run timings and counts measure the integration only.
        The mass term is left out (shift_a = 0: a numpy axpy, nothing to compile), so that a
        run that never uses M does not assemble it."""
        x, v = self.initial_state()
        f, J = self.create_vec(), self.create_mat()
        self.residual(0.0, x, v, f)
        self.jacobian(0.0, x, v, 1.0, 0.0, J)
        for o in (x, v, f, J):
            o.destroy()
        self.residual_calls = self.jacobian_calls = 0
        for t in self.terms:
            t.reset_counters()

    def inadmissible_element(self, x: PETSc.Vec):
        """Why the state ``x`` is not physical, as (body, element, kind, value, bound), or None:
        kind ``"inverted"`` for the element with the smallest det J ≤ 0 at a quadrature point
        (value det J, NaN for non-finite coordinates, bound 0); else ``"compressed"`` /
        ``"stretched"`` for the element whose smallest / largest principal stretch lies
        outside its law's ``stretch_range`` (value the stretch, bound the range's end).
        The same answer on every rank (collective: one allgather of each rank's candidates,
        picked in rank order)."""
        self.dofmap.gather(x, self.e_fixed_loc, self.e_loc)
        hits = []
        for term in self.terms:
            if not hasattr(term, "extremes"):
                continue
            (d, el_d), (lo, el_lo), (hi, el_hi) = term.extremes(self.e_loc)
            name, (rlo, rhi) = term.block.name, term.stretch_range
            if not d > 0.0:
                hits.append((0, -np.inf if d != d else d, name, el_d, "inverted", d, 0.0))
            if lo < rlo:
                hits.append((1, lo / rlo, name, el_lo, "compressed", lo, rlo))
            if hi > rhi:
                hits.append((1, rhi / hi, name, el_hi, "stretched", hi, rhi))
        best = min(hits, default=None)    # inversions first, then the farthest out of range
        if self.comm.getSize() > 1:
            found = [h for h in self.comm.tompi4py().allgather(best) if h is not None]
            best = min(found, default=None)
        return None if best is None else best[2:]

    # ------------------------------------------------------------------ output
    def probe_values(self, x: PETSc.Vec) -> np.ndarray:
        """All probe values, identical on every rank; collective (one Allreduce).

        Row k holds probe k's ``len(columns)`` values (:mod:`ancf_petsc.probes`); a probe with
        fewer columns than the widest one (a midpoint_deformation next to 3D positions) is
        padded with NaN. The observed nodes' coordinates are gathered from their owner ranks,
        so any partition works.
        """
        if not self.probes:
            return np.zeros((0, self.dofmap.vdim))
        dm = self.dofmap
        shape = (-1, dm.dofs_per_node // dm.vdim, dm.vdim)
        nodes = observed_nodes(self.probes)
        e = self._node_coordinates(x, nodes).reshape(shape)
        e_ref = self.reference_coordinates(nodes).reshape(shape)
        return probe_table(self.probes, nodes, e, e_ref)

    def _node_coordinates(self, x: PETSc.Vec, nodes: np.ndarray) -> np.ndarray:
        """All coordinates (len(nodes), dofs_per_node) of global ``nodes``, on every rank:
        each owner rank fills its rows, one Allreduce sums them. Collective."""
        dm = self.dofmap
        dpn = dm.dofs_per_node
        dm.gather(x, self.e_fixed_loc, self.e_loc)
        out = np.zeros((len(nodes), dpn))
        mine = np.flatnonzero(dm.owns(nodes))
        if mine.size:
            ln = dm.local_node_index(nodes[mine])
            for row, n in zip(mine, ln):
                out[row] = self.e_loc[n * dpn: (n + 1) * dpn]
        total = np.empty_like(out)
        self.comm.tompi4py().Allreduce(out, total)
        return total

    def field_cells(self) -> list[tuple[str, str, np.ndarray]]:
        """The cells of field output (:mod:`.io.fields`): (body, element family, global node
        connectivity (n_el, nodes_per_element)) of every ANCF body, in body order: the whole
        mesh's, generated for the rank that writes the topology."""
        return [(b.name, b.element.NAME, b.conn + b.node_offset)
                for b in self.bodies if not b.rigid]

    def field_values(self, x: PETSc.Vec):
        """Nodal positions r of every node (n_nodes, vdim) and the element measures
        (:mod:`.kernels.measures`: mean det J, mean ‖ε‖) of every cell of
        :meth:`field_cells` (n_cells, 2), gathered on rank 0 (None elsewhere). Each rank
        contributes its owned nodes and its elements. Collective."""
        from .kernels.measures import MEASURES

        dm = self.dofmap
        dpn, vdim = dm.dofs_per_node, dm.vdim
        dm.gather(x, self.e_fixed_loc, self.e_loc)
        owned = np.flatnonzero(dm.partition.owned_mask())
        nodes = dm.local_nodes[owned]
        r = self.e_loc.reshape(-1, dpn)[owned, :vdim]
        internal = {t.block.name: t for t in self.terms if hasattr(t, "G") and t.kind == "internal"}
        cells, ids, offset = [], [], 0
        for k, b in enumerate(b for b in self.bodies if not b.rigid):
            name = b.name
            els = dm.partition.elements[k]          # this rank's cells (body element ids)
            term = internal[name]
            out = np.zeros((len(term.block), 2))
            if len(out):
                MEASURES[vdim](self.e_loc.reshape(-1, vdim), term.block.conn_nv, term.G,
                               term.wdet, out)
            cells.append(out)
            ids.append(offset + els)
            offset += b.n_elements
        parts = self.comm.tompi4py().gather((nodes, r, ids, cells), root=0)
        if parts is None:
            return None
        positions = np.full((dm.n_nodes, vdim), np.nan)
        measures = np.full((offset, 2), np.nan)
        for nodes, r, ids, cells in parts:
            positions[nodes] = r
            for i, c in zip(ids, cells):
                measures[i] = c
        return positions, measures

    def jacobian_values(self, t, x, xdot, shift_v: float, shift_a: float) -> np.ndarray:
        """COO values of J = ∂R/∂e + shift_v ∂R/∂ė + shift_a M on ``dofmap.coo_pattern()``,
        without a Mat (for integrators embedding J in a larger matrix, e.g. ts_alpha's
        augmented system). Returns an internal buffer, overwritten by the next call; counted
        as a Jacobian evaluation like :meth:`jacobian`."""
        EV_JACOBIAN.begin()
        self.jacobian_calls += 1
        self._gather(x, xdot)
        if self._jvals is None:
            self._jvals = np.zeros(self._offsets["_total"])
        vals = self._jvals
        fresh = set(self.dofmap.blocks)      # blocks not yet written: the first term replaces
        for term in self.terms:
            if term.has_tangent:
                name = term.block.name
                term.add_jacobian(t, self.e_loc, self.edot_loc, vals, self._offsets[name],
                                  shift_v, replace=name in fresh)
                fresh.discard(name)
        for name in fresh:                   # blocks without a tangent term (rigid bodies)
            o, b = self._offsets[name], self.dofmap.blocks[name]
            vals[o: o + len(b) * b.n_dof ** 2] = 0.0
        if shift_a != 0.0:
            self.mass.add_to(vals, shift_a)
        EV_JACOBIAN.end()
        return vals
