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

EV_RESIDUAL = PETSc.Log.Event("ANCF_Residual")
EV_JACOBIAN = PETSc.Log.Event("ANCF_Jacobian")


@dataclass
class Body:
    """One meshed body: element family module, reference nodal coordinates, global nodes."""

    name: str
    element: object                 # element family module (e.g. elements.beam3d)
    material: dict
    nodes_e0: np.ndarray            # (n_nodes, vectors_per_node, vdim)
    conn: np.ndarray                # (n_el, nodes_per_element), body-local node ids
    node_offset: int = 0            # global id of the body's first node
    geometry: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return self.nodes_e0.shape[0]

    def global_node(self, local: int) -> int:
        return self.node_offset + int(local)


@dataclass
class Probe:
    """A recorded quantity of the scene's ``[[probes]]``.

    ``position`` / ``displacement`` of one node (``node``; columns x, y(, z)), or
    ``midpoint_deformation`` of a beam (paper Fig. 19, §8.4 and §8.5): ``nodes`` = global ids
    of the beam's first, middle and last node, ``length`` = reference distance L of the first
    and last node; columns (transverse, axial), see :func:`midpoint_deformation`. ``node``
    is then the middle node. Every column is a length in m.
    """

    name: str
    node: int                       # global node id (midpoint_deformation: the middle node)
    quantity: str = "position"
    dim: int = 3
    nodes: tuple = ()               # midpoint_deformation: (first, middle, last)
    length: float = 0.0             # midpoint_deformation: reference chord length L

    def __post_init__(self):
        if self.quantity == "midpoint_deformation":
            if len(self.nodes) != 3 or not self.length > 0.0:
                raise ValueError(f"probe {self.name!r}: midpoint_deformation needs the beam's "
                                 "(first, middle, last) nodes and its length L > 0")
        elif self.quantity not in ("position", "displacement"):
            raise ValueError(f"probe {self.name!r}: unknown quantity {self.quantity!r}")

    @property
    def columns(self) -> tuple:
        if self.quantity == "midpoint_deformation":
            return ("transverse", "axial")
        return ("x", "y", "z")[: self.dim]

    @property
    def unit(self) -> str:
        return "m"

    @property
    def observed_nodes(self) -> tuple:
        """Global nodes whose positions the value needs."""
        return self.nodes if self.quantity == "midpoint_deformation" else (self.node,)

    def value(self, r: np.ndarray, r_ref: np.ndarray) -> np.ndarray:
        """The probe's columns from the current and reference positions of
        :attr:`observed_nodes` (arrays (len(observed_nodes), dim))."""
        if self.quantity == "midpoint_deformation":
            return midpoint_deformation(*r, self.length)
        return r[0] - r_ref[0] if self.quantity == "displacement" else r[0].copy()


def midpoint_deformation(a, p, b, length: float) -> np.ndarray:
    """[transverse, axial] deformation of a beam's midpoint (paper Fig. 19, §8.4, §8.5).

    Measured from the chord of the deformed beam: ``a``, ``p``, ``b`` are the positions of its
    first (pinned), middle and last node, u = (b − a)/|b − a|. The reference point is the
    mid-point of the undeformed beam (length ``length``) laid along the chord from ``a``,
    a + (L/2) u, so axial = (p − a)·u − L/2 and transverse = (p − a)·n with n = u turned by
    +90° in the plane; in 3D the transverse value is |(p − a) − ((p − a)·u) u| (not signed).
    Both vanish for any rigid motion of the straight reference beam.
    """
    a, p, b = (np.asarray(v, dtype=float) for v in (a, p, b))
    chord = b - a
    c = np.linalg.norm(chord)
    if c == 0.0:
        raise ValueError("midpoint_deformation: the beam's end nodes coincide (no chord)")
    u = chord / c
    d = p - a
    along = d @ u
    if d.size == 2:
        transverse = d[1] * u[0] - d[0] * u[1]          # d · (−u_y, u_x)
    else:
        transverse = np.linalg.norm(d - along * u)
    return np.array([transverse, along - 0.5 * length])


