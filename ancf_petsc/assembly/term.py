"""The force terms of the model residual R = Q_int + Q_v − Q_ext (paper eq. 11, M ë + R = 0).

A term declares what it needs and what it gives, so that the model evaluates only what the
scene declares and gathers only what some term reads:

    needs_positions   reads the coordinates e        needs_velocity   reads the rates ė
    needs_time        depends on t (load ramps)       has_tangent      gives ∂R/∂e (+ ∂R/∂ė)
    kind              "internal" (R += Q) or "external" (R −= Q)

and counts its evaluations (``calls``, ``tangent_calls``). Two families share the mechanics:

* :class:`ElementTerm` — element-by-element on one element block (internal and damping forces,
  follower pressure): element forces (ne, na, d) scattered into the local form, element
  matrices (n, n_dof, n_dof) of a range of elements written or added into a chunk buffer
  (:meth:`ElementTerm.add_tangents`, which the model adds into its matrices,
  :mod:`.pattern`) or into the block's slice of COO values (:meth:`ElementTerm.add_jacobian`);
* :class:`NodalForce` — a fixed set of local coordinates with values scaled by a factor of t
  (point forces, gravity); no tangent.
"""

from __future__ import annotations

import numpy as np

from .scatter import scatter_add

__all__ = ["ForceTerm", "ElementTerm", "NodalForce"]


class ForceTerm:
    """Base of every model term: declarations, counters, the residual and tangent calls."""

    kind = "internal"
    needs_positions = True
    needs_velocity = False
    needs_time = False
    has_tangent = False
    symmetric_tangent = False
    """Whether ∂Q/∂e + shift_v ∂Q/∂ė is symmetric for every state (hyperelastic forces: the
    Hessian of a strain energy); terms without a tangent add nothing to the Jacobian."""

    def __init__(self, name: str):
        self.name = name
        self.calls = 0
        self.tangent_calls = 0

    @property
    def sign(self) -> float:
        """+1 for internal terms (R += Q), −1 for external ones (R −= Q)."""
        return 1.0 if self.kind == "internal" else -1.0

    def reset_counters(self) -> None:
        self.calls = 0
        self.tangent_calls = 0

    def add_residual(self, t, e_loc, edot_loc, r_lf, dofmap) -> None:
        """r_lf (the local form of R) += sign · Q(e, ė, t)."""
        raise NotImplementedError

    def add_jacobian(self, t, e_loc, edot_loc, vals, offset, shift_v, replace=False) -> None:
        """vals[offset: …] += sign · (∂Q/∂e + shift_v ∂Q/∂ė) on the term's COO slice (with
        ``replace``: = instead of +=, the slice's earlier values ignored); only for terms with
        ``has_tangent``."""
        raise NotImplementedError(f"term {self.name!r} has no tangent")


class ElementTerm(ForceTerm):
    """A term computed element by element on one element block of a ``vdim``-dimensional mesh.

    Subclasses give :meth:`element_forces` (fill Q per element) and, with ``has_tangent``,
    :meth:`add_element_tangents` (add the signed matrices of the elements ``el``, a slice of
    the block, into K) and optionally :meth:`set_element_tangents`;
    optional PETSc log events ``force_event`` / ``tangent_event`` time them. A rank without
    elements of the block counts the call and adds nothing.
    """

    has_tangent = True
    force_event = None
    tangent_event = None

    def __init__(self, name: str, block, vdim: int):
        super().__init__(name)
        self.block = block
        self.vdim = vdim
        n, na = block.conn_nv.shape
        self._Q = np.zeros((n, na, vdim))
        self._K: list[np.ndarray] = []

    def element_forces(self, t, e_nv, edot_nv, out) -> None:
        """Fill out (ne, na, vdim) with the element forces Q at (e, ė, t)."""
        raise NotImplementedError

    def add_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el) -> None:
        """K (n, n_dof, n_dof) += sign · (∂Q/∂e + shift_v ∂Q/∂ė) of the elements ``el`` (a
        slice of the block, n elements)."""
        raise NotImplementedError

    def set_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el) -> bool:
        """K = sign · (∂Q/∂e + shift_v ∂Q/∂ė) of the elements ``el``, written straight into K
        (no scratch matrices); False if the term cannot (it then adds into a zeroed K)."""
        return False

    def matrices(self, count: int, n: int) -> list[np.ndarray]:
        """``count`` element-matrix scratch arrays (n, n_dof, n_dof), reused while big enough."""
        nd = self.block.n_dof
        if len(self._K) < count or self._K[0].shape[0] < n:
            self._K = [np.zeros((n, nd, nd)) for _ in range(count)]
        return [K[:n] for K in self._K[:count]]

    def add_residual(self, t, e_loc, edot_loc, r_lf, dofmap):
        self.calls += 1
        if len(self.block) == 0:
            return
        if self.force_event is not None:
            self.force_event.begin()
        d = self.vdim
        self.element_forces(t, e_loc.reshape(-1, d), edot_loc.reshape(-1, d), self._Q)
        scatter_add(r_lf, dofmap.lf_of_ldof, self.block.ldofs.ravel(), self._Q.ravel(),
                    self.sign)
        if self.force_event is not None:
            self.force_event.end()

    def add_jacobian(self, t, e_loc, edot_loc, vals, offset, shift_v, replace=False):
        self.tangent_calls += 1
        n = len(self.block)
        if n == 0:
            return
        nd = self.block.n_dof
        K = vals[offset: offset + n * nd * nd].reshape(n, nd, nd)
        self.add_tangents(t, e_loc, edot_loc, K, shift_v, replace, slice(0, n))

    def add_tangents(self, t, e_loc, edot_loc, K, shift_v, replace, el: slice):
        """K (n, n_dof, n_dof) += (or, with ``replace``, =) sign · (∂Q/∂e + shift_v ∂Q/∂ė)
        of the block's elements ``el`` (n of them). Not counted (the caller counts a
        Jacobian once, whatever its chunks)."""
        if self.tangent_event is not None:
            self.tangent_event.begin()
        d = self.vdim
        e_nv, edot_nv = e_loc.reshape(-1, d), edot_loc.reshape(-1, d)
        if not (replace and self.set_element_tangents(t, e_nv, edot_nv, shift_v, K, el)):
            if replace:
                K[...] = 0.0
            self.add_element_tangents(t, e_nv, edot_nv, shift_v, K, el)
        if self.tangent_event is not None:
            self.tangent_event.end()


class NodalForce(ForceTerm):
    """An external force on fixed local coordinates ``ldofs``: Q_ext = factor(t) · values.

    ``ldofs`` are rank-local coordinate indices (only those this rank adds: a node's force is
    added by its owner alone, so that the ghost summation does not double it)."""

    kind = "external"
    needs_positions = False
    has_tangent = False
    symmetric_tangent = True                 # a constant load: nothing in the Jacobian

    def __init__(self, name: str, ldofs, values):
        super().__init__(name)
        self.ldofs = np.asarray(ldofs, dtype=np.int64)
        self.values = np.asarray(values, dtype=float)

    def factor(self, t: float) -> float:
        """Time factor of the force (1 for a constant one)."""
        return 1.0

    def add_residual(self, t, e_loc, edot_loc, r_lf, dofmap):
        self.calls += 1
        if self.ldofs.size:
            scatter_add(r_lf, dofmap.lf_of_ldof, self.ldofs, self.values,
                        self.sign * self.factor(t))
