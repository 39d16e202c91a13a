"""The constant mass matrix M = M̄ ⊗ I_d (DESIGN §3) as a PETSc Mat and as COO values."""

from __future__ import annotations

import numpy as np


def expand_mbar(mbar: np.ndarray, vdim: int) -> np.ndarray:
    """Element matrices M̄ ⊗ I_d: (n_el, na, na) -> (n_el, na·d, na·d), dof index d·a + i."""
    n, na, _ = mbar.shape
    eye = np.eye(vdim)
    return (mbar[:, :, None, :, None] * eye[None, None, :, None, :]).reshape(n, na * vdim, na * vdim)


class MassMatrix:
    """Constant mass matrix of all element and node blocks on the common COO pattern.

    ``mbar_blocks[name]`` is (n_local_blocks, na, na) for every element block and every node
    block (e.g. a rigid body's reference-node M̄, ``constraints.reference_node.mass_bar``,
    on the rank that holds the node; (0, na, na) elsewhere).

    The element matrices are kept compact — M̄ per block, (n, na, na): 2 KB per plate
    instead of the 18 KB of M̄ ⊗ I₃ — and expanded where needed: :meth:`add_to` adds
    factor · M into a COO value array (the tangent's shift_a M in augmented systems),
    :attr:`values` returns a new expanded array. ``mat`` is the assembled PETSc matrix over
    the free coordinates (eliminated coordinates removed), on the model's pattern; it is
    assembled when first asked for (collectively), so a run that never uses M (statics)
    does not hold it.
    """

    CHUNK = 256
    """Elements expanded at a time when assembling ``mat``."""

    def __init__(self, dofmap, mbar_blocks: dict):
        self.dofmap = dofmap
        self.offsets = dofmap.block_offsets()
        self.vdim = dofmap.vdim
        self.mbar = {name: np.ascontiguousarray(mbar, dtype=float)
                     for name, mbar in mbar_blocks.items() if len(mbar)}
        self._mat = None

    @property
    def mat(self):
        """The assembled mass matrix (built on first use; collective then)."""
        if self._mat is None:
            pattern = self.dofmap.pattern
            A = pattern.create_mat()
            v = pattern.begin(A)
            for name, mbar in self.mbar.items():
                for lo in range(0, len(mbar), self.CHUNK):
                    pattern.add(v, name, lo, expand_mbar(mbar[lo: lo + self.CHUNK], self.vdim))
            pattern.end(A, v)
            self._mat = A
        return self._mat

    def local_values(self):
        """The value arrays (:class:`~.pattern.AIJValues`) of this rank's own elements' mass
        matrix on the model's pattern, not sent to the owners of ghost-node rows: the mass
        part of the rank's Neumann matrix (:mod:`.neumann`). Not collective."""
        from .pattern import AIJValues

        pattern = self.dofmap.pattern
        v = AIJValues(pattern.dj.size, pattern.oj.size, pattern.rj.size)
        for name, mbar in self.mbar.items():
            for lo in range(0, len(mbar), self.CHUNK):
                pattern.add(v, name, lo, expand_mbar(mbar[lo: lo + self.CHUNK], self.vdim))
        return v

    @property
    def values(self) -> np.ndarray:
        """The COO value array of M (same layout as the tangent), newly expanded."""
        out = np.zeros(self.offsets["_total"])
        self.add_to(out, 1.0)
        return out

    def add_to(self, vals: np.ndarray, factor: float):
        """vals += factor · M on the COO layout (no temporaries: strided diagonal adds)."""
        d = self.vdim
        for name, mbar in self.mbar.items():
            n, na, _ = mbar.shape
            o = self.offsets[name]
            view = vals[o: o + n * na * d * na * d].reshape(n, na, d, na, d)
            for i in range(d):
                view[:, :, i, :, i] += factor * mbar