class Model:
    """Free-coordinate model distributed over ``dofmap.comm``."""

    def __init__(self, dofmap, bodies, e_ref, terms, mass, probes=(), scene=None, v0=None,
                 constraints=()):
        self.dofmap = dofmap
        self.comm = dofmap.comm
        self.bodies = bodies
        self.e_ref = e_ref                                  # all coordinates, reference
        self.v0 = np.zeros_like(e_ref) if v0 is None else v0  # all coordinates, initial rates
        self.e_fixed_loc = e_ref[dofmap.global_ldofs].copy()  # prescribed values (clamps)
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
        self._jvals = np.zeros(self._offsets["_total"])
        self.residual_calls = 0
        self.jacobian_calls = 0

    # ------------------------------------------------------------------ vectors and matrices
    @property
    def term_names(self) -> list[str]:
        return [t.name for t in self.terms]

    def create_vec(self) -> PETSc.Vec:
        return self.dofmap.create_vec()

    def create_mat(self) -> PETSc.Mat:
        return self.dofmap.create_mat()

    def initial_state(self) -> tuple[PETSc.Vec, PETSc.Vec]:
        """Free coordinates at the reference configuration, and the initial velocities."""
        x, v = self.create_vec(), self.create_vec()
        dm = self.dofmap
        owned = (dm.eq_loc >= dm.rstart) & (dm.eq_loc < dm.rend)
        rows = dm.eq_loc[owned].astype(PETSc.IntType)
        x.setValues(rows, self.e_ref[dm.global_ldofs[owned]])
        v.setValues(rows, self.v0[dm.global_ldofs[owned]])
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

    def jacobian(self, t, x, xdot, shift_v: float, shift_a: float, J: PETSc.Mat):
        """J = ∂R/∂e + shift_v ∂R/∂ė + shift_a M (assembled through the COO pattern)."""
        J.setValuesCOO(self.jacobian_values(t, x, xdot, shift_v, shift_a))
        J.assemble()

    def warm_up(self):
        """Evaluate every kernel once (JIT compilation, first-touch allocation) and reset the
        evaluation counters, so that run timings and counts measure the integration only."""
        x, v = self.initial_state()
        f, J = self.create_vec(), self.create_mat()
        self.residual(0.0, x, v, f)
        self.jacobian(0.0, x, v, 1.0, 1.0, J)
        for o in (x, v, f, J):
            o.destroy()
        self.residual_calls = self.jacobian_calls = 0
        for t in self.terms:
            t.reset_counters()

    # ------------------------------------------------------------------ output
    def probe_values(self, x: PETSc.Vec) -> np.ndarray:
        """All probe values, identical on every rank; collective (one Allreduce).

        Row k holds probe k's ``len(columns)`` values; a probe with fewer columns than the
        widest one (a midpoint_deformation next to 3D positions) is padded with NaN.
        The node positions are gathered from their owner ranks, so any partition works.
        """
        if not self.probes:
            return np.zeros((0, self.dofmap.vdim))
        dm = self.dofmap
        nodes = np.unique(np.concatenate([np.asarray(p.observed_nodes, dtype=np.int64)
                                          for p in self.probes]))
        r = self._node_positions(x, nodes)
        r_ref = self.e_ref.reshape(-1, dm.dofs_per_node)[nodes, : dm.vdim]
        width = max(len(p.columns) for p in self.probes)
        out = np.full((len(self.probes), width), np.nan)
        for k, p in enumerate(self.probes):
            rows = np.searchsorted(nodes, p.observed_nodes)
            out[k, : len(p.columns)] = p.value(r[rows], r_ref[rows])
        return out

    def _node_positions(self, x: PETSc.Vec, nodes: np.ndarray) -> np.ndarray:
        """Positions r (len(nodes), vdim) of global ``nodes``, on every rank: each owner
        rank fills its rows, one Allreduce sums them. Collective."""
        dm = self.dofmap
        d, dpn = dm.vdim, dm.dofs_per_node
        dm.gather(x, self.e_fixed_loc, self.e_loc)
        out = np.zeros((len(nodes), d))
        mine = np.flatnonzero(dm.partition.owner[nodes] == dm.partition.rank)
        if mine.size:
            ln = dm.local_node_index(nodes[mine])
            for row, n in zip(mine, ln):
                out[row] = self.e_loc[n * dpn: n * dpn + d]
        total = np.empty_like(out)
        self.comm.tompi4py().Allreduce(out, total)
        return total

    def jacobian_values(self, t, x, xdot, shift_v: float, shift_a: float) -> np.ndarray:
        """COO values of J = ∂R/∂e + shift_v ∂R/∂ė + shift_a M on ``dofmap.coo_pattern()``,
        without a Mat (for integrators embedding J in a larger matrix, e.g. ts_alpha's
        augmented system). Returns an internal buffer, overwritten by the next call; counted
        as a Jacobian evaluation like :meth:`jacobian`."""
        EV_JACOBIAN.begin()
        self.jacobian_calls += 1
        self._gather(x, xdot)
        vals = self._jvals
        if shift_a != 0.0:
            np.multiply(self.mass.values, shift_a, out=vals)
        else:
            vals[:] = 0.0
        for term in self.terms:
            if term.has_tangent:
                term.add_jacobian(t, self.e_loc, self.edot_loc, vals,
                                  self._offsets[term.block.name], shift_v)
        EV_JACOBIAN.end()
        return vals
