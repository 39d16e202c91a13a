"""The PETSc side of the degree-of-freedom map: owned and ghost coordinates, ghosted Vecs,
the model matrices' pattern (:mod:`.pattern`) and the COO layout of element matrices (for
integrators that embed the model's matrices in larger ones).

A state vector (PETSc ``Vec``) holds the free coordinates only; each rank sees its local
nodes (owned + ghost) through the local form of a ghosted Vec. Element kernels work on the
rank-local *full* coordinate array ``e_loc`` (free values scattered over the fixed ones).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from ..elements.connectivity import node_vector_connectivity
from .mesh_partition import fixed_coordinates, partition_mesh
from .pattern import MatrixPattern
from .scatter import gather_free, scatter_add

INT = PETSc.IntType


class ElementBlock:
    """The rank-local part of one block of elements of the same family (one body)."""

    def __init__(self, name, conn_local, dofs_per_node, vectors_per_node, eq_loc):
        self.name = name
        self.conn = np.ascontiguousarray(conn_local, dtype=np.int64)   # local node ids
        vdim = dofs_per_node // vectors_per_node
        # node-vector indices into e_loc.reshape(-1, vdim), element order [node][vector];
        # the same expansion of node vectors into their components gives the local dofs
        self.conn_nv = node_vector_connectivity(self.conn, vectors_per_node)
        self.ldofs = node_vector_connectivity(self.conn_nv, vdim)
        self.eq = eq_loc[self.ldofs]                                        # global equations
        self.n_dof = self.ldofs.shape[1]

    def __len__(self):
        return self.conn.shape[0]


class DofMap:
    """Ownership, ghosting and assembly patterns for a mesh distributed over ``comm``.

    Parameters
    ----------
    comm : PETSc communicator.
    blocks : dict name -> element block: an object with ``n_elements`` and
        ``element_nodes(els)`` (global node ids; a scene mesh generates them) or a
        connectivity array (n_elements, nodes_per_element). Each rank asks only for its
        elements (:func:`.mesh_partition.partition_mesh`).
    n_nodes, dofs_per_node, vectors_per_node : nodal layout (node = vectors_per_node vectors).
    fixed : the eliminated (prescribed) coordinates: their sorted global ids, or a boolean
        mask over all coordinates.
    node_blocks : optional dict name -> global node groups (n_groups, nodes_per_group): blocks
        that are not elements but couple the coordinates of a few nodes (e.g. the mass M̄ of a
        rigid-body reference node, one group of one node). They take no part in the element
        partition; each group lives on the rank owning its first node (all its nodes must be
        local there), so a node block is assembled exactly once. They follow the element
        blocks in ``blocks``, in the COO pattern and in :meth:`block_offsets`.
    partition : element partition, "blocks" (contiguous) or "graph" (:mod:`.mesh_partition`);
        ``partition_quality`` and ``partitioner`` say what it costs and what made it.
    """

    def __init__(self, comm, blocks: dict, n_nodes: int, dofs_per_node: int,
                 vectors_per_node: int, fixed: np.ndarray, node_blocks: dict | None = None,
                 partition: str = "blocks"):
        self.comm = comm
        self.dofs_per_node = dofs_per_node
        self.vectors_per_node = vectors_per_node
        self.vdim = dofs_per_node // vectors_per_node
        self.n_nodes = n_nodes
        names = list(blocks)
        fixed = fixed_coordinates(fixed, n_nodes * dofs_per_node)
        part, local_conn, self.partition_quality, self.partitioner = partition_mesh(
            comm, [blocks[n] for n in names], n_nodes, dofs_per_node, fixed, partition)
        self.partition, self.partition_method = part, partition
        self.rstart, self.rend = int(part.ranges[part.rank]), int(part.ranges[part.rank + 1])
        self.n_owned, self.n_global = part.n_owned, part.n_global
        self.local_nodes = part.local_nodes
        dpn = dofs_per_node
        gdofs = (self.local_nodes[:, None] * dpn + np.arange(dpn)).ravel()
        self.global_ldofs = gdofs                       # global coordinate id of each local dof
        self.eq_loc = part.eq_loc                       # equation of each local dof (-1 fixed)
        free = self.eq_loc >= 0
        owned = free & (self.eq_loc >= self.rstart) & (self.eq_loc < self.rend)
        ghost_eq = np.unique(self.eq_loc[free & ~owned])
        self.ghosts = ghost_eq.astype(INT)
        lf = np.full(self.eq_loc.shape, -1, dtype=np.int64)
        lf[owned] = self.eq_loc[owned] - self.rstart
        lf[free & ~owned] = self.n_owned + np.searchsorted(ghost_eq, self.eq_loc[free & ~owned])
        self.lf_of_ldof = lf                            # local-form index of each local dof
        self.free_ldofs = np.flatnonzero(free)
        self.free_lf = lf[self.free_ldofs]
        self.n_local_dofs = gdofs.size
        # block size of the matrices: the node vectors (vdim coordinates each) when every
        # node vector is either wholly free or wholly fixed (GAMG aggregates node vectors)
        _, per_vector = np.unique(fixed // self.vdim, return_counts=True)
        whole = bool(np.all(per_vector == self.vdim))
        self.block_size = self.vdim if whole else 1
        self.blocks = {}
        for n, conn in zip(names, local_conn):
            conn_l = np.searchsorted(self.local_nodes, conn)
            self.blocks[n] = ElementBlock(n, conn_l, dpn, vectors_per_node, self.eq_loc)
        self.node_block_names = []
        for n, groups in (node_blocks or {}).items():
            if n in self.blocks:
                raise ValueError(f"node block {n!r} has the name of an element block")
            groups = np.asarray(groups, dtype=np.int64).reshape(len(groups), -1)
            mine = groups[self.owns(groups[:, 0])] if groups.size else groups
            conn_l = np.searchsorted(self.local_nodes, mine)
            if mine.size and not np.array_equal(self.local_nodes[np.minimum(
                    conn_l, self.local_nodes.size - 1)], mine):
                raise ValueError(f"node block {n!r}: a group's nodes must be local to the "
                                 f"rank owning its first node")
            self.blocks[n] = ElementBlock(n, conn_l, dpn, vectors_per_node, self.eq_loc)
            self.node_block_names.append(n)
        self._work = self.create_vec()
        # the sparsity of every model matrix, built once (collective)
        self.pattern = MatrixPattern(self)
        # ghost updates only where some rank has ghosts (one rank: none, skip the scatters)
        self._ghosted = bool(comm.tompi4py().allreduce(self.ghosts.size > 0))

    # ------------------------------------------------------------------ vectors
    def create_vec(self) -> PETSc.Vec:
        """A new ghosted state/residual vector over the free coordinates."""
        v = PETSc.Vec().createGhost(self.ghosts, size=(self.n_owned, self.n_global), comm=self.comm)
        v.setUp()
        return v

    def owns(self, global_nodes) -> np.ndarray:
        """Whether this rank owns each of the global ``global_nodes`` (not collective: a node
        not local here is another rank's)."""
        nodes = np.asarray(global_nodes, dtype=np.int64)
        if not self.local_nodes.size:
            return np.zeros(nodes.shape, dtype=bool)
        ln = np.minimum(np.searchsorted(self.local_nodes, nodes), self.local_nodes.size - 1)
        return (self.local_nodes[ln] == nodes) & (self.partition.owner_loc[ln] == self.partition.rank)

    def owner_of(self, global_nodes) -> np.ndarray:
        """Owner rank of each of the global ``global_nodes`` (the same on every rank: one
        Allreduce of as many integers). Collective."""
        from mpi4py import MPI

        mine = np.where(self.owns(global_nodes), self.partition.rank, -1).astype(np.int64)
        out = np.empty_like(mine)
        self.comm.tompi4py().Allreduce(mine, out, op=MPI.MAX)
        return out

    def global_eq(self) -> np.ndarray:
        """The equation number of every coordinate of the whole mesh (n_nodes · dofs_per_node,
        −1 fixed) on every rank: for the few whole-mesh consumers (joint constraints, modal
        analysis), not the set-up. Collective."""
        return self.whole_from_owned(self.eq_loc, -1)

    def whole_from_owned(self, values_loc: np.ndarray, fill) -> np.ndarray:
        """An array over every coordinate of the whole mesh, on every rank, from per-local-
        coordinate ``values_loc``: each owner gives its nodes' entries, the other ranks
        ``fill``, below every value (one Allreduce MAX joins them). Collective."""
        from mpi4py import MPI

        own = np.repeat(self.partition.owned_mask(), self.dofs_per_node)
        mine = np.full(self.n_nodes * self.dofs_per_node, fill, dtype=values_loc.dtype)
        mine[self.global_ldofs[own]] = values_loc[own]
        out = np.empty_like(mine)
        self.comm.tompi4py().Allreduce(mine, out, op=MPI.MAX)
        return out

    def local_node_index(self, global_nodes) -> np.ndarray:
        """Local indices of global node ids (which must be local to this rank)."""
        return np.searchsorted(self.local_nodes, np.asarray(global_nodes))

    def gather(self, x: PETSc.Vec, e_fixed_loc: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Rank-local full coordinates: ``out`` = e_fixed_loc with the free values of ``x``.

        ``x`` need not be ghosted: it is copied into a ghosted work vector and updated.
        """
        w = self._work
        x.copy(w)
        if self._ghosted:
            w.ghostUpdate(PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
        with w.localForm() as lf:
            gather_free(lf.getArray(readonly=True), e_fixed_loc, self.free_ldofs, self.free_lf, out)
        return out

    def begin_residual(self) -> np.ndarray:
        """Zeroed local-form accumulator (owned + ghost free coordinates)."""
        w = self._work
        with w.localForm() as lf:
            lf.set(0.0)
        return w

    def add_local(self, w: PETSc.Vec, values_ldof: np.ndarray, ldofs: np.ndarray):
        """Add values given on local dofs ``ldofs`` into the local form of ``w``."""
        with w.localForm() as lf:
            scatter_add(lf.getArray(), self.lf_of_ldof, ldofs.ravel(), values_ldof.ravel())

    def end_residual(self, w: PETSc.Vec, f: PETSc.Vec):
        """Sum ghost contributions into owners and copy the owned part into ``f``."""
        if self._ghosted:
            w.ghostUpdate(PETSc.InsertMode.ADD, PETSc.ScatterMode.REVERSE)
        w.copy(f)

    # ------------------------------------------------------------------ matrices
    def coo_pattern(self):
        """COO (i, j) of all element and node blocks, in block order, element-major, row-major
        blocks (PETSc integers, written in place: no 64-bit temporaries)."""
        total = sum(len(b) * b.n_dof ** 2 for b in self.blocks.values())
        ii, jj = np.empty(total, INT), np.empty(total, INT)
        o = 0
        for b in self.blocks.values():
            n, k = b.n_dof, len(b) * b.n_dof ** 2
            ii[o: o + k].reshape(len(b), n, n)[...] = b.eq[:, :, None]
            jj[o: o + k].reshape(len(b), n, n)[...] = b.eq[:, None, :]
            o += k
        return ii, jj

    def block_offsets(self) -> dict:
        """Offset of each block's values in the COO value array."""
        off, out = 0, {}
        for n, b in self.blocks.items():
            out[n] = off
            off += len(b) * b.n_dof * b.n_dof
        out["_total"] = off
        return out

    def create_mat(self) -> PETSc.Mat:
        """A new AIJ matrix over the free coordinates on the model's pattern (zero values;
        assembled through :attr:`pattern`)."""
        return self.pattern.create_mat()
